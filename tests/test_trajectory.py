import numpy as np
import pytest

from core.synthesis import Trajectory, finite_difference_slopes


def _frames(n=12, d=3, seed=0, fps=25.0):
    rng = np.random.default_rng(seed)
    return np.arange(n) / fps, rng.normal(size=(n, d))


def test_passes_through_the_frame_samples_exactly():
    t, y = _frames()
    tr = Trajectory(t, y)
    np.testing.assert_allclose(tr(t), y, rtol=0, atol=1e-12)
    # unequal spacing too
    t2 = np.cumsum(np.random.default_rng(1).uniform(0.01, 0.1, 9))
    y2 = np.random.default_rng(2).normal(size=(9, 2))
    np.testing.assert_allclose(Trajectory(t2, y2)(t2), y2, rtol=0, atol=1e-12)


def test_slopes_are_catmull_rom_inside_and_one_sided_at_the_ends():
    t = np.array([0.0, 0.04, 0.08, 0.2])
    y = np.array([[0.0], [1.0], [3.0], [2.0]])
    m = finite_difference_slopes(t, y)
    # hand: m0 = (1 - 0) / 0.04 = 25; m1 = (3 - 0) / 0.08 = 37.5; m2 = (2 - 1) / 0.16 = 6.25;
    # m3 = (2 - 3) / 0.12 = -8.333...
    np.testing.assert_allclose(m[:, 0], [25.0, 37.5, 6.25, -1 / 0.12])
    tr = Trajectory(t, y)
    np.testing.assert_allclose(tr.derivative(t)[:, 0], m[:, 0], atol=1e-9)


def test_hermite_not_natural_spline_linear_data_is_exact_and_between_samples_is_cubic():
    t = np.arange(6) / 25.0
    y = np.c_[2.0 * t + 1.0, -t]
    tr = Trajectory(t, y)
    tt = np.linspace(0, t[-1], 37)
    np.testing.assert_allclose(tr(tt), np.c_[2.0 * tt + 1.0, -tt], atol=1e-12)
    # a step (lips closing): the interpolant stays local, the far samples are untouched
    step = np.r_[np.zeros(5), np.ones(5)][:, None]
    ts = np.arange(10) / 25.0
    ys = Trajectory(ts, step)(np.linspace(0, ts[2], 20))
    np.testing.assert_allclose(ys, 0.0, atol=1e-12)


def test_sample_resample_and_clamping():
    t, y = _frames(10, 2)
    tr = Trajectory(t, y)
    s = tr.sample(t[2], t[6], 5)
    assert s.shape == (5, 2)
    np.testing.assert_allclose(s[[0, 2, 4]], y[[2, 4, 6]], atol=1e-12)
    r = tr.resample(50.0)
    assert len(r) == 19 and r.end == pytest.approx(tr.end)
    np.testing.assert_allclose(r.values[::2], y, atol=1e-12)  # every other sample is a frame
    np.testing.assert_allclose(tr([-1.0, 99.0]), y[[0, -1]])  # held, no extrapolation
    assert tr(0.1).shape == (1, 2)


def test_single_sample_and_bad_input():
    tr = Trajectory([0.5], [[1.0, 2.0]])
    np.testing.assert_array_equal(tr([0.0, 0.5, 3.0]), [[1.0, 2.0]] * 3)
    assert Trajectory(np.arange(3.0), np.arange(3.0)).dim == 1
    with pytest.raises(ValueError, match="increasing"):
        Trajectory([0.0, 0.0, 1.0], np.zeros((3, 1)))
    with pytest.raises(ValueError):
        Trajectory([0.0, 1.0], np.zeros((3, 1)))
    with pytest.raises(ValueError):
        Trajectory([], np.zeros((0, 1)))
