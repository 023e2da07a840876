import numpy as np
import pytest

from core.model import PCA


@pytest.mark.parametrize("n,d", [(40, 10), (10, 300)])  # covariance path and Gram path
def test_full_variance_reconstructs_training_samples_exactly(n, d):
    X = np.random.default_rng(0).normal(size=(n, d))
    pca = PCA.fit(X, variance=1.0)
    assert pca.n_modes == min(n - 1, d)
    np.testing.assert_allclose(pca.reconstruct(pca.project(X)), X, atol=1e-9)
    np.testing.assert_allclose(pca.components @ pca.components.T, np.eye(pca.n_modes), atol=1e-9)


def test_known_eigenvalues_and_directions():
    rng = np.random.default_rng(1)
    # samples along two orthogonal directions with sds 3 and 1, exactly centred and decorrelated
    a = rng.normal(size=200)
    b = rng.normal(size=200)
    a = (a - a.mean()) / a.std(ddof=1) * 3.0
    b -= b.mean()
    b -= a * (a @ b) / (a @ a)
    b = b / b.std(ddof=1)
    u = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    v = np.array([0.0, 0.0, 1.0])
    X = np.outer(a, u) + np.outer(b, v) + 5.0
    pca = PCA.fit(X, variance=1.0)
    np.testing.assert_allclose(pca.eigenvalues, [9.0, 1.0], rtol=1e-10)
    assert abs(abs(pca.components[0] @ u) - 1) < 1e-10
    np.testing.assert_allclose(pca.explained_variance_ratio, [0.9, 0.1], rtol=1e-10)
    np.testing.assert_allclose(pca.mean, [5, 5, 5], atol=1e-12)


def test_variance_fraction_and_mode_cap():
    rng = np.random.default_rng(2)
    sds = np.array([10.0, 5.0, 2.0, 1.0, 0.5])
    X = rng.normal(size=(2000, 5)) * sds
    pca = PCA.fit(X, variance=0.95)
    frac = np.cumsum(pca.eigenvalues) / pca.total_variance
    assert frac[-1] >= 0.95 and (pca.n_modes == 1 or frac[-2] < 0.95)
    assert pca.n_modes == 2  # (100 + 25) / 130.25 = 96% of the variance
    assert PCA.fit(X, variance=0.97).n_modes == 3
    assert PCA.fit(X, variance=0.95, max_modes=2).n_modes == 2


def test_float32_snapshot_path_matches_float64():
    X = np.random.default_rng(3).normal(size=(50, 4000)) * np.linspace(3, 0.1, 4000)
    p64 = PCA.fit(X, 0.9, dtype=np.float64)
    p32 = PCA.fit(X, 0.9, dtype=np.float32)
    assert p32.components.dtype == np.float32
    np.testing.assert_allclose(p32.eigenvalues[:5], p64.eigenvalues[:5], rtol=1e-4)
    np.testing.assert_allclose(np.abs(np.sum(p32.components[:3] * p64.components[:3], 1)), 1, atol=1e-4)


def test_clamp_and_refusals():
    X = np.random.default_rng(4).normal(size=(30, 3)) * [3, 2, 1]
    pca = PCA.fit(X, 1.0)
    b = pca.clamp(np.array([100.0, -100.0, 0.1]), 2.0)
    np.testing.assert_allclose(b[:2], [2 * pca.sd[0], -2 * pca.sd[1]])
    assert b[2] == pytest.approx(0.1)
    with pytest.raises(ValueError):
        PCA.fit(np.array([[np.nan, 1.0], [0, 1]]))
    with pytest.raises(ValueError):
        PCA.fit(X, variance=0)
    with pytest.raises(ValueError):
        pca.reconstruct(np.zeros(7))
