"""Continuous parameter trajectories through the model space (paper Section 3).

Each video frame maps to a point ``(p, q)`` of the shape and appearance model; a sentence is a
sequence of such points at the frame times. The paper stores a *continuous* trajectory obtained
by Hermite interpolation rather than a natural cubic spline, whose second-order smoothness
over-smooths rapid gestures such as the closure and release of /p/ and /b/.

:class:`Trajectory` is a piecewise cubic Hermite curve
(:class:`scipy.interpolate.CubicHermiteSpline`) through the frame samples: it passes through
every sample exactly and is C1 (continuous first derivative), with no constraint on the
acceleration. The derivatives at the samples are estimated by finite differences:

* interior samples: the Catmull-Rom (three-point, secant) estimate
  ``m_i = (y_{i+1} - y_{i-1}) / (t_{i+1} - t_{i-1})``, i.e. central differences for equally
  spaced frames (and still well defined for unequal spacing);
* end samples: one-sided differences ``m_0 = (y_1 - y_0) / (t_1 - t_0)`` and
  ``m_{n-1} = (y_{n-1} - y_{n-2}) / (t_{n-1} - t_{n-2})``.

Outside ``[t_0, t_{n-1}]`` the trajectory holds its end values (no extrapolation): a phone
segment may end slightly after the last frame time (the last frame is at ``(n - 1) / fps``).
"""
from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicHermiteSpline

__all__ = ["Trajectory", "finite_difference_slopes"]


def finite_difference_slopes(times: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Derivatives at the samples: Catmull-Rom in the interior, one-sided at the ends.

    Parameters
    ----------
    times : (n,) strictly increasing, seconds (n >= 2).
    values : (n, d) samples.

    Returns
    -------
    (n, d) derivative estimates ``dy/dt`` at each sample.
    """
    t = np.asarray(times, dtype=float)
    y = np.asarray(values, dtype=float)
    m = np.empty_like(y)
    m[0] = (y[1] - y[0]) / (t[1] - t[0])
    m[-1] = (y[-1] - y[-2]) / (t[-1] - t[-2])
    if len(t) > 2:
        m[1:-1] = (y[2:] - y[:-2]) / (t[2:] - t[:-2])[:, None]
    return m


class Trajectory:
    """A C1 Hermite-interpolated trajectory ``x(t)`` in a d-dimensional parameter space.

    Parameters
    ----------
    times : (n,) float, strictly increasing sample times in seconds (the frame times).
    values : (n, d) float (or (n,) for d = 1), the parameters at each time: in the codebook the
        concatenated shape ``p`` (Eq. 1) and appearance ``q`` (Eq. 2) parameters of a frame.

    Notes
    -----
    A single sample gives a constant trajectory. Calling outside the sampled span returns the
    nearest end value.
    """

    def __init__(self, times, values):
        t = np.asarray(times, dtype=float).reshape(-1)
        y = np.asarray(values, dtype=float)
        if y.ndim == 1:
            y = y[:, None]
        if y.ndim != 2 or len(y) != len(t):
            raise ValueError(f"values must be (n, d) with n = {len(t)} times, got {y.shape}")
        if len(t) == 0:
            raise ValueError("a trajectory needs at least one sample")
        if not (np.isfinite(t).all() and np.isfinite(y).all()):
            raise ValueError("trajectory times and values must be finite")
        if len(t) > 1 and not np.all(np.diff(t) > 0):
            raise ValueError("trajectory times must be strictly increasing")
        self.times, self.values = t, y
        self._spline = None
        if len(t) > 1:
            self._spline = CubicHermiteSpline(t, y, finite_difference_slopes(t, y), axis=0,
                                              extrapolate=False)

    @property
    def dim(self) -> int:
        """Number of parameters d."""
        return int(self.values.shape[1])

    @property
    def start(self) -> float:
        return float(self.times[0])

    @property
    def end(self) -> float:
        return float(self.times[-1])

    def __len__(self) -> int:
        return len(self.times)

    def __call__(self, t) -> np.ndarray:
        """Values at times ``t`` (scalar or (m,)) seconds: (m, d)."""
        tt = np.clip(np.atleast_1d(np.asarray(t, dtype=float)).reshape(-1), self.start, self.end)
        if self._spline is None:
            return np.repeat(self.values[:1], len(tt), axis=0)
        return np.asarray(self._spline(tt))

    def derivative(self, t) -> np.ndarray:
        """First derivative (m, d) at times ``t``; zero outside the sampled span."""
        tt = np.atleast_1d(np.asarray(t, dtype=float)).reshape(-1)
        if self._spline is None:
            return np.zeros((len(tt), self.dim))
        inside = (tt >= self.start) & (tt <= self.end)
        out = np.zeros((len(tt), self.dim))
        out[inside] = self._spline.derivative()(tt[inside])
        return out

    def sample(self, t0: float, t1: float, n: int) -> np.ndarray:
        """``n`` equidistant samples over ``[t0, t1]``, both ends included: (n, d).

        This is how the paper samples a phone's sub-trajectory (five points, Section 3.1).
        """
        if n < 1:
            raise ValueError(f"need at least one sample, got n = {n}")
        return self(np.linspace(float(t0), float(t1), int(n)))

    def resample(self, fps: float) -> "Trajectory":
        """A new trajectory sampled at ``fps`` from the start time to the end (inclusive)."""
        if not fps > 0:
            raise ValueError(f"fps must be positive, got {fps}")
        n = int(np.floor((self.end - self.start) * fps + 1e-9)) + 1
        t = self.start + np.arange(n) / float(fps)
        return Trajectory(t, self(t))

    def __repr__(self) -> str:
        return (f"Trajectory({len(self)} samples, d={self.dim}, "
                f"t=[{self.start:.3f}, {self.end:.3f}] s)")
