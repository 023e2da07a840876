"""Tests for core.fitting.fitter: inverse-compositional AAM fitting (Matthews & Baker 2004).

Model: 40 frames of the astronaut photo with known landmarks (``perturbed_set``, iBUG-68,
~6,700 reference pixels); held-out test frames come from another seed (new mouth shapes and
head motion).
"""
from __future__ import annotations

import numpy as np
import pytest

from core.fitting import AAMFitter, FitResult, fit_error, similarity_basis
from core.model import FaceModel
from core.sample import astronaut_face, perturbed_set
from core.shape import Similarity

N_TRIALS = 3          # perturbed starts per held-out frame (10 frames)


def point_error(a, b) -> float:
    """Mean point-to-point distance (px)."""
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b), axis=1).mean())


@pytest.fixture(scope="module")
def data():
    image, shape, scheme = astronaut_face()
    images, shapes = perturbed_set(image, shape, n=40, seed=3)
    model = FaceModel.train(images, shapes, scheme=scheme)
    test_images, test_shapes = perturbed_set(image, shape, n=10, seed=99)
    return model, test_images, test_shapes, float(np.ptp(shape[:, 0]))


def perturb(model, gt, rng, width, t=0.05, s=0.05, rot_deg=5.0, shape_sd=0.5):
    """Start shape: ``gt`` with shape noise (``shape_sd`` sd per mode) and a similarity about
    its centroid (translation up to ``t`` face widths, scale +-``s``, rotation +-``rot_deg``)."""
    pose, p = model.shape.project(gt)
    p = p + rng.normal(size=p.shape) * model.shape.pca.sd * shape_sd
    shp = model.landmarks(pose, p)
    c = shp.mean(axis=0)
    ang = rng.uniform(0, 2 * np.pi)
    shift = rng.uniform(0, t) * width * np.array([np.cos(ang), np.sin(ang)])
    T = Similarity(1 + rng.uniform(-s, s), np.radians(rng.uniform(-rot_deg, rot_deg)))
    return T.apply(shp - c) + c + shift


@pytest.fixture(scope="module")
def fitters(data):
    model = data[0]
    return {a: AAMFitter(model, algorithm=a) for a in ("project-out", "simultaneous",
                                                       "alternating")}


@pytest.fixture(scope="module")
def trials(data, fitters):
    """The same perturbed starts fitted by every algorithm: {algo: [(result, truth, start)]}."""
    model, imgs, gts, width = data
    rng = np.random.default_rng(0)
    starts = [(i, perturb(model, gts[i], rng, width)) for i in range(len(imgs))
              for _ in range(N_TRIALS)]
    return {a: [(f.fit(imgs[i], s0), gts[i], s0) for i, s0 in starts] for a, f in fitters.items()}


# ------------------------------------------------------------------------------- accuracy
def test_project_out_converges_from_perturbed_starts(trials):
    res = trials["project-out"]
    errs = np.array([point_error(r.landmarks, gt) for r, gt, _ in res])
    starts = np.array([point_error(s0, gt) for _, gt, s0 in res])
    assert starts.mean() > 3.0                        # the starts are really off
    assert np.mean(errs < 1.5) >= 0.9, np.round(errs, 2)
    assert np.mean([r.converged for r, _, _ in res]) >= 0.9


def test_simultaneous_at_least_as_accurate_as_project_out(trials):
    po = np.array([point_error(r.landmarks, gt) for r, gt, _ in trials["project-out"]])
    sic = np.array([point_error(r.landmarks, gt) for r, gt, _ in trials["simultaneous"]])
    assert np.mean(sic < 1.5) >= np.mean(po < 1.5)
    assert np.median(sic) <= np.median(po) + 0.02, (np.median(sic), np.median(po))
    # the appearance residual it reaches is no worse either (it optimises it directly)
    e_po = np.median([r.errors[-1] for r, _, _ in trials["project-out"]])
    e_sic = np.median([r.errors[-1] for r, _, _ in trials["simultaneous"]])
    assert e_sic <= e_po + 0.05


def test_alternating_converges_too(trials):
    errs = np.array([point_error(r.landmarks, gt) for r, gt, _ in trials["alternating"]])
    assert np.mean(errs < 1.5) >= 0.9, np.round(errs, 2)


