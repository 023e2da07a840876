"""The compiled parts of the fitter (core.fitting.kernels) against the NumPy algebra they
replace (issue #23), on a model of the astronaut test image (skimage) and its perturbed copies."""
import numpy as np
import pytest

from core.fitting import AAMFitter
from core.fitting import kernels as K
from core.fitting.fitter import _features


@pytest.fixture(scope="module")
def fit_data(astronaut_fit):
    model, imgs, gts = astronaut_fit
    return model, imgs[:2], gts[:2]


def test_template_terms_equal_the_numpy_algebra(fit_data):
    model, imgs, gts = fit_data
    f = AAMFitter(model, algorithm="simultaneous", n_levels=2)
    rng = np.random.default_rng(3)
    for k, lev in enumerate(f.levels):
        img = _features(imgs[0], True)
        if k:
            import cv2
            img = cv2.resize(img[: img.shape[0] // 2 * 2, : img.shape[1] // 2 * 2],
                             (img.shape[1] // 2, img.shape[0] // 2),
                             interpolation=cv2.INTER_AREA)
        S = np.ascontiguousarray((gts[0] + rng.normal(0, 1.0, gts[0].shape) + 0.5) * 0.5 ** k
                                 - 0.5)
        e0 = lev.sampler.sample(img, S) - lev.A0
        lam = rng.normal(0, 30.0, lev.n_appearance)
        # the template's gradient by the stencil = G0 + sum_i lam_i G_i
        lb, T = K._appearance_pass(e0, lev.A, lam, True)
        np.testing.assert_allclose(lb, lev.A.astype(float) @ e0, rtol=1e-4, atol=1e-2)
        g = lev.template_gradient(lam)
        sd, H, Cm = K.template_terms(
            e0, T, lev.G0.reshape(-1), lev.grad_nb, lev.grad_coef, lev.sampler.starts,
            lev.sampler.vi, lev.warp.bary, lev.Q, lam, lev.K2,
            np.ascontiguousarray(lev._ij_flat, dtype=np.int64),
            np.ascontiguousarray(lev._ab_full, dtype=np.int64), lev.L)
        sd_ref = lev.sd_times(g, e0)
        H_ref, Cm_ref = lev.hessian_terms(lam, g)
        scale = np.abs(sd_ref).max()
        np.testing.assert_allclose(sd, sd_ref, rtol=1e-3, atol=1e-4 * scale)
        np.testing.assert_allclose(H, H_ref, rtol=1e-4, atol=1e-5 * np.abs(H_ref).max())
        np.testing.assert_allclose(Cm, Cm_ref, rtol=1e-4, atol=1e-5 * np.abs(Cm_ref).max())
        # the fused pass leaves lam alone; the unfused one sets it to the best fit
        lam2 = lam.copy()
        lb2, T2 = K._appearance_pass(e0, lev.A, lam2, False)
        np.testing.assert_allclose(lam2, lb2)
        np.testing.assert_allclose(T2, lev.A.T.astype(float) @ lb2, rtol=1e-3,
                                   atol=1e-3 * np.abs(T2).max())


def test_project_vertices_and_similarity_equal_least_squares(fit_data):
    model, imgs, gts = fit_data
    lev = AAMFitter(model, n_levels=1).levels[0]
    S = np.ascontiguousarray(gts[0], dtype=np.float64)
    m, t = lev.similarity_to(S)
    # least squares z -> m z + t of the base mesh onto S
    z0 = lev.s0z
    zS = S.view(np.complex128).ravel()
    X = np.c_[z0, np.ones_like(z0)]
    ref = np.linalg.lstsq(X, zS, rcond=None)[0]
    assert abs(m - ref[0]) < 1e-9 * abs(ref[0]) and abs(t - ref[1]) < 1e-6
    m2, t2, c = K.project_vertices(S, np.ascontiguousarray(lev.Q.T), lev.Q_unit, lev.sim_from_c,
                                   m, t)
    # the projected shape is the closest model shape: its residual is orthogonal to the modes
    back = ((lev.s0z + (lev.Q_shape @ c).view(np.complex128)) * m2 + t2)
    resid = (zS - back) / m2
    assert np.abs(lev.Q_shape.T @ resid.view(np.float64)).max() < 1e-6 * np.abs(resid).max() \
        * len(resid) + 1e-9


def test_appearance_sample_is_the_models_exactly(fit_data):
    model, imgs, gts = fit_data
    f = AAMFitter(model)
    for img, gt in zip(imgs, gts):
        assert img.dtype == np.uint8 and img.ndim == 3
        r = f.fit(img, gt)
        np.testing.assert_array_equal(f._appearance_sample(img, r.landmarks),
                                      model.appearance.sample(img, r.landmarks))
        # beside the border of the image too (samples outside it are 0, as to_base's)
        off = r.landmarks - r.landmarks.min(axis=0) - 3.0
        np.testing.assert_array_equal(f._appearance_sample(img, off),
                                      model.appearance.sample(img, off))
        np.testing.assert_allclose(r.q, model.appearance.project(img, r.landmarks),
                                   rtol=1e-4, atol=1e-5)


def test_warming_compiles_every_kernel_the_fitter_calls():
    """``python -m core.fitting.warm`` (run by the set-up) leaves no kernel for a user's first
    fit to compile: every public kernel has a compiled signature afterwards."""
    from core.fitting.warm import warm
    warm()
    for name in K.__all__:
        assert getattr(K, name).signatures, name
