"""Compiled kernels of one fitting iteration (issue #23), with Numba.

The NumPy iteration of :mod:`core.fitting.fitter` was a sequence of ~30 small calls (warp
positions, residual, products, the similarity loop), each paying a few microseconds of
dispatch, more than its arithmetic on a 9,400-pixel model. Here an iteration is two calls:
``cv2.remap`` (OpenCV's vectorised bilinear sampling, unchanged) and one compiled step.

* :func:`positions` -- the sampling maps of :class:`core.fitting.basis.WarpSampler`: each run
  of pixels' start and step as the same float64 sums of its three vertices, rounded to
  float32, and ``start + k step`` per pixel in float32, so the maps (and the samples) are
  bit-identical to ``PiecewiseAffineWarp.to_base``'s.
* :func:`project_out_step` -- the rest of a project-out iteration of
  ``AAMFitter._fit_level_fast``: ``e0 = I(W) - A0``, ``dc = R e0``, the composition and
  projection in the reference frame from ``TTB``, the similarity as complex scalars, the +-3
  sd clamp, the next vertices, their largest move, and the next iteration's maps.
* :func:`project_out_fixed_step` -- the same with user-fixed points (the Annotate view's F,
  the Track view's re-fit): the composition through the vertices and the weighted projection.
* :func:`simultaneous_step` -- the same for the simultaneous / alternating algorithms: ``A
  e0``, ``|e0|^2``, the template gradient times ``e0``, ``SD^T e0`` and the Hessian terms
  from the packed quadratic forms (:func:`template_terms`) without temporaries, the Schur
  complement's solve, the appearance update.

Products over pixels are reductions compiled with ``fastmath`` (reassociated, vectorised):
equal to BLAS's to float32 rounding, as BLAS's own results are between builds and CPUs.

Shapes: ``S`` (n_points, 2) float64 image pixels, x then y; ``maps`` (n_pad, 2) float32 x then y
(the warp's layout, ``n_pad >= n_pix``); ``rem`` (n_pad,) float32 remapped samples; ``A0``
(n_pix,) float32 grey levels; ``R`` (nq, n_pix) float32; ``TTB`` (1 + k, 2 nq^2 + 2 nq) float64;
``caug`` (1 + k,) float64 = (1, c), c the shape coefficients (reference pixels).
"""
from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["positions", "project_out_step", "project_out_fixed_step", "simultaneous_step",
           "template_terms",
           "similarity_to", "project_vertices", "residual_rms"]

_EXACT = dict(cache=True, nogil=True, error_model="numpy", boundscheck=False)
_FAST = dict(_EXACT, fastmath=True)


@njit(**_EXACT)
def _run_sum(wt, row, j, S, a, b, c, d):
    """``wt[row, 0, j] S[a, d] + wt[row, 1, j] S[b, d] + wt[row, 2, j] S[c, d]`` in float64, in
    that order (``PiecewiseAffineWarp._positions``' sums)."""
    acc = wt[row, 0, j] * S[a, d]
    acc += wt[row, 1, j] * S[b, d]
    acc += wt[row, 2, j] * S[c, d]
    return acc


@njit(**_EXACT)
def positions(vi, wt, S, starts, kk, maps):
    """Sampling maps of shape ``S`` into ``maps`` (n_pad, 2) float32.

    ``vi`` (3, r) vertex ids and ``wt`` (2, 3, r) weights of each run's start (``wt[0]``) and
    per-pixel step (``wt[1]``); ``starts`` (r + 1,) first pixel of each run; ``kk`` (n_pad,)
    float32 offset of each pixel in its run. The start and step are rounded to float32 and a
    pixel's position is ``step k + start`` in float32: ``to_base``'s arithmetic, so the maps
    are bit-identical to its."""
    for j in range(vi.shape[1]):
        a, b, c = vi[0, j], vi[1, j], vi[2, j]
        sx = np.float32(_run_sum(wt, 0, j, S, a, b, c, 0))
        sy = np.float32(_run_sum(wt, 0, j, S, a, b, c, 1))
        tx = np.float32(_run_sum(wt, 1, j, S, a, b, c, 0))
        ty = np.float32(_run_sum(wt, 1, j, S, a, b, c, 1))
        for p in range(starts[j], starts[j + 1]):
            k = kk[p]
            maps[p, 0] = np.float32(tx * k) + sx
            maps[p, 1] = np.float32(ty * k) + sy


