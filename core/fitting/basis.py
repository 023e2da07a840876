"""Precomputation for inverse-compositional AAM fitting (Matthews & Baker 2004), per pyramid level.

One :class:`FitLevel` holds everything :class:`core.fitting.AAMFitter` needs at one resolution, all
computed once (menpofit style), so that an iteration is a warp, a few matrix-vector products and
the vertex composition.

Notation (Matthews & Baker 2004, "Active Appearance Models Revisited", IJCV 60(2))
------------------------------------------------------------------------------------
Section and equation numbers refer to the IJCV article (the CMU technical report
CMU-RI-TR-03-02 numbers them differently); the shape and appearance models are the project's
Eq. 1 / Eq. 2 (:mod:`core.model`).

* ``s0`` -- base mesh, (n, 2) reference-frame pixels of this level (M&B's s0).
* ``Q`` -- (2n, 4 + k) orthonormal columns: the similarity basis ``s*_1..s*_4`` (M&B
  Sec. 4.2.2: s0, its 90-degree rotation, x and y translation) then the shape modes ``s_i``,
  orthonormalised together (Gram-Schmidt, in that order). Flattened as
  ``(x1, y1, ..., xn, yn)``. Its coefficients are the warp parameters ``(q, p)`` of N o W.
* ``A0``, ``A`` -- mean appearance (n_feat,) and orthonormal appearance images (m, n_feat)
  (M&B's A0(x), A_i(x); appearance parameters ``lambda``), grey levels 0..255;
  ``n_feat = n_pix * C`` with C = 1 (grey) or 3 (RGB, pixel-major ``(r, g, b)`` like
  :class:`core.model.AppearanceModel`).
* ``J`` -- (n_pix, 2, 4 + k) warp Jacobian dW/d(q, p) at the identity (M&B Eq. 33-35): a
  pixel with barycentric weights ``b_v`` on its triangle's vertices moves by
  ``sum_v b_v Q[v]`` (each vertex contributes its basis displacement, weighted).
* ``G0``, ``G`` -- gradients of A0 and of each A_i in the reference frame (n_pix, C, 2) and
  (m, n_pix, C, 2), x then y, grey levels per pixel; computed on the reference image with the
  values outside the mask extended from the nearest mask pixel, so differences at the mask
  border are one-sided (no false edge against the black outside).
* project-out (M&B Sec. 4.2): ``SD = G0 . J`` (steepest-descent images
  ``grad A0 dW/dp``), ``SD_po = SD - A^T A SD`` (appearance projected out),
  ``H = SD_po^T SD_po`` (Gauss-Newton Hessian) and ``R = H^-1 SD_po^T`` (nq, n_feat), so
  ``dc = R (I(W) - A0)``.
* simultaneous / alternating (Gross, Matthews & Baker 2005; Papandreou & Maragos 2008 fast
  SIC): the steepest-descent images for the template ``A0 + sum_i lambda_i A_i`` are
  ``SD(lambda) = sum_i lt_i SD_i`` with ``lt = (1, lambda)`` and ``SD_i = G_i . J``, so the
  Hessian ``SD^T SD = sum_ij lt_i lt_j K_ij`` and the cross term ``A SD = sum_i lt_i L_i`` are
  quadratic / linear in ``lambda``: ``K_ij = SD_i^T SD_j`` (packed by symmetry: pairs i <= j,
  entries a <= b) and ``L_i = A SD_i`` are precomputed when they fit in memory
  (``n_feat (m+1) nq <= 2.5e7``), else formed per iteration.

The per-iteration matrix-vector products use :func:`mv` / :func:`vm` (BLAS GEMV, run on one
thread by :func:`core.fitting.single_threaded_blas`, see :func:`mv`).
"""
from __future__ import annotations

import cv2
import numpy as np
from scipy.ndimage import distance_transform_edt

from core.model.warp import PiecewiseAffineWarp
from core.shape.align import Similarity

