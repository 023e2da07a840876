"""The level loops of the compiled fits (issue #23): every iteration is one ``cv2.remap`` of the
level image at the current sampling maps and one compiled step of :mod:`core.fitting.kernels`,
which also writes the next iteration's maps; the stopping rules are those of
:class:`core.fitting.AAMFitter`'s NumPy loops (module docstring of :mod:`core.fitting.fitter`).

Each function takes one pyramid level (:class:`core.fitting.FitLevel`), the level image (2-D
float32 grey levels), the start's vertices ``S`` (n, 2) float64 and its similarity ``m, tz``
(complex: ``z -> m z + tz``), the iteration cap, the stopping threshold ``eps`` (pixels of
the level), the start's scale ``scale0`` (a fit leaving 0.2-5x of it has diverged), the
geometric stopping ratio ``predict`` (None: off) and the fit's
:class:`core.fitting.fitter.FitErrors`. It returns ``((M, t, c, S[, maps]), iterations,
converged, diverged)`` as ``AAMFitter._fit_level`` does (``maps``: the sampling maps of the
returned ``S``, reused for the final residual; absent after a divergence).
"""
from __future__ import annotations

import numpy as np

from core.fitting import kernels as K
from core.fitting.basis import mat, vec

__all__ = ["project_out", "project_out_fixed", "simultaneous"]

_NO_LIMIT = np.zeros(0)


def _iterate(advance, S, maps, m, tz, c, cap, eps, scale0, predict):
    """The loop itself: ``advance(S, S_next, m, tz)`` runs one iteration and returns ``(m,
    tz, c, move)``, ``move`` the largest vertex move (inf when not finite)."""
    S_next = np.empty_like(S)
    lo, hi = 0.2 * scale0, 5.0 * scale0
    prev_move = 0.0
    for it in range(1, cap + 1):
        m, tz, c, move = advance(it, S, S_next, m, tz)
        if not move < np.inf or not lo < abs(m) < hi:
            return (mat(m), vec(tz), c.copy(), S), it, False, True
        S, S_next = S_next, S
        if move < eps:
            return (mat(m), vec(tz), c.copy(), S, maps), it, True, False
        if predict is not None and prev_move > 0.0:
            r = move / prev_move
            if r < predict and move * r / (1.0 - r) < eps:
                return (mat(m), vec(tz), c.copy(), S, maps), it, True, False
        prev_move = move
    return (mat(m), vec(tz), c.copy(), S, maps), cap, False, False


def _limit(lim) -> np.ndarray:
    return _NO_LIMIT if lim is None else np.ascontiguousarray(lim, dtype=np.float64)


def project_out(lev, img, S, caug, m, tz, lim, cap, eps, scale0, predict, errors):
    """Project-out without fixed points (:func:`core.fitting.kernels.project_out_step`).
    ``caug`` = (1, c) (updated in place), ``lim`` the +-3 sd clamp or None. The error image of
    every iteration is kept for ``errors`` (its residual is computed when read)."""
    sm = lev.sampler
    remap = sm.remap
    head = (lev.A0, lev.R, lev.TTB, lev.sim2, lev.sim_Gu, lev.shape_Gu, lev.s0_Qs, caug)
    lim = _limit(lim)
    S = np.ascontiguousarray(S, dtype=np.float64)
    maps = sm.maps(S)
    E = np.empty((cap, lev.n_pixels), np.float32)
    c, A = caug[1:], lev.A

    def advance(it, S, S_next, m, tz):
        e0 = E[it - 1]
        m, tz, move = K.project_out_step(remap(img, maps), *head, m, tz, lim, S, S_next, e0,
                                         sm.vi, sm.wt, sm.starts, sm.k, maps)
        errors.append_pending(A, e0)
        return m, tz, c, move

    return _iterate(advance, S, maps, m, tz, c, cap, eps, scale0, predict)


def simultaneous(lev, img, S, caug, m, tz, lim, cap, eps, scale0, predict, errors,
                 alternating: bool):
    """Simultaneous (or, with ``alternating``, alternating) inverse compositional
    (:func:`core.fitting.kernels.simultaneous_step`; the level has the packed quadratic forms,
    ``FitLevel.K2``)."""
    sm = lev.sampler
    remap = sm.remap
    head = (lev.A0, lev.A, lev.G0.reshape(-1), lev.grad_nb, lev.grad_coef, lev.warp.bary,
            lev.Q, lev.K2, np.ascontiguousarray(lev._ij_flat, dtype=np.int64),
            np.ascontiguousarray(lev._ab_full, dtype=np.int64), lev.L,
            np.zeros(lev.n_appearance))                    # lambda, updated in place
    geo = (lev.TTB, lev.sim2, lev.sim_Gu, lev.shape_Gu, lev.s0_Qs, caug)
    lim = _limit(lim)
    S = np.ascontiguousarray(S, dtype=np.float64)
    maps = sm.maps(S)
    c = caug[1:]

    def advance(it, S, S_next, m, tz):
        mode = 2 if alternating else (0 if it == 1 else 1)
        m, tz, move, err = K.simultaneous_step(remap(img, maps), *head, mode, *geo, m, tz, lim,
                                               S, S_next, sm.vi, sm.wt, sm.starts, sm.k, maps)
        errors.append(err)
        return m, tz, c, move

    return _iterate(advance, S, maps, m, tz, c, cap, eps, scale0, predict)


def project_out_fixed(lev, img, S, m, tz, c, fixed, P, P_unit, cap, eps, scale0, predict,
                      errors):
    """Project-out with user-fixed points (:func:`core.fitting.kernels.
    project_out_fixed_step`): ``fixed`` = (mask (n,) bool, positions (n, 2)) in level pixels,
    ``P``, ``P_unit`` the weighted projection (``AAMFitter._fit_level_general``), ``c`` the
    start's shape coefficients."""
    sm = lev.sampler
    remap = sm.remap
    head = (lev.A0, lev.R, lev.Q, lev.vertex_map,
            np.ascontiguousarray(fixed[0], dtype=np.bool_),
            np.ascontiguousarray(fixed[1], dtype=np.float64),
            np.ascontiguousarray(P, dtype=np.float64),
            np.ascontiguousarray(P_unit, dtype=np.float64), lev.sim_from_c, lev.s0_Qs)
    S = np.ascontiguousarray(S, dtype=np.float64)
    maps = sm.maps(S)
    E = np.empty((cap, lev.n_pixels), np.float32)
    A = lev.A

    def advance(it, S, S_next, m, tz):
        e0 = E[it - 1]
        m, tz, c, move = K.project_out_fixed_step(remap(img, maps), *head, m, tz, S, S_next,
                                                  e0, sm.vi, sm.wt, sm.starts, sm.k, maps)
        errors.append_pending(A, e0)
        return m, tz, c, move

    return _iterate(advance, S, maps, m, tz, np.asarray(c, float), cap, eps, scale0, predict)