@njit(**_FAST)
def _residual_dot(rem, A0, R, e0, dc):
    """``e0 = rem[:n_pix] - A0`` and ``dc = R e0`` (float32 lanes, float64 result)."""
    n = A0.shape[0]
    for p in range(n):
        e0[p] = rem[p] - A0[p]
    for i in range(R.shape[0]):
        acc = np.float32(0.0)
        for p in range(n):
            acc += R[i, p] * e0[p]
        dc[i] = acc


@njit(**_EXACT)
def _similarity_passes(Gs, m, tz):
    """The similarity ``z -> m z + tz`` re-estimated to convergence (up to 4 passes): each pass
    reads its increment ``(al, be, tx, ty) = Gs v`` with ``v = (Re w, Im w, Re w tz, Im w
    tz, 1)``, ``w = 1 / m`` (``Gs`` (4, 5): the projection is linear in ``N^-1``), then
    ``tz += m (tx + i ty)``, ``m *= 1 + al + i be``. Returns (m, tz, v of the last pass)."""
    v = np.empty(5)
    for _ in range(4):
        w = 1.0 / m
        wt = w * tz
        v[0], v[1], v[2], v[3], v[4] = w.real, w.imag, wt.real, wt.imag, 1.0
        al = be = tx = ty = 0.0
        for col in range(5):
            al += Gs[0, col] * v[col]
            be += Gs[1, col] * v[col]
            tx += Gs[2, col] * v[col]
            ty += Gs[3, col] * v[col]
        tz += m * complex(tx, ty)
        m *= complex(1.0 + al, be)
        if max(abs(al), abs(be)) < 1e-10 and max(abs(tx), abs(ty)) < 1e-8:
            break
    return m, tz, v


@njit(**_EXACT)
def _compose(caug, TTB, dc, sim2, sim_Gu, shape_Gu, nq):
    """The composition (N o W) o (N o W)(dc)^-1 and its projection in the reference frame
    (``AAMFitter._fit_level_fast``, ``FitLevel._composition_tensor``): returns the similarity
    increment (m1, t1) and writes the new shape coefficients into ``caug[1:]``."""
    B = 2 * nq * nq
    ncol = TTB.shape[1]
    X = np.zeros(ncol)
    for j in range(caug.shape[0]):
        cj = caug[j]
        for q in range(ncol):
            X[q] += cj * TTB[j, q]
    z = np.empty(2 * nq)
    for a in range(2 * nq):
        acc = 0.0
        for b in range(nq):
            acc += X[a * nq + b] * dc[b]
        z[a] = X[B + a] - acc
    g = np.zeros(8)
    for r in range(8):
        acc = 0.0
        for a in range(2 * nq):
            acc += sim2[r, a] * z[a]
        g[r] = acc
    Gs = np.empty((4, 5))
    for r in range(4):
        Gs[r, 0], Gs[r, 1] = g[r], g[4 + r]
        Gs[r, 2], Gs[r, 3], Gs[r, 4] = sim_Gu[r, 0], sim_Gu[r, 1], sim_Gu[r, 2]
    m1, t1, v = _similarity_passes(Gs, 1.0 + 0j, 0j)
    for i in range(caug.shape[0] - 1):
        caug[1 + i] = (v[0] * z[4 + i] + v[1] * z[nq + 4 + i] + v[2] * shape_Gu[i, 0]
                       + v[3] * shape_Gu[i, 1] + shape_Gu[i, 2])
    return m1, t1


@njit(**_EXACT)
def _next_vertices(s0_Qs, caug, m, tz, S, S_next):
    """``S_next = N(s0 + Q_s c)`` (n, 2) and the largest coordinate move from ``S`` (inf when
    a vertex is not finite)."""
    move = 0.0
    nk = caug.shape[0]
    for v in range(S.shape[0]):
        zx = 0.0
        zy = 0.0
        for j in range(nk):
            zx += s0_Qs[2 * v, j] * caug[j]
            zy += s0_Qs[2 * v + 1, j] * caug[j]
        z = complex(zx, zy) * m + tz
        S_next[v, 0] = z.real
        S_next[v, 1] = z.imag
        dx, dy = abs(z.real - S[v, 0]), abs(z.imag - S[v, 1])
        if not (dx < np.inf and dy < np.inf):
            move = np.inf
        elif move < np.inf:
            move = max(move, dx, dy)
    return move