__all__ = ["LUMA", "FitLevel", "WarpSampler", "similarity_basis", "extend_outside",
           "pyramid_images", "mv", "vm", "mat", "vec"]

LUMA = np.array([0.299, 0.587, 0.114])   # ITU-R BT.601, as cv2.COLOR_RGB2GRAY
_MAX_K_ELEMENTS = 25_000_000            # n_feat * (m+1) * nq above which K is not precomputed


def mat(m: complex) -> np.ndarray:
    """The 2x2 matrix ``[[a, -b], [b, a]]`` of the similarity ``z -> m z``, ``m = a + ib``."""
    return np.array([[m.real, -m.imag], [m.imag, m.real]])


def vec(t: complex) -> np.ndarray:
    """``(Re t, Im t)``: a translation as a vector."""
    return np.array([t.real, t.imag])


def mv(M: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``M @ v`` (BLAS GEMV). Call inside :func:`core.fitting.single_threaded_blas`: on a busy
    2-core machine multithreaded OpenBLAS GEMV was measured 5-130x slower than one thread;
    one thread runs a 55 x 9,503 float32 product in ~25 us (``np.einsum``: ~65 us)."""
    return M @ v


def vm(v: np.ndarray, M: np.ndarray) -> np.ndarray:
    """``v @ M`` (BLAS GEMV, see :func:`mv`)."""
    return v @ M


def similarity_basis(s0: np.ndarray) -> np.ndarray:
    """(2n, 4) raw similarity basis of the mesh ``s0`` (n, 2): the centred mesh, its 90-degree
    rotation ``(-y, x)``, x and y translation (M&B Sec. 4.2.2; centring keeps the span)."""
    c = s0 - s0.mean(axis=0)
    n = len(s0)
    tx, ty = np.tile([1.0, 0.0], n), np.tile([0.0, 1.0], n)
    return np.stack([c.ravel(), np.stack([-c[:, 1], c[:, 0]], 1).ravel(), tx, ty], axis=1)


def _orthonormal_columns(B: np.ndarray, tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """Gram-Schmidt (QR) of the columns of B in order, signs kept (diag R > 0).

    Returns (Q, R) with ``B = Q R``; columns whose residual is negligible are dropped (and the
    matching rows of R)."""
    q, r = np.linalg.qr(B)
    d = np.diag(r)
    sign = np.where(d < 0, -1.0, 1.0)
    q, r = q * sign, r * sign[:, None]
    keep = np.abs(np.diag(r)) > tol * max(np.abs(d).max(), 1e-300)
    return q[:, keep], r[keep]


def extend_outside(img: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Fill the pixels outside ``mask`` (h, w) bool with the value of the nearest mask pixel.

    ``img`` is (h, w) or (h, w, C) or (N, h, w[, C]) (stacked images); returns a float32 copy.
    """
    _, (iy, ix) = distance_transform_edt(~mask, return_indices=True)
    if img.shape[:2] == mask.shape:
        return np.ascontiguousarray(img[iy, ix], dtype=np.float32)
    return np.ascontiguousarray(img[:, iy, ix], dtype=np.float32)


def _gradient(img: np.ndarray) -> np.ndarray:
    """Central-difference gradient of (h, w, C) -> (h, w, C, 2), x then y."""
    gy, gx = np.gradient(img, axis=(0, 1))
    return np.stack([gx, gy], axis=-1).astype(np.float32)


class WarpSampler:
    """:meth:`PiecewiseAffineWarp.to_base` of a grey float32 image with its maps precomputed
    (issue #23): the warp's runs of pixels sharing a triangle and a row get their start
    position and per-pixel step from their three vertices (the weights ``to_base`` uses, the
    same float64 sums), the per-pixel positions are ``start + k step`` in the same float32
    arithmetic (:func:`core.fitting.kernels.positions`, compiled), so the samples of the one
    ``cv2.remap`` are bit-identical to ``to_base``. Finite shapes only (the fitter checks
    them); read-only, thread-safe.

    Attributes: ``vi`` (3, r) int64 vertex ids and ``wt`` (2, 3, r) float64 weights of each
    run's start and step, ``starts`` (r + 1,) int64 first pixel of each run, ``k`` (n_pad,)
    float32 offset of each pixel in its run, ``layout`` (rows, cols) of the maps (``rows *
    cols = n_pad >= n_pixels``, the last run is padding)."""

    def __init__(self, warp: PiecewiseAffineWarp):
        from core.fitting import kernels          # Numba: imported when a fitter is built

        self._positions = kernels.positions
        self.n_pixels, self.layout = warp.n_pixels, warp._layout
        self.vi = np.ascontiguousarray(warp._run_vi, dtype=np.int64)         # (3, r)
        self.wt = np.ascontiguousarray(warp._run_w, dtype=np.float64)        # (2, 3, r)
        self.starts = np.r_[0, np.cumsum(warp._run_counts)].astype(np.int64)
        self.k = np.ascontiguousarray(warp._k, dtype=np.float32)
        self.n_runs = self.vi.shape[1]

    def maps(self, S: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """(n_pad, 2) float32 x, y of every base pixel (plus layout padding) for shape S
        ((n, 2) float64, finite), into ``out`` if given."""
        if out is None:
            out = np.empty((len(self.k), 2), np.float32)
        self._positions(self.vi, self.wt, np.ascontiguousarray(S, dtype=np.float64),
                        self.starts, self.k, out)
        return out

    def positions(self, S: np.ndarray) -> np.ndarray:
        """(n_pad,) complex64 x + iy of every base pixel (plus layout padding) for shape S."""
        return self.maps(S).view(np.complex64).ravel()

    def remap(self, img: np.ndarray, maps: np.ndarray) -> np.ndarray:
        """Samples of an image (h, w) float32, or (h, w, C), at ``maps`` (n_pad, 2), zero
        outside it: (n_pad * C,) of the image's dtype, pixel-major."""
        out = cv2.remap(img, maps.reshape(*self.layout, 2), None, cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_CONSTANT, borderValue=0.0)
        return out.reshape(-1)

    def sample(self, img: np.ndarray, S: np.ndarray) -> np.ndarray:
        """``warp.to_base(img, S)`` for a 2-D float32 image and a finite (n, 2) float64 S:
        (n_pix,) float32 (a fresh array)."""
        return self.remap(img, self.maps(S))[: self.n_pixels]


def _gradient_stencil(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_gradient` of an image extended outside ``mask`` (h, w) by its nearest mask
    pixel (:func:`extend_outside`), at the mask pixels, as a stencil on the mask pixels'
    values: ``nb`` (n_pix, 4) int64 mask-pixel indices of the right, left, lower and upper
    neighbours' values and ``coef`` (n_pix, 2) float32, so that ``gx = (v[nb0] - v[nb1])
    coef0`` and ``gy = (v[nb2] - v[nb3]) coef1`` (``np.gradient``: central differences, one
    sided at the image border)."""
    h, w = mask.shape
    _, (iy, ix) = distance_transform_edt(~mask, return_indices=True)
    index = np.full(mask.shape, -1, np.int64)
    index[mask] = np.arange(int(mask.sum()))
    near = index[iy, ix]
    ys, xs = np.nonzero(mask)
    nb = np.stack([near[ys, np.minimum(xs + 1, w - 1)], near[ys, np.maximum(xs - 1, 0)],
                   near[np.minimum(ys + 1, h - 1), xs], near[np.maximum(ys - 1, 0), xs]], 1)
    coef = np.stack([np.where((xs == 0) | (xs == w - 1), 1.0, 0.5),
                     np.where((ys == 0) | (ys == h - 1), 1.0, 0.5)], 1).astype(np.float32)
    return np.ascontiguousarray(nb), np.ascontiguousarray(coef)


def _rot90(v: np.ndarray) -> np.ndarray:
    """i * z of flattened interleaved (x1, y1, ...) vectors (rows of ``v``'s last axis)."""
    out = np.empty_like(v)
    out[..., 0::2], out[..., 1::2] = -v[..., 1::2], v[..., 0::2]
    return out


class FitLevel:
    """Fitting data for one pyramid level (see the module docstring for the names).

    Parameters
    ----------
    warp : PiecewiseAffineWarp of this level's reference frame (``warp.base_points`` = s0).
    frame_from_model : Similarity, model frame -> this level's reference pixels.
    shape_modes : (k, n, 2) orthonormal model-frame shape modes (``ShapeModel.modes``).
    mean_img : (h, w, C) float32 mean appearance image of this level, grey levels, valid
        (extended) outside the mask too.
    comp_img : (m, h, w, C) float32 appearance basis images of this level (not necessarily
        orthonormal: they are re-orthonormalised here over the mask pixels).
    algorithm : "project-out", "simultaneous" or "alternating" (what to precompute).
    scale : this level's pixels per level-0 reference pixel (1, 0.5, 0.25, ...).
    shape_sd : (k,) standard deviations of the model-frame shape parameters (for limits).
    """

    def __init__(self, warp: PiecewiseAffineWarp, frame_from_model: Similarity,
                 shape_modes: np.ndarray, mean_img: np.ndarray, comp_img: np.ndarray,
                 algorithm: str, scale: float, shape_sd: np.ndarray | None = None):
        self.warp, self.scale, self.algorithm = warp, float(scale), algorithm
        self.frame_from_model = frame_from_model
        s0 = np.asarray(warp.base_points, dtype=float)
        n = len(s0)
        self.s0, self.n_points = s0, n
        self.s0z = np.ascontiguousarray(s0).view(np.complex128).ravel()   # x + iy
        self._s0_mean = complex(self.s0z.mean())
        self._s0c = self.s0z - self._s0_mean
        self._s0c_norm = max(float(np.vdot(self._s0c, self._s0c).real), 1e-300)
        self.triangles = tri = np.asarray(warp.triangles)
        # --- shape basis: similarity (M&B Sec. 4.2.2) + shape modes, orthonormalised ----------
        Lm = frame_from_model.matrix()[:2, :2]
        raw_modes = (np.asarray(shape_modes, float) @ Lm.T).reshape(len(shape_modes), 2 * n).T
        Bs = similarity_basis(s0)
        # (tangent-space modes are already orthogonal to the similarity directions of the
        # mean, so Gram-Schmidt changes them by rounding only; other models are handled too)
        Q, Rq = _orthonormal_columns(np.c_[Bs, raw_modes])
        if Q.shape[1] < 4 or Rq.shape[0] < 4:
            raise ValueError("the base mesh has no 2-D extent (similarity basis degenerate)")
        self.Q = Q
        self.Q_shape = np.ascontiguousarray(Q[:, 4:])
        self.n_params = Q.shape[1]
        self.n_shape = self.n_params - 4
        # c_sim (4,) -> displacement field d(x) = [[al, -be], [be, al]] (x - c) + (u, v)
        r_inv = np.linalg.inv(Rq[:4, :4])
        centre = s0.mean(axis=0)
        to_field = np.zeros((4, 4))        # rows: al, be, tx, ty of d(x) = D x + t
        to_field[0] = r_inv[0]
        to_field[1] = r_inv[1]
        to_field[2] = r_inv[2] - (centre[0] * r_inv[0] - centre[1] * r_inv[1])
        to_field[3] = r_inv[3] - (centre[0] * r_inv[1] + centre[1] * r_inv[0])
        self.sim_from_c = to_field
        # the vertex projection (fitter's _project) is linear in N^-1: the constant parts
        # Q^T [1, i, s0] (2n, 3) of ``Q^T view(w (S - t) - s0)``, complex columns interleaved
        one = np.ones(n, np.complex128)
        self.unit_fields = np.stack([one.view(np.float64), (1j * one).view(np.float64),
                                     self.s0z.view(np.float64)], axis=1)
        self.Q_unit = Q.T @ self.unit_fields                                 # (nq, 3)
        # shape coefficients -> model-frame parameters p (ShapeModel): delta = Lm^-1 (Q_s c)
        modes_flat = np.asarray(shape_modes, float).reshape(len(shape_modes), 2 * n)
        qs = Q[:, 4:].T.reshape(-1, n, 2) @ np.linalg.inv(Lm).T
        self.model_p_from_c = modes_flat @ qs.reshape(-1, 2 * n).T          # (k_model, k)
        # standard deviation of each shape coefficient, reference pixels of this level
        sd = np.ones(self.n_shape) * np.inf if shape_sd is None else np.asarray(shape_sd, float)
        self.shape_sd = sd[: self.n_shape] * frame_from_model.scale
        # --- composition helpers (M&B Sec. 4.1.3) ---------------------------------------------
        # The affine of triangle t of the current warp s0 -> S has the linear part
        # A_t = [S1 - S0, S2 - S0] [s1 - s0, s2 - s0]^-1, linear in S; averaged over the
        # triangles around each vertex it is (vertex_map @ S) (2n, 2) read as [v, c, r] = A[r, c].
        e1, e2 = s0[tri[:, 1]] - s0[tri[:, 0]], s0[tri[:, 2]] - s0[tri[:, 0]]
        tri_inv = np.linalg.inv(np.stack([e1, e2], axis=2))                  # (t, 2, 2)
        inc = np.zeros((n, len(tri)))
        inc[tri.ravel(), np.repeat(np.arange(len(tri)), 3)] = 1.0
        # weighted by the triangles' reference areas: a sliver's ill-conditioned affine (iBUG
        # 0-1-2 on the jaw is 0.27 px^2 in a GRID model) would otherwise throw its vertices off
        # at every compositional update (a plain mean made real-frame fits diverge, 44 px)
        area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
        w_inc = inc * area[None, :]
        avg = w_inc / np.maximum(w_inc.sum(axis=1, keepdims=True), 1e-12)    # (n, t)
        per_tri = np.zeros((len(tri), 2, n))                                 # [t, c, j]
        for k in range(2):
            for cc in range(2):
                np.add.at(per_tri[:, cc], (np.arange(len(tri)), tri[:, k + 1]), tri_inv[:, k, cc])
                np.add.at(per_tri[:, cc], (np.arange(len(tri)), tri[:, 0]), -tri_inv[:, k, cc])
        self.vertex_map = np.einsum("vt,tcj->vcj", avg, per_tri).reshape(2 * n, n)
        self._composition_tensor()
        # --- appearance ------------------------------------------------------------------------
        mask = warp.mask
        C = mean_img.shape[-1]
        self.n_channels, self.n_pixels = C, warp.n_pixels
        self.sampler = WarpSampler(warp)
        from core.fitting.kernels import similarity_to     # compiled (imported by the sampler)

        self._similarity = similarity_to
        n_feat = self.n_pixels * C
        A0 = mean_img[mask].reshape(n_feat).astype(np.float64)
        m_raw = len(comp_img)
        if m_raw:
            A_raw = comp_img[:, mask].reshape(m_raw, n_feat).astype(np.float64)
            Aq, _ = _orthonormal_columns(A_raw.T, tol=1e-6)
            A = Aq.T
        else:
            A = np.zeros((0, n_feat))
        self.A0 = A0.astype(np.float32)
        self.A = np.ascontiguousarray(A, dtype=np.float32)
        self.n_appearance = m = len(A)
        # gradients on the (extended) reference images, sampled at the mask pixels
        G0 = _gradient(mean_img)[mask]                                       # (n_pix, C, 2)
        # --- Jacobian dW/dc at each pixel (M&B Eq. 33-35) ---------------------------------------
        Qv = Q.reshape(n, 2, self.n_params)
        bary = warp.bary.astype(np.float64)
        J = np.einsum("pk,pkdc->pdc", bary, Qv[warp.vertex_index])            # (n_pix, 2, nq)
        self.J = np.ascontiguousarray(J, dtype=np.float32)
        self.J_T = np.ascontiguousarray(self.J.reshape(self.n_pixels * 2, self.n_params).T)
        nq = self.n_params
        if algorithm == "project-out":
            SD = np.einsum("pcd,pdk->pck", G0.astype(np.float64), J).reshape(n_feat, nq)
            SD_po = SD - A.T @ (A @ SD)
            H = SD_po.T @ SD_po
            self.R = np.ascontiguousarray(np.linalg.solve(H, SD_po.T), dtype=np.float32)
            self.RA = np.ascontiguousarray(np.concatenate([self.R, self.A]))  # one product
            self.G0 = self.G = self.K2 = self.L = None
            return
        # simultaneous / alternating: gradients of every appearance image
        if m:
            # gradient of the orthonormalised A_i: rebuild their images (extended) first
            A_img = np.zeros((m,) + mask.shape + (C,), np.float32)
            A_img[:, mask] = A.reshape(m, self.n_pixels, C)
            A_img = extend_outside(A_img, mask)
            G = np.stack([_gradient(a)[mask] for a in A_img])                  # (m, n_pix, C, 2)
        else:
            G = np.zeros((0, self.n_pixels, C, 2), np.float32)
        self.G0 = np.ascontiguousarray(G0, dtype=np.float32)
        self.G = np.ascontiguousarray(G, dtype=np.float32)
        self.G_flat = self.G.reshape(m, self.n_pixels * C * 2)
        self.grad_nb, self.grad_coef = _gradient_stencil(mask)
        self.R = self.RA = None
        self.K2 = self.L = None
        if n_feat * (m + 1) * nq <= _MAX_K_ELEMENTS:
            Gt = np.concatenate([self.G0[None], self.G])                      # (m+1, n_pix, C, 2)
            SD_all = np.zeros((self.n_pixels, C, m + 1, nq), np.float32)
            for d in range(2):
                SD_all += np.einsum("ipc,pk->pcik", Gt[..., d], self.J[:, d], optimize=True)
            SD_all = SD_all.reshape(n_feat, (m + 1) * nq)
            K = (SD_all.T @ SD_all).astype(np.float64).reshape(m + 1, nq, m + 1, nq)
            K = K.transpose(0, 2, 1, 3)                                          # [i, j, a, b]
            # H = sum_ij lt_i lt_j K_ij is symmetric in (i, j) and in (a, b): keep i <= j
            # (K_ij + K_ji off the diagonal) and a <= b only, a quarter of the products
            ii, jj = np.triu_indices(m + 1)
            self._ab = np.triu_indices(nq)
            Ks = K[ii, jj] + np.where((ii != jj)[:, None, None], K[jj, ii], 0.0)
            self._ij = (ii, jj)
            self._ij_flat = ii * (m + 1) + jj
            full = np.zeros((nq, nq), np.intp)            # (a, b) -> index of its packed pair
            full[self._ab] = np.arange(len(self._ab[0]))
            full.T[self._ab] = np.arange(len(self._ab[0]))
            self._ab_full = full            # float32 halves the memory traffic per iteration (the products are bandwidth
            # bound); the Schur complement H - C^T C keeps ~6 significant digits
            self.K2 = np.ascontiguousarray(Ks[:, self._ab[0], self._ab[1]], dtype=np.float32)
            L = (self.A @ SD_all).reshape(m, m + 1, nq)
            self.L = np.ascontiguousarray(L.transpose(1, 0, 2).reshape(m + 1, m * nq),
                                          dtype=np.float32)

    def _composition_tensor(self) -> None:
        """The composition and projection of one update in the reference frame, as small
        products (issue #23; fitter's ``_update_ref``). With ``s = s0 + Q_s c`` the current
        reference shape and ``d = Q dc``, the composed shape is ``N(y)``, ``y = s - J(s) d``,
        ``J(s)`` the per-vertex averaged affine of s0 -> s (``vertex_map``), linear in s. Its
        projections onto Q needed by the similarity loop are ``Q^T y = Q^T s0 + (0, c) -
        T(c)[0] dc`` and ``Q^T i y = Q^T i s0 + Q^T i Q_s c - T(c)[1] dc``, with ``T(c) =
        sum_j (1, c)_j TT_j`` and ``TT_j = (Q^T J(q_j) Q, Q^T i J(q_j) Q)``, q_0 = s0, q_j the
        shape columns of Q."""
        n, Q = self.n_points, self.Q
        nq = Q.shape[1]
        Vm = self.vertex_map                                           # (2n, n)

        def J_of(q_flat):          # matrix of d -> J(q) d, (2n, 2n)
            V = (Vm @ q_flat.reshape(n, 2)).reshape(n, 2, 2)           # [v, c, r]
            out = np.zeros((2 * n, 2 * n))
            for r in range(2):
                for cc in range(2):
                    out[2 * np.arange(n) + r, 2 * np.arange(n) + cc] = V[:, cc, r]
            return out

        qs = [self.s0.reshape(-1)] + [Q[:, 4 + j] for j in range(self.n_shape)]
        TT = np.empty((len(qs), 2, nq, nq))
        for j, q in enumerate(qs):
            JQ = J_of(q) @ Q
            TT[j, 0] = Q.T @ JQ
            TT[j, 1] = Q.T @ _rot90(JQ.T).T
        self.TT = np.ascontiguousarray(TT.reshape(len(qs), 2 * nq * nq))
        s0f = self.s0.reshape(-1)
        self.QT = np.ascontiguousarray(Q.T)
        self.Qt_s0 = Q.T @ s0f
        self.Qt_is0 = Q.T @ _rot90(s0f)
        self.Qt_iQs = Q.T @ _rot90(Q[:, 4:].T).T                          # (nq, k)
        self.sim_Gu = -(self.sim_from_c @ self.Q_unit[:4])                # (4, 3)
        self.shape_Gu = np.ascontiguousarray(-self.Q_unit[4:])            # (k, 3)
        # one product per update: (1, c) @ TTB = [T(c) flattened, (Q^T y, Q^T i y) + T(c) dc]
        k = self.n_shape
        base = np.zeros((1 + k, 2 * nq))
        base[0, :nq], base[0, nq:] = self.Qt_s0, self.Qt_is0
        base[1:, 4:nq] = np.eye(k)
        base[1:, nq:] = self.Qt_iQs.T
        self.TTB = np.ascontiguousarray(np.concatenate([self.TT, base], axis=1))
        sim2 = np.zeros((8, 2 * nq))          # similarity rows of (Q^T y, Q^T i y)
        sim2[:4, :4], sim2[4:, nq:nq + 4] = self.sim_from_c, self.sim_from_c
        self.sim2 = sim2
        self.s0_Qs = np.ascontiguousarray(np.c_[s0f, Q[:, 4:]])          # (2n, 1 + k)

    def similarity_to(self, S: np.ndarray) -> tuple[complex, complex]:
        """The least-squares similarity s0 -> S (n, 2) finite, as complex (m, t): ``z -> m z +
        t`` (the fitter's ``_procrustes(s0, S)``, in a few products)."""
        return self._similarity(np.ascontiguousarray(S, dtype=np.float64), self._s0c,
                                self._s0c_norm, self._s0_mean)

    # --- per-iteration algebra ------------------------------------------------------------------
    def template_gradient(self, lam: np.ndarray) -> np.ndarray:
        """Gradient of ``A0 + sum_i lam_i A_i`` at the mask pixels: (n_pix, C, 2) float32."""
        if self.n_appearance == 0:
            return self.G0
        return self.G0 + vm(lam.astype(np.float32), self.G_flat).reshape(self.G0.shape)

    def sd_times(self, grad: np.ndarray, e: np.ndarray) -> np.ndarray:
        """``SD(lambda)^T e`` (nq,) for the template gradient ``grad`` (n_pix, C, 2) and an
        error image ``e`` (n_feat,): ``J^T (sum_c grad_c e_c)`` without forming SD."""
        if self.n_channels == 1:
            ge = grad[:, 0, :] * e[:, None]
        else:
            ge = np.einsum("pcd,pc->pd", grad, e.reshape(self.n_pixels, self.n_channels))
        return mv(self.J_T, ge.reshape(-1))

    def hessian_terms(self, lam: np.ndarray, grad: np.ndarray | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
        """``(SD^T SD (nq, nq), A SD (m, nq))`` for the template of ``lam`` (m,), from the
        precomputed quadratic forms, or from ``grad`` (n_pix, C, 2) when they were too big."""
        nq, m = self.n_params, self.n_appearance
        if self.K2 is not None:
            lt = np.empty(m + 1, np.float32)
            lt[0], lt[1:] = 1.0, lam
            upper = vm(np.multiply.outer(lt, lt).ravel().take(self._ij_flat), self.K2)
            H = upper.take(self._ab_full).astype(np.float64)   # symmetric fill, one gather
            return H, vm(lt, self.L).reshape(m, nq).astype(np.float64)
        SD = np.einsum("pcd,pdk->pck", grad, self.J).reshape(-1, nq)
        return (SD.T @ SD).astype(np.float64), (self.A @ SD).astype(np.float64)

    def vertex_jacobians(self, S: np.ndarray) -> np.ndarray:
        """Linear part of the current piecewise-affine warp s0 -> S (n, 2) averaged over the
        triangles around each vertex: (n, 2, 2) ``[v, r, c]``. Used to compose the
        incremental warp (M&B Sec. 4.1.3)."""
        return (self.vertex_map @ S).reshape(-1, 2, 2).transpose(0, 2, 1)


def pyramid_images(mean_img: np.ndarray, comp_img: np.ndarray, mask: np.ndarray, n_levels: int,
                   pad: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Reference images of every level: level 0 padded by ``pad`` px (top-left too) to a
    multiple of ``2**(n_levels-1)``, level k its INTER_AREA reduction by ``0.5**k``.

    Parameters
    ----------
    mean_img : (h, w, C) float32, comp_img : (m, h, w, C) float32, level-0 reference frame,
        valid only inside ``mask``; extended outside (nearest mask pixel) before resizing.

    Returns
    -------
    list of (mean (h_k, w_k, C), components (m, h_k, w_k, C)) float32. A level-0 pixel x maps to
    ``(x + pad + 0.5) * 0.5**k - 0.5`` at level k.
    """
    unit = 2 ** (n_levels - 1)
    h, w = mask.shape
    H = -(-(h + 2 * pad) // unit) * unit
    W = -(-(w + 2 * pad) // unit) * unit
    big_mask = np.zeros((H, W), bool)
    big_mask[pad:pad + h, pad:pad + w] = mask
    stack = np.concatenate([mean_img[None], comp_img]) if len(comp_img) else mean_img[None]
    big = np.zeros((len(stack), H, W, stack.shape[-1]), np.float32)
    big[:, pad:pad + h, pad:pad + w] = stack
    big = extend_outside(big, big_mask)
    out = []
    for k in range(n_levels):
        if k:
            size = (W // 2 ** k, H // 2 ** k)
            imgs = np.stack([_resize(im, size) for im in big])
        else:
            imgs = big
        out.append((imgs[0], imgs[1:]))
    return out


def _resize(img: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """cv2.resize INTER_AREA of (h, w, C) float32 to ``size`` (w, h), any number of channels."""
    C = img.shape[-1]
    if C <= 4:
        r = cv2.resize(img, size, interpolation=cv2.INTER_AREA)
        return r.reshape(size[1], size[0], C)
    return np.concatenate([_resize(np.ascontiguousarray(img[..., i:i + 4]), size)
                           for i in range(0, C, 4)], axis=-1)
