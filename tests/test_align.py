import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.shape import Similarity, generalised_procrustes, normalise_shape, procrustes

RNG = np.random.default_rng(0)
BASE = RNG.normal(size=(20, 2)) * 30 + 100

sims = st.builds(Similarity, st.floats(0.2, 5.0), st.floats(-np.pi + 1e-3, np.pi - 1e-3),
                 st.floats(-200, 200), st.floats(-200, 200))


@given(sims)
@settings(max_examples=60, deadline=None)
def test_procrustes_recovers_a_known_similarity(t):
    found = procrustes(BASE, t.apply(BASE))
    np.testing.assert_allclose(found.matrix(), t.matrix(), atol=1e-7 * max(1, t.scale * 300))


def test_procrustes_never_reflects():
    mirrored = BASE * np.array([-1.0, 1.0])
    t = procrustes(BASE, mirrored)
    assert np.linalg.det(t.matrix()[:2, :2]) > 0
    assert np.linalg.norm(t.apply(BASE) - mirrored) > 1.0  # a reflection would fit exactly


def test_procrustes_ignores_missing_points():
    t = Similarity(2.0, 0.3, 5, -7)
    target = t.apply(BASE)
    target[3] = np.nan
    found = procrustes(BASE, target)
    np.testing.assert_allclose(found.matrix(), t.matrix(), atol=1e-8)


def test_similarity_params_compose_and_inverse():
    a, b = Similarity(1.5, 0.4, 3, 4), Similarity(0.7, -1.1, -2, 9)
    np.testing.assert_allclose(Similarity.from_params(a.params()).matrix(), a.matrix())
    np.testing.assert_allclose(a.compose(b).apply(BASE), a.apply(b.apply(BASE)))
    np.testing.assert_allclose(a.inverse().apply(a.apply(BASE)), BASE, atol=1e-9)
    assert np.allclose(Similarity.identity().params(), 0)


def _shapes(n=12):
    rng = np.random.default_rng(1)
    mode = rng.normal(size=BASE.shape)
    return np.stack([BASE + 6 * rng.normal() * mode + rng.normal(size=BASE.shape) * 0.5
                     for _ in range(n)])


def test_gpa_is_invariant_to_similarity_transforms_of_the_inputs():
    shapes = _shapes()
    rng = np.random.default_rng(2)
    moved = np.stack([Similarity(rng.uniform(0.3, 3), rng.uniform(-3, 3), *rng.uniform(-99, 99, 2))
                      .apply(s) for s in shapes])
    r1, r2 = generalised_procrustes(shapes), generalised_procrustes(moved)
    assert r1.converged and r2.converged
    # Equal up to one global rotation (the mean's orientation follows the first shape).
    g = procrustes(r2.mean, r1.mean)
    assert abs(g.scale - 1) < 1e-6
    np.testing.assert_allclose(g.apply(r2.aligned), r1.aligned, atol=1e-6)


def test_gpa_mean_is_normalised_and_poses_map_back():
    shapes = _shapes()
    r = generalised_procrustes(shapes)
    np.testing.assert_allclose(r.mean.mean(axis=0), 0, atol=1e-12)
    assert abs(np.linalg.norm(r.mean) - 1) < 1e-12
    for pose, al, s in zip(r.poses, r.aligned, shapes):
        np.testing.assert_allclose(pose.apply(al), s, atol=1e-8)
    # Procrustes residuals are small compared with the shapes' own variation
    assert np.linalg.norm(r.aligned - r.mean, axis=(1, 2)).max() < 0.5


def test_normalise_shape_refuses_coincident_points():
    with pytest.raises(ValueError):
        normalise_shape(np.ones((5, 2)))
    with pytest.raises(ValueError):
        generalised_procrustes(np.zeros((0, 5, 2)))