@njit(**_EXACT)
def _advance(caug, TTB, dc, sim2, sim_Gu, shape_Gu, nq, m, tz, lim, s0_Qs, S, S_next, vi, wt,
             starts, kk, maps):
    """After the increment ``dc``: the composition and projection (:func:`_compose`), the new
    similarity, the +-3 sd clamp (``lim`` (k,), or empty), the next vertices into ``S_next``
    and, when finite, their maps. Returns (m, tz, move)."""
    m1, t1 = _compose(caug, TTB, dc, sim2, sim_Gu, shape_Gu, nq)
    tz = tz + m * t1
    m = m * m1
    k = caug.shape[0] - 1
    if lim.shape[0] == k:
        for i in range(k):
            caug[1 + i] = min(max(caug[1 + i], -lim[i]), lim[i])
    move = _next_vertices(s0_Qs, caug, m, tz, S, S_next)
    if move < np.inf:
        positions(vi, wt, S_next, starts, kk, maps)
    return m, tz, move


@njit(**_EXACT)
def project_out_step(rem, A0, R, TTB, sim2, sim_Gu, shape_Gu, s0_Qs, caug, m, tz, lim,
                     S, S_next, e0, vi, wt, starts, kk, maps):
    """One project-out iteration after the remap (module docstring).

    ``rem`` the samples at ``S``'s maps; writes ``e0``, updates ``caug`` in place, writes the
    next vertices ``N(s0 + Q_s c)`` into ``S_next`` and, when they are finite, their maps into
    ``maps``. ``lim`` (k,) the clamp, or empty. Returns (m, tz, move): the new similarity
    and the largest vertex move (inf when a vertex is not finite)."""
    nq = R.shape[0]
    dc = np.empty(nq)
    _residual_dot(rem, A0, R, e0, dc)
    m, tz, move = _advance(caug, TTB, dc, sim2, sim_Gu, shape_Gu, nq, m, tz, lim, s0_Qs, S,
                           S_next, vi, wt, starts, kk, maps)
    return m, tz, move


@njit(**_FAST)
def _appearance_pass(e0, A, lam, fused):
    """One pass over the appearance rows ``A`` (m, n_pix): ``A e0`` (m,) float64 and the
    template's variable part ``T = sum_i lam_i A_i`` (n_pix,) float32 for ``lam`` (m,); with
    ``fused`` False, ``lam`` is first set to ``A e0`` (a second pass)."""
    m, n = A.shape
    lam_best = np.empty(m)
    T = np.zeros(n, np.float32)
    if fused:
        for i in range(m):
            li = np.float32(lam[i])
            acc = np.float32(0.0)
            for p in range(n):
                acc += A[i, p] * e0[p]
                T[p] += li * A[i, p]
            lam_best[i] = acc
        return lam_best, T
    for i in range(m):
        acc = np.float32(0.0)
        for p in range(n):
            acc += A[i, p] * e0[p]
        lam_best[i] = acc
    lam[:] = lam_best
    for i in range(m):
        li = np.float32(lam[i])
        for p in range(n):
            T[p] += li * A[i, p]
    return lam_best, T