@pytest.mark.parametrize("algo", ["project-out", "simultaneous"])
def test_error_decreases_over_the_iterations(trials, data, algo):
    model, imgs, gts, _ = data
    for r, gt, s0 in trials[algo]:
        assert len(r.errors) == r.n_iters + 1 == sum(r.level_iters) + 1
        fine = np.array(r.errors[r.level_iters[0]:])       # finest level + final
        assert fine[-1] < fine[0]
        rises = np.diff(fine) > 0.02 * fine[:-1]
        assert rises.mean() <= 0.25, np.round(fine, 2)
        assert r.errors[-1] < 0.6 * r.errors[0]
    # the model's RGB residual agrees: far lower at the fits than at the starts
    img_idx = np.repeat(np.arange(len(imgs)), N_TRIALS)
    before = [fit_error(model, imgs[i], s0) for i, (_, _, s0) in zip(img_idx, trials[algo])]
    after = [fit_error(model, imgs[i], r.landmarks) for i, (r, _, _) in zip(img_idx, trials[algo])]
    assert np.all(np.array(after) < np.array(before))


# -------------------------------------------------------------------- composition, pose
def _rendered_mean(model, pose, size=(400, 400)):
    bg = np.full(size + (3,), 90, np.uint8)
    return model.render(pose, None, None, background=bg), model.landmarks(pose)


def test_composition_recovers_a_pure_similarity_exactly_and_additive_does_not(data):
    """An image that is the model mean rotated by 90 degrees (pixel-exact, no resampling):
    the composed update recovers the pose to 0.1 px; the first-order additive update
    ``q <- q - dq`` (M&B Sec. 4.1.1) steps in the wrong direction and fails."""
    model = data[0]
    ref = model.reference
    R90 = np.array([[0.0, -1.0], [1.0, 0.0]])
    t = R90 @ np.array([ref.tx, ref.ty]) + np.array([250.0, 100.0])
    pose = Similarity(ref.scale, np.pi / 2, float(t[0]), float(t[1]))
    img, truth = _rendered_mean(model, pose)
    start = Similarity(1.03, 0.04, 3.0, -2.0).apply(truth - truth.mean(0)) + truth.mean(0)
    good = AAMFitter(model).fit(img, start)
    assert good.converged
    assert np.abs(good.landmarks - truth).max() < 0.1
    assert np.abs(good.pose.apply(model.shape.mean_shape) - truth).max() < 0.1
    assert abs(good.pose.rotation - np.pi / 2) < 1e-3
    naive = AAMFitter(model, _update="additive").fit(img, start)
    assert not naive.converged
    assert point_error(naive.landmarks, truth) > 1.0


@pytest.mark.parametrize("algo", ["project-out", "simultaneous"])
def test_large_similarity_with_resampling_is_recovered(data, fitters, algo):
    """Scaled by 1.3 and rotated by 0.4 rad (bilinear render, so the image is slightly
    blurred): still within half a pixel."""
    model = data[0]
    pose = Similarity(model.reference.scale * 1.3, 0.4, 200.3, 190.6)
    img, truth = _rendered_mean(model, pose)
    start = Similarity(0.97, -0.05, -3.0, 2.0).apply(truth - truth.mean(0)) + truth.mean(0)
    r = fitters[algo].fit(img, start)
    assert r.converged
    assert point_error(r.landmarks, truth) < 0.5
    assert point_error(r.pose.apply(model.shape.mean_shape), truth) < 0.25


# ---------------------------------------------------------------------------- fixed points
@pytest.mark.parametrize("algo", ["project-out", "simultaneous"])
def test_fixed_points_are_honoured(data, fitters, algo):
    model, imgs, gts, width = data
    rng = np.random.default_rng(7)
    idx = [8, 30, 48, 54, 62]                  # chin, nose tip, mouth corners, inner lip
    mask = np.zeros(model.n_points, bool)
    mask[idx] = True
    for i in range(4):
        pos = gts[i].copy()
        pos[idx] += rng.normal(0, 1.0, (len(idx), 2))      # the user's own placement
        r = fitters[algo].fit(imgs[i], perturb(model, gts[i], rng, width), fixed=(mask, pos))
        np.testing.assert_array_equal(r.landmarks[mask], pos[mask])
        inst = model.landmarks(r.pose, r.p)                 # the model shape itself
        assert np.linalg.norm(inst[mask] - pos[mask], axis=1).max() < 0.5
        assert point_error(r.landmarks[~mask], gts[i][~mask]) < 2.0


# ------------------------------------------------------------------------------ failures
def test_far_start_is_reported(data, fitters):
    """Starts 40% of the face width away: no exception, and never a confident wrong answer."""
    model, imgs, gts, width = data
    good = np.median([fit_error(model, imgs[i], gts[i]) for i in range(len(imgs))])
    flagged = 0
    for k, ang in enumerate(np.linspace(0, 2 * np.pi, 8, endpoint=False)):
        i = k % len(imgs)
        start = gts[i] + 0.4 * width * np.array([np.cos(ang), np.sin(ang)])
        r = fitters["project-out"].fit(imgs[i], start)
        assert isinstance(r, FitResult)
        high = fit_error(model, imgs[i], r.landmarks) > 2.0 * good
        if not r.converged or high:
            flagged += 1
        else:          # claimed success: it must then really be right
            assert point_error(r.landmarks, gts[i]) < 3.0
    assert flagged >= 6


