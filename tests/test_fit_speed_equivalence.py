"""The faster fitter of issue #23 gives today's results: the precomputed warp maps sample
exactly what ``PiecewiseAffineWarp.to_base`` samples, and every algorithm ends where the fitter
of :data:`bench._fit_baseline.BASELINE_COMMIT` ends, with and without fixed points: the same
landmarks within the stopping threshold (0.01 px: the new rule may stop an iteration or two
sooner when the moves shrink geometrically and what is left is under it), never more
iterations, the same residual; the iterations themselves are today's to float32 rounding
(capped fits); ``FitResult.q`` (now computed on first access) is the model's appearance
projection. Speed is measured in
``bench/bench_fit_profile.py``, ``bench/bench_fit.py`` and ``bench/bench_fit_real.py``,
never here."""
from __future__ import annotations

import subprocess

import numpy as np
import pytest

from core.fitting import AAMFitter
from core.fitting.fitter import _features
from core.shape import Similarity

ALGOS = ("project-out", "simultaneous", "alternating")


@pytest.fixture(scope="module")
def data(astronaut_fit):
    model, test_images, test_shapes = astronaut_fit
    rng = np.random.default_rng(5)
    starts = []
    for gt in test_shapes:
        c = gt.mean(axis=0)
        T = Similarity(1 + rng.uniform(-0.04, 0.04), np.radians(rng.uniform(-4, 4)))
        starts.append(T.apply(gt - c) + c + rng.uniform(-3, 3, 2))
    return model, test_images, test_shapes, starts


@pytest.fixture(scope="module")
def baseline():
    import sys
    from pathlib import Path
    root = str(Path(__file__).resolve().parents[1])
    if root not in sys.path:
        sys.path.insert(0, root)
    try:
        from bench._fit_baseline import baseline_fitting
        return baseline_fitting()
    except (subprocess.CalledProcessError, FileNotFoundError, OSError) as exc:
        pytest.skip(f"today's fitter not available from git: {exc}")


def test_sampler_is_bit_identical_to_to_base(data):
    model, imgs, gts, _ = data
    f = AAMFitter(model, n_levels=2)
    rng = np.random.default_rng(0)
    for k, lev in enumerate(f.levels):
        img = _features(imgs[0], True)
        for _ in range(3):
            S = (gts[0] + rng.normal(0, 2.0, gts[0].shape)) * 0.5 ** k
            np.testing.assert_array_equal(lev.sampler.sample(img, S), lev.warp.to_base(img, S))


@pytest.mark.parametrize("algo", ALGOS)
@pytest.mark.parametrize("n_levels", [1, 2])
def test_same_fits_as_todays_fitter(data, baseline, algo, n_levels):
    model, imgs, _, starts = data
    new = AAMFitter(model, algorithm=algo, n_levels=n_levels)
    old = baseline.AAMFitter(model, algorithm=algo, n_levels=n_levels)
    for img, s0 in zip(imgs, starts):
        a, b = new.fit(img, s0), old.fit(img, s0)
        assert a.converged == b.converged and a.n_iters <= b.n_iters
        np.testing.assert_allclose(a.landmarks, b.landmarks, atol=0.03)
        assert abs(a.errors[-1] - b.errors[-1]) <= 0.01 * b.errors[-1] + 1e-3
        assert abs(a.pose.scale - b.pose.scale) < 1e-3 * b.pose.scale
        # iteration by iteration (a fit capped below where either stops): today's to rounding
        cap = max(1, min(a.level_iters[-1], b.level_iters[-1]) - 1) if n_levels == 1 else 2
        a, b = new.fit(img, s0, max_iters=cap), old.fit(img, s0, max_iters=cap)
        assert a.level_iters == b.level_iters
        np.testing.assert_allclose(a.landmarks, b.landmarks, atol=2e-3)
        np.testing.assert_allclose(a.errors, b.errors, rtol=1e-3, atol=1e-3)
        np.testing.assert_allclose(a.p, b.p, atol=1e-3 * np.abs(b.p).max() + 1e-6)
        np.testing.assert_allclose(a.q, b.q, rtol=1e-3, atol=2e-3 * np.abs(b.q).max())
        assert abs(a.pose.scale - b.pose.scale) < 1e-5 * b.pose.scale
        assert abs(a.pose.rotation - b.pose.rotation) < 1e-5


def test_same_fits_with_fixed_points_and_capped_iterations(data, baseline):
    model, imgs, gts, starts = data
    new, old = AAMFitter(model), baseline.AAMFitter(model)
    mask = np.zeros(model.n_points, bool)
    mask[[48, 54, 57]] = True
    for img, gt, s0 in zip(imgs, gts, starts):
        for kw in ({"fixed": (mask, gt)}, {"max_iters": 0}, {"max_iters": 3}):
            a, b = new.fit(img, s0, **kw), old.fit(img, s0, **kw)
            tol = 0.03 if "fixed" in kw else 2e-3
            np.testing.assert_allclose(a.landmarks, b.landmarks, atol=tol)
            assert a.n_iters <= b.n_iters
            assert abs(a.errors[-1] - b.errors[-1]) <= 0.01 * b.errors[-1] + 1e-3


def test_lazy_q_is_the_appearance_projection(data):
    model, imgs, _, starts = data
    r = AAMFitter(model).fit(imgs[1], starts[1])
    assert r._q is None                                 # not computed until asked for
    np.testing.assert_allclose(r.q, model.appearance.project(imgs[1], r.landmarks), atol=1e-5)
    assert r.q is r.q                                   # computed once


def test_a_diverging_start_still_stops(data):
    model, imgs, gts, _ = data
    far = gts[0] * 3.0 + 500.0                           # way off and far too big
    r = AAMFitter(model).fit(imgs[0], far)
    assert not r.converged
    assert len(r.errors) == r.n_iters + 1


def test_deferred_errors_read_like_a_list(data):
    model, imgs, _, starts = data
    r = AAMFitter(model).fit(imgs[2], starts[2])
    e = r.errors
    assert len(e) == r.n_iters + 1 and bool(e)
    last = e[-1]                          # always computed: no product for the others
    assert np.isfinite(last)
    full = list(e)
    assert full[-1] == last and e[: 2] == full[:2] and e == full
    np.testing.assert_allclose(np.array(e), full)
    fresh = AAMFitter(model, algorithm="simultaneous").fit(imgs[2], starts[2]).errors
    assert all(isinstance(v, float) for v in fresh)