@njit(**_FAST)
def template_terms(e0, T, G0f, nb, coef, starts, vi, bary, Q, lam, K2, ij_flat, ab_full, L):
    """The simultaneous / alternating iteration's terms for the template ``A0 + T``, ``T =
    sum_i lam_i A_i`` (grey models with the packed quadratic forms, ``FitLevel.K2``).

    The template's gradient is ``G0 + grad T``: ``G0f`` (2 n_pix,) the mean's, x and y per
    pixel, and ``grad T`` by central differences over the reference image extended by the
    nearest mask pixel (``nb`` (n_pix, 4) mask-pixel indices right, left, below, above;
    ``coef`` (n_pix, 2) 0.5, or 1 at the image border: ``np.gradient``'s, so it equals
    ``sum_i lam_i G_i``). ``SD^T e0 = J^T (g e0)`` through the vertices: each run of pixels
    (``starts``, ``vi`` (3, r)) adds ``bary`` (n_pix, 3) times ``g e0`` to its triangle's
    vertices, then ``Q^T`` (``Q`` (2n, nq)). Returns ``(SD^T e0 (nq,), H = SD^T SD (nq,
    nq), Cm = A SD (m, nq))`` float64 (``FitLevel.hessian_terms``)."""
    n = e0.shape[0]
    nq = Q.shape[1]
    h = np.zeros(Q.shape[0])
    for j in range(vi.shape[1]):
        p0, p1 = starts[j], min(starts[j + 1], n)
        if p0 >= p1:
            continue
        h0x = h0y = h1x = h1y = h2x = h2y = np.float32(0.0)
        for p in range(p0, p1):
            gx = (G0f[2 * p] + (T[nb[p, 0]] - T[nb[p, 1]]) * coef[p, 0]) * e0[p]
            gy = (G0f[2 * p + 1] + (T[nb[p, 2]] - T[nb[p, 3]]) * coef[p, 1]) * e0[p]
            b0, b1, b2 = bary[p, 0], bary[p, 1], bary[p, 2]
            h0x += b0 * gx
            h0y += b0 * gy
            h1x += b1 * gx
            h1y += b1 * gy
            h2x += b2 * gx
            h2y += b2 * gy
        v0, v1, v2 = vi[0, j], vi[1, j], vi[2, j]
        h[2 * v0] += h0x
        h[2 * v0 + 1] += h0y
        h[2 * v1] += h1x
        h[2 * v1 + 1] += h1y
        h[2 * v2] += h2x
        h[2 * v2 + 1] += h2y
    sd_e0 = np.zeros(nq)
    for q in range(Q.shape[0]):
        hq = h[q]
        for a in range(nq):
            sd_e0[a] += Q[q, a] * hq
    m = lam.shape[0]
    lt = np.empty(m + 1, np.float32)        # H = sum_{i<=j} lt_i lt_j K_ij, Cm = sum lt_i L_i
    lt[0] = 1.0
    for i in range(m):
        lt[i + 1] = np.float32(lam[i])
    npair, nab = K2.shape
    upper = np.zeros(nab, np.float32)
    for s in range(npair):
        f = ij_flat[s]
        wgt = lt[f // (m + 1)] * lt[f % (m + 1)]
        for t in range(nab):
            upper[t] += wgt * K2[s, t]
    H = np.empty((nq, nq))
    for a in range(nq):
        for b in range(nq):
            H[a, b] = upper[ab_full[a, b]]
    Cf = np.zeros(m * nq, np.float32)
    for i in range(m + 1):
        li = lt[i]
        for t in range(m * nq):
            Cf[t] += li * L[i, t]
    Cm = np.empty((m, nq))
    for i in range(m):
        for b in range(nq):
            Cm[i, b] = Cf[i * nq + b]
    return sd_e0, H, Cm


@njit(**_FAST)
def _residual(rem, A0):
    """``e0 = rem[:n_pix] - A0`` (n_pix,) float32 and ``|e0|^2``."""
    n = A0.shape[0]
    e0 = np.empty(n, np.float32)
    ee = np.float32(0.0)
    for p in range(n):
        e0[p] = rem[p] - A0[p]
        ee += e0[p] * e0[p]
    return e0, np.float64(ee)


@njit(**_EXACT)
def simultaneous_step(rem, A0, A, G0f, nb, coef, bary, Q, K2, ij_flat, ab_full, L, lam, mode,
                      TTB, sim2, sim_Gu, shape_Gu, s0_Qs, caug, m, tz, lim, S, S_next, vi, wt,
                      starts, kk, maps):
    """One simultaneous (``mode`` 1) or alternating (``mode`` 2) iteration after the remap
    (``AAMFitter._fit_level_fast``); ``mode`` 0: the first simultaneous one (lambda from the
    residual). ``lam`` (m,) float64 is updated in place, the rest as
    :func:`project_out_step`. Returns (m, tz, move, rms residual before the step)."""
    n = A0.shape[0]
    nq = Q.shape[1]
    e0, ee = _residual(rem, A0)
    # the template is the best fit (first simultaneous iteration, alternating) or lam
    lam_best, T = _appearance_pass(e0, A, lam, mode == 1)
    sd_e0, H, Cm = template_terms(e0, T, G0f, nb, coef, starts, vi, bary, Q, lam, K2,
                                  ij_flat, ab_full, L)
    ll = 0.0
    for i in range(lam_best.shape[0]):
        ll += lam_best[i] * lam_best[i]
    err = np.sqrt(max(ee - ll, 0.0) / n)
    if mode == 2:
        dc = np.linalg.solve(H, sd_e0 - Cm.T @ lam)
    else:
        dc = np.linalg.solve(H - Cm.T @ Cm, sd_e0 - Cm.T @ lam_best)
        lam += (lam_best - lam) - Cm @ dc
    m, tz, move = _advance(caug, TTB, dc, sim2, sim_Gu, shape_Gu, nq, m, tz, lim, s0_Qs, S,
                           S_next, vi, wt, starts, kk, maps)
    return m, tz, move, err


@njit(**_EXACT)
def similarity_to(S, s0c, s0c_norm, s0_mean):
    """The least-squares similarity ``z -> m z + t`` of the base mesh to ``S`` (n, 2):
    ``s0c`` (n,) complex the mesh about its centroid ``s0_mean``, ``s0c_norm`` its squared
    norm (``FitLevel.similarity_to``). Returns (m, t) complex."""
    n = S.shape[0]
    re = 0.0
    im = 0.0
    sx = 0.0
    sy = 0.0
    for v in range(n):
        a, b = s0c[v].real, s0c[v].imag
        x, y = S[v, 0], S[v, 1]
        re += a * x + b * y
        im += a * y - b * x
        sx += x
        sy += y
    m = complex(re, im) / s0c_norm
    return m, complex(sx / n, sy / n) - m * s0_mean


@njit(**_EXACT)
def project_vertices(S, P, P_unit, sim_from_c, m, tz):
    """``AAMFitter._project``: the image vertices S (n, 2) onto ``N(s0 + Q_s c; m, t)`` with
    the projection ``P`` (nq, 2n) (``Q^T``, or the weighted one with fixed points), ``P_unit``
    = ``P [1, i, s0]`` (nq, 3), ``sim_from_c`` (4, 4); (m, tz) the similarity to start the
    passes from. Returns (m, tz, c (k,))."""
    nq, n2 = P.shape
    G = np.empty((nq, 5))
    for a in range(nq):
        g0 = 0.0
        g1 = 0.0
        for v in range(n2 // 2):
            x, y = S[v, 0], S[v, 1]
            px, py = P[a, 2 * v], P[a, 2 * v + 1]
            g0 += px * x + py * y
            g1 += py * x - px * y            # P (i z): i (x + iy) = -y + ix
        G[a, 0] = g0
        G[a, 1] = g1
        G[a, 2] = -P_unit[a, 0]
        G[a, 3] = -P_unit[a, 1]
        G[a, 4] = -P_unit[a, 2]
    Gs = np.zeros((4, 5))
    for r in range(4):
        for col in range(5):
            acc = 0.0
            for a in range(4):
                acc += sim_from_c[r, a] * G[a, col]
            Gs[r, col] = acc
    m, tz, v = _similarity_passes(Gs, m, tz)
    c = np.empty(nq - 4)
    for i in range(nq - 4):
        acc = 0.0
        for col in range(5):
            acc += G[4 + i, col] * v[col]
        c[i] = acc
    return m, tz, c


@njit(**_FAST)
def residual_rms(rem, A0, A):
    """RMS of ``e0 = rem[:n_pix] - A0`` after its best fit by the orthonormal rows of ``A``
    (m, n_pix): ``sqrt((|e0|^2 - |A e0|^2) / n_pix)``."""
    n = A0.shape[0]
    e0, ee = _residual(rem, A0)
    ll = 0.0
    for i in range(A.shape[0]):
        acc = np.float32(0.0)
        for p in range(n):
            acc += A[i, p] * e0[p]
        ll += np.float64(acc) * np.float64(acc)
    return np.sqrt(max(np.float64(ee) - ll, 0.0) / n)


@njit(**_EXACT)
def project_out_fixed_step(rem, A0, R, Q, vertex_map, fmask, fpos, P, P_unit, sim_from_c,
                           s0_Qs, m, tz, S, S_next, e0, vi, wt, starts, kk, maps):
    """One project-out iteration with user-fixed points (``AAMFitter._fit_level_general``):
    ``dc = R e0``; the composition through the vertices (each moved by ``-J(S) (Q dc)_v``,
    ``J`` the area-weighted affine of the triangles around it, ``vertex_map`` (2n, n)); the
    fixed vertices (``fmask`` (n,) bool) set to ``fpos`` (n, 2); the weighted projection
    ``P`` (:func:`project_vertices`); the next vertices into ``S_next`` and their maps.
    Returns (m, tz, c, move)."""
    nq = R.shape[0]
    n = S.shape[0]
    dc = np.empty(nq)
    _residual_dot(rem, A0, R, e0, dc)
    d = np.zeros(2 * n)
    for q in range(2 * n):
        acc = 0.0
        for a in range(nq):
            acc += Q[q, a] * dc[a]
        d[q] = acc
    S_new = np.empty((n, 2))
    for v in range(n):
        if fmask[v]:
            S_new[v, 0], S_new[v, 1] = fpos[v, 0], fpos[v, 1]
            continue
        for r in range(2):
            j0 = 0.0
            j1 = 0.0
            for u in range(n):
                j0 += vertex_map[2 * v, u] * S[u, r]
                j1 += vertex_map[2 * v + 1, u] * S[u, r]
            S_new[v, r] = S[v, r] - (j0 * d[2 * v] + j1 * d[2 * v + 1])
    m, tz, c = project_vertices(S_new, P, P_unit, sim_from_c, m, tz)
    caug = np.empty(c.shape[0] + 1)
    caug[0] = 1.0
    caug[1:] = c
    move = _next_vertices(s0_Qs, caug, m, tz, S, S_next)
    if move < np.inf:
        positions(vi, wt, S_next, starts, kk, maps)
    return m, tz, c, move