def test_start_outside_the_image_does_not_raise(data, fitters):
    model, imgs, gts, width = data
    r = fitters["project-out"].fit(imgs[0], gts[0] + 5000.0)
    assert not r.converged
    r = fitters["simultaneous"].fit(imgs[0], np.full_like(gts[0], np.nan))
    assert not r.converged


# ------------------------------------------------------------------------- API, internals
def test_result_fields_and_pose_initialisation(data, fitters):
    model, imgs, gts, _ = data
    f = fitters["project-out"]
    pose, p = model.shape.project(gts[1])
    shifted = Similarity(pose.scale * 1.02, pose.rotation + 0.03, pose.tx + 2.0, pose.ty - 1.5)
    r = f.fit(imgs[1], (shifted, p[:5]))
    r2 = f.fit(imgs[1], model.landmarks(shifted, np.r_[p[:5], np.zeros(len(p) - 5)]))
    np.testing.assert_allclose(r.landmarks, r2.landmarks, atol=1e-6)
    assert r.landmarks.shape == (model.n_points, 2)
    assert r.p.shape == (model.shape.n_modes,) and r.q.shape == (model.appearance.n_modes,)
    np.testing.assert_allclose(model.landmarks(r.pose, r.p), r.landmarks, atol=1e-3)
    np.testing.assert_allclose(r.q, model.appearance.project(imgs[1], r.landmarks), atol=1e-5)
    assert len(r.level_iters) == f.n_levels and r.n_iters == sum(r.level_iters)
    assert point_error(r.landmarks, gts[1]) < 1.5
    with pytest.raises(ValueError):
        f.fit(imgs[1], gts[1][:10])
    with pytest.raises(ValueError):
        AAMFitter(model, algorithm="wiberg")


def test_fitting_basis(data, fitters):
    model = data[0]
    f = fitters["project-out"]
    assert [lv.n_pixels for lv in f.levels][0] == model.appearance.n_pixels
    lv0, lv1 = f.levels
    assert 0.2 < lv1.n_pixels / lv0.n_pixels < 0.3          # half the size each way
    for lv in f.levels:
        np.testing.assert_allclose(lv.Q.T @ lv.Q, np.eye(lv.n_params), atol=1e-9)
        np.testing.assert_allclose(lv.A @ lv.A.T, np.eye(lv.n_appearance), atol=1e-4)
        # the first four columns span the similarity directions of s0 (M&B Sec. 4.2.2)
        B = similarity_basis(lv.s0)
        np.testing.assert_allclose(lv.Q[:, :4] @ (lv.Q[:, :4].T @ B), B, atol=1e-8)
        # dW/dc at a pixel is the barycentric blend of its vertices' basis vectors: for the
        # x-translation direction it is the same at every pixel
        tx = lv.Q[:, :4] @ (lv.Q[:, :4].T @ np.tile([1.0, 0.0], lv.n_points))
        coef = lv.Q[:, :4].T @ tx
        Jt = lv.J[:, :, :4] @ coef
        np.testing.assert_allclose(Jt, np.tile([1.0, 0.0], (lv.n_pixels, 1)), atol=1e-5)
    # shape parameters map back to the model's (tangent-space modes are unchanged by GS)
    np.testing.assert_allclose(np.abs(np.diag(lv0.model_p_from_c)), 1.0 / model.reference.scale,
                               rtol=1e-6)


def test_fit_error_is_small_at_the_true_shape(data):
    model, imgs, gts, _ = data
    ref = model.reference
    pose = Similarity(ref.scale, 0.0, ref.tx + 100.0, ref.ty + 120.0)   # pixel-exact render
    img, truth = _rendered_mean(model, pose)
    assert fit_error(model, img, truth) < 0.5                 # uint8 rounding only
    assert fit_error(model, img, truth + [2.0, 0.0]) > 5 * fit_error(model, img, truth)


def test_rgb_single_level_fitter(data):
    model, imgs, gts, width = data
    f = AAMFitter(model, greyscale=False, n_levels=1, n_appearance=10, n_shape=8)
    assert f.levels[0].n_channels == 3 and f.levels[0].n_params == 12
    rng = np.random.default_rng(3)
    errs = [point_error(f.fit(imgs[i], perturb(model, gts[i], rng, width, t=0.03)).landmarks,
                        gts[i]) for i in range(5)]
    assert np.mean(np.array(errs) < 1.5) >= 0.8, errs
