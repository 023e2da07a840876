"""Inverse-compositional AAM fitting (Matthews & Baker 2004, "Active Appearance Models
Revisited", IJCV 60(2)) of a :class:`core.model.FaceModel` to an image.

The paper's tracker (Theobald et al. 2004, Sec. 3) maps every training frame into the model
space with a gradient-descent AAM search; this is that search, in the fast
inverse-compositional form. :class:`AAMFitter` precomputes everything in its constructor
(menpofit style); :meth:`AAMFitter.fit` is then a few vectorised operations per iteration.

Algorithms (``algorithm=``)
---------------------------
* ``"project-out"`` -- M&B Sec. 4.2 / 4.3: the appearance variation is projected out of the
  steepest-descent images, so the Hessian is constant: ``dc = R (I(N(W(x; p); q)) - A0)``.
* ``"simultaneous"`` -- simultaneous inverse compositional (Gross, Matthews & Baker 2005):
  solves for the warp increment and the appearance increment together with the template
  ``A0 + sum_i lambda_i A_i``; the appearance increment is eliminated by the Schur complement
  and the Hessian is formed from precomputed quadratic forms in ``lambda`` (Papandreou &
  Maragos 2008, "fast SIC"), so it stays exact but cheap.
* ``"alternating"`` -- alternating inverse compositional in the spirit of Tzimiropoulos &
  Pantic (menpofit ``AlternatingInverseCompositional``): each iteration first sets the
  appearance to its least-squares optimum for the current warp, ``lambda = A (I(W) - A0)``,
  then takes a Gauss-Newton warp step with that template held fixed.

Warp update (M&B Sec. 4.1.3 and 4.2.3)
--------------------------------------
The warp is N o W: a similarity ``N(.; q)`` (reference pixels -> image pixels, kept as a 2x2
matrix and a translation) after the piecewise-affine shape warp ``W(.; p)`` of the base mesh
``s0`` to ``s0 + sum_i p_i s_i``. An iteration gives increments ``dc = (dq, dp)`` in the
orthonormal (similarity + shape) basis ``Q``. The update composes ``N o W <- (N o W) o
(N o W)(.; dc)^-1``: every base vertex ``s0_v`` is moved by the first-order inverse incremental
warp to ``s0_v - (Q dc)_v`` (reference frame), then mapped through the *current* piecewise
affine warp using the affine of each triangle around the vertex, averaged over those triangles
(M&B Sec. 4.1.3). The new image vertices are projected back onto the basis: the similarity by
least squares (exactly the projection onto ``s*_1..s*_4``) and the shape parameters by
projection onto the orthonormal modes in the similarity-normalised frame, iterated to
convergence (two or three passes). With fixed points that projection is weighted.

Shape limits, levels, image
---------------------------
Without fixed points, the shape coefficients are clipped to +-3 standard deviations of the
training set after every projection (the model's legal range; it stops a bad start from
folding the mesh). Level k samples the image reduced by ``2**d`` (cv2.resize INTER_AREA,
``d`` chosen so that the face is about the size of that level's reference frame), cropped to
a face width around the start; a coarse level stops when no vertex moves more than 0.1 px of
its reduced image. A level also stops when its moves shrink geometrically and what they
predict is left, ``move r / (1 - r)`` with ``r = move / previous move < 0.9``, is under its
threshold (the plain rule stops with up to that much left, too; on the GRID reference frames it
saves 1.25 of 16 iterations at equal or lower error, bench.bench_fit_real). The fitter keeps no per-fit state: one instance may serve several threads.
A fit runs its BLAS products on one thread (:mod:`core.fitting.blas`).

User-fixed points (``fixed=``)
------------------------------
The fixed vertices are set to their positions in the starting shape and again after every
update, before the projection, and the projection gives them a weight of ``1e6`` against 1
for the free points, so the model shape passes through them whenever the (4 + k) degrees of
freedom allow (a few points: to well under 0.1 px); the +-3 sd limit is not applied then.
``FitResult.landmarks`` has the fixed rows replaced by the given positions exactly;
``model.landmarks(result.pose, result.p)`` is the model shape itself.

Names in the code: ``M, t`` the similarity N (``x -> M x + t``, M&B's q as
``M = [[1 + a, -b], [b, 1 + a]]``); ``c`` the shape coefficients on the orthonormal modes of
``Q`` (M&B's p, in reference pixels; ``FitResult.p`` converts them to ``model.shape``'s
parameters); ``dc`` the increment (dq, dp); ``lam`` M&B's lambda; ``e0`` the error image
``I(N(W(x; p); q)) - A0(x)`` over the base pixels x.
"""
from __future__ import annotations

import cmath
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np

from core.fitting.basis import LUMA, FitLevel, extend_outside, mv, pyramid_images, vm
from core.fitting.basis import mat as _mat
from core.fitting.basis import vec as _vec
from core.fitting.blas import single_threaded_blas
from core.model.face_model import FaceModel
from core.model.warp import PiecewiseAffineWarp
from core.shape.align import Similarity

__all__ = ["AAMFitter", "FitResult", "FitErrors", "fit_error", "ALGORITHMS"]

ALGORITHMS = ("project-out", "simultaneous", "alternating")
_FIX_WEIGHT = 1e6      # projection weight of a user-fixed vertex (free vertices: 1)
_CLAMP_SD = 3.0        # shape coefficients are kept within +-3 sd (not with fixed points)
_COARSE_EPS = 0.1      # px of the level's image: stop threshold of the coarser levels
_PREDICT = 0.9         # stop early when moves shrink by this ratio or less (module docstring)


def _kernels():
    """:mod:`core.fitting.kernels` (Numba, ~0.3 s to import: only when a fit runs)."""
    from core.fitting import kernels

    return kernels


def _loops():
    """:mod:`core.fitting.loops`, the compiled level loops (imports the kernels)."""
    from core.fitting import loops

    return loops


class FitErrors(Sequence):
    """:attr:`FitResult.errors`: a sequence of floats (``len``, indexing, slicing, iteration,
    ``==`` with a list). The project-out iterations' entries are kept as their error images
    ``e0`` and computed when first read, all of a level in one product ``E A^T`` (the
    iteration itself needs only ``R e0``: the appearance rows are ~60% of its product, and a
    tracker reads only the last entry, which is always computed)."""

    __slots__ = ("_v", "_pending")

    def __init__(self, values=()):
        self._v: list = [float(v) for v in values]
        self._pending: list = []

    def append(self, value: float) -> None:
        self._v.append(float(value))

    def append_pending(self, A: np.ndarray, e0: np.ndarray) -> None:
        """The residual after the best fit of the rows of ``A`` to ``e0``, computed later."""
        self._pending.append((len(self._v), A, e0))
        self._v.append(None)

    def _resolve(self) -> None:
        if not self._pending:
            return
        groups: dict[int, tuple] = {}
        for i, A, e in self._pending:
            groups.setdefault(id(A), (A, []))[1].append((i, e))
        for A, items in groups.values():
            E = np.stack([e for _, e in items])
            with single_threaded_blas():
                lam = E @ A.T
            r2 = np.einsum("ij,ij->i", E, E).astype(np.float64) - np.einsum(
                "ij,ij->i", lam, lam).astype(np.float64)
            n = E.shape[1]
            for (i, _), v in zip(items, r2.tolist()):
                self._v[i] = math.sqrt(max(v, 0.0) / n)
        self._pending = []

    def __len__(self) -> int:
        return len(self._v)

    def __getitem__(self, i):
        if isinstance(i, slice):
            self._resolve()
            return self._v[i]
        v = self._v[i]
        if v is None:
            self._resolve()
            v = self._v[i]
        return v

    def __iter__(self):
        self._resolve()
        return iter(self._v)

    def __eq__(self, other) -> bool:
        return list(self) == list(other)

    def __repr__(self) -> str:
        return repr(list(self))


@dataclass
class FitResult:
    """Outcome of :meth:`AAMFitter.fit`.

    Attributes
    ----------
    landmarks : (n_points, 2) float, image pixels, x then y (fixed points exactly as given).
    pose : Similarity, model frame -> image (``FaceModel`` convention).
    p : (k,) float, shape parameters of ``model.shape`` (modes the fitter did not use are 0).
    q : (l,) float, parameters of the model's RGB appearance for the final shape
        (``model.appearance.project``), comparable across frames and fitters. Computed on
        first access (an RGB sample and a product of ``3 n_pix x l``, ~0.2 ms; a tracker
        reads it only for the fit it keeps).
    errors : RMS appearance residual (grey levels, 0..255) of the image warped by the shape
        each iteration started from, after its best fit in the fitter's appearance subspace;
        coarse levels first, the last entry is at the final shape at the finest level
        (``len(errors) == n_iters + 1``).
    n_iters : iterations over all levels.
    converged : the finest level stopped on a small update (max vertex movement < ``eps``
        image px) before the iteration cap, without diverging.
    level_iters : iterations per level, in fitting order (coarsest first); 0 for the finer
        levels skipped after a divergence.
    """

    landmarks: np.ndarray
    pose: Similarity
    p: np.ndarray
    q: np.ndarray = None
    errors: FitErrors = field(default_factory=FitErrors)
    n_iters: int = 0
    converged: bool = False
    level_iters: list[int] = field(default_factory=list)
    _q_from: object = field(default=None, repr=False, compare=False)


def _get_q(self: FitResult) -> np.ndarray:
    if self._q is None and self._q_from is not None:
        self._q, self._q_from = self._q_from(), None
    return self._q


def _set_q(self: FitResult, value) -> None:
    self._q = value


FitResult.q = property(_get_q, _set_q)      # lazy: the dataclass __init__ goes through it


def fit_error(model: FaceModel, image: np.ndarray, landmarks: np.ndarray) -> float:
    """RMS reconstruction error (grey levels 0..255, over pixels and RGB channels) of the
    appearance of ``image`` (H, W[, 3]) under the image-frame shape ``landmarks`` (n, 2):
    ``|a - A0 - A A^T (a - A0)| / sqrt(3 n_pix)``. A track-failure signal."""
    app = model.appearance
    v = app.sample(image, landmarks).astype(np.float64)
    r = v - app.pca.reconstruct(app.pca.project(v))
    return float(np.sqrt(np.mean(r * r)) * 255.0)


def _features(image: np.ndarray, grey: bool) -> np.ndarray:
    """(H, W) or (H, W, 3) float32 in grey levels 0..255 (float input is taken as [0, 1])."""
    img = np.asarray(image)
    scale = 255.0 if img.dtype.kind == "f" else 1.0
    if img.ndim == 3 and img.shape[2] == 4:
        img = img[:, :, :3]
    img = np.ascontiguousarray(img, dtype=np.float32)
    if scale != 1.0:
        img = img * np.float32(scale)
    if img.ndim == 2:
        return img if grey else np.repeat(img[:, :, None], 3, axis=2)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"expected a grey, RGB or RGBA image, got shape {np.shape(image)}")
    return cv2.cvtColor(img, cv2.COLOR_RGB2GRAY) if grey else img


def _procrustes(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares similarity src -> dst ((n, 2) each) as (M (2, 2), t (2,))."""
    ms, md = src.mean(axis=0), dst.mean(axis=0)
    zs = (src[:, 0] - ms[0]) + 1j * (src[:, 1] - ms[1])
    zd = (dst[:, 0] - md[0]) + 1j * (dst[:, 1] - md[1])
    c = np.vdot(zs, zd) / max(np.vdot(zs, zs).real, 1e-300)
    M = np.array([[c.real, -c.imag], [c.imag, c.real]])
    return M, md - M @ ms


class AAMFitter:
    """Inverse-compositional AAM fitter for a :class:`~core.model.FaceModel`.

    Parameters
    ----------
    model : the face model (shape modes, RGB appearance, reference frame).
    algorithm : "project-out" (default), "simultaneous" or "alternating" (module docstring).
    n_levels : pyramid levels; level k fits in the reference frame scaled by ``0.5**k``
        (appearance images reduced with ``cv2.resize`` INTER_AREA, warp and mask rebuilt at
        that scale) against the image reduced likewise; coarse to fine.
    greyscale : fit luminance (BT.601 weights on the RGB mean and modes, re-orthonormalised);
        False fits the three RGB channels.
    max_iters : iteration cap per level.
    eps : stop when no vertex moves more than this many image pixels in an iteration (finest
        level; coarser levels stop at ``max(eps, 0.1)`` px of their reduced image). The default
        0.01 px ends a fit ~25% sooner than 0.001 px with the same landmarks to ~1e-4 px.
    n_shape, n_appearance : how many of the model's shape / appearance modes to fit with
        (default all).

    Attributes
    ----------
    levels : list of :class:`core.fitting.FitLevel`, index k = level k (0 = finest).
    """

    def __init__(self, model: FaceModel, *, algorithm: str = "project-out", n_levels: int = 2,
                 greyscale: bool = True, max_iters: int = 30, eps: float = 1e-2,
                 n_shape: int | None = None, n_appearance: int | None = None,
                 _update: str = "compose"):
        if algorithm not in ALGORITHMS:
            raise ValueError(f"algorithm must be one of {ALGORITHMS}, got {algorithm!r}")
        if int(n_levels) < 1:
            raise ValueError(f"n_levels must be at least 1, got {n_levels}")
        if _update not in ("compose", "additive"):
            raise ValueError(f"unknown update rule {_update!r}")
        self.model, self.algorithm, self.n_levels = model, algorithm, int(n_levels)
        self.greyscale, self.max_iters, self.eps = bool(greyscale), int(max_iters), float(eps)
        self._update = _update
        ks, ms = model.shape.n_modes, model.appearance.n_modes
        self.n_shape = ks if n_shape is None else max(0, min(int(n_shape), ks))
        self.n_appearance = ms if n_appearance is None else max(0, min(int(n_appearance), ms))
        app = model.appearance
        self._app_components = np.ascontiguousarray(app.pca.components, dtype=np.float32)
        self._app_mean = np.asarray(app.pca.mean, dtype=np.float32)
        warp0: PiecewiseAffineWarp = app.warp
        mask = warp0.mask
        n_pix, m = warp0.n_pixels, self.n_appearance
        mean = np.asarray(app.pca.mean, np.float64).reshape(n_pix, 3) * 255.0
        comps = np.asarray(app.pca.components[:m], np.float64).reshape(m, n_pix, 3) * 255.0
        if self.greyscale:
            mean, comps = (mean @ LUMA)[:, None], (comps @ LUMA)[..., None]
        C = mean.shape[-1]
        mean_img = np.zeros(mask.shape + (C,), np.float32)
        mean_img[mask] = mean
        comp_img = np.zeros((m,) + mask.shape + (C,), np.float32)
        comp_img[:, mask] = comps
        mean_img, comp_img = extend_outside(mean_img, mask), extend_outside(comp_img, mask)
        modes, sd = model.shape.modes[: self.n_shape], model.shape.pca.sd[: self.n_shape]
        self.levels = [FitLevel(warp0, model.reference, modes, mean_img, comp_img, algorithm, 1.0,
                                sd)]
        if self.n_levels > 1:
            pad = 2 ** (self.n_levels - 1)
            pyr = pyramid_images(mean_img, comp_img, mask, self.n_levels, pad)
            mean_shape = model.shape.mean_shape
            for k in range(1, self.n_levels):
                f = 0.5 ** k
                ref_k = Similarity(f, 0.0, (pad + 0.5) * f - 0.5,
                                   (pad + 0.5) * f - 0.5).compose(model.reference)
                mean_k, comp_k = pyr[k]
                warp_k = PiecewiseAffineWarp(ref_k.apply(mean_shape), model.triangles,
                                             mean_k.shape[:2])
                self.levels.append(FitLevel(warp_k, ref_k, modes, mean_k, comp_k, algorithm, f,
                                            sd))

    # ------------------------------------------------------------------------------------------
    def _initial_shape(self, initial) -> np.ndarray:
        if isinstance(initial, tuple) and len(initial) == 2 and isinstance(initial[0], Similarity):
            pose, p = initial
            p = np.zeros(self.model.shape.n_modes) if p is None else np.asarray(p, float)
            full = np.zeros(self.model.shape.n_modes)
            full[: len(p)] = p[: len(full)]
            return self.model.landmarks(pose, full)
        S = np.array(initial, dtype=float)
        if S.shape != (self.model.n_points, 2):
            raise ValueError(f"initial shape must be ({self.model.n_points}, 2) or (pose, p); "
                             f"got {S.shape}")
        return S

    def fit(self, image: np.ndarray, initial, *, fixed=None, max_iters: int | None = None
            ) -> FitResult:
        """Fit the model to ``image`` from ``initial``.

        Parameters
        ----------
        image : (H, W, 3) uint8 RGB (grey / RGBA / float [0, 1] accepted).
        initial : (n_points, 2) image-frame shape, or ``(pose, p)`` (Similarity model frame ->
            image, shape parameters (<= k,) or None).
        fixed : optional ``(mask (n_points,) bool, positions (n_points, 2) image px)``: points
            the fit must honour (module docstring); only the masked rows of ``positions`` are
            used.
        max_iters : per-level iteration cap for this call (default the constructor's).

        Returns
        -------
        FitResult. Never raises on a bad start: a diverging fit stops with ``converged=False``.
        """
        with single_threaded_blas():
            return self._fit(image, initial, fixed, max_iters)

    def _fit(self, image, initial, fixed, max_iters) -> FitResult:
        S = self._initial_shape(initial)
        cap = self.max_iters if max_iters is None else int(max_iters)
        fmask = fpos = None
        if fixed is not None:
            fmask = np.asarray(fixed[0], bool).reshape(-1)
            fpos = np.asarray(fixed[1], float).reshape(-1, 2)
            if fmask.shape != (len(S),) or fpos.shape != S.shape:
                raise ValueError("fixed must be (mask (n,) bool, positions (n, 2))")
            if not np.isfinite(fpos[fmask]).all():
                raise ValueError("fixed positions must be finite where the mask is set")
            if not fmask.any():
                fmask = fpos = None
            else:
                S[fmask] = fpos[fmask]
        # crop the image around the start (a face width each side) and convert it once
        img = np.asarray(image)
        H, W = img.shape[:2]
        all_finite = bool(np.isfinite(S).all())
        finite = S if all_finite else S[np.isfinite(S).all(axis=1)]
        if len(finite):
            (lx, ly), (hx, hy) = finite.min(0).tolist(), finite.max(0).tolist()
            size = max(hx - lx, hy - ly)
        else:
            lx = ly = hx = hy = size = 0.0
        x0 = int(min(max(math.floor(lx - size), 0), W))
        y0 = int(min(max(math.floor(ly - size), 0), H))
        x1 = int(min(max(math.ceil(hx + size) + 1, 0), W))
        y1 = int(min(max(math.ceil(hy + size) + 1, 0), H))
        if x1 - x0 < 2 or y1 - y0 < 2:
            x0, y0, x1, y1 = 0, 0, max(W, 2), max(H, 2)
        feats = [_features(img[y0:y1, x0:x1], self.greyscale)]
        origin = np.array([x0, y0], float)
        errors = FitErrors()
        level_iters: list[int] = []
        converged = diverged = False
        state = None
        for k in range(self.n_levels - 1, -1, -1):
            lev = self.levels[k]
            # image reduction for this level: face scale / reference scale ~ 1
            ratio = abs(lev.similarity_to(S)[0]) if np.isfinite(S).all() else 1.0
            d = min(max(round(math.log2(max(ratio, 1e-6))), 0), 8)
            while len(feats) <= d:
                f = feats[-1]
                h2, w2 = f.shape[0] // 2, f.shape[1] // 2
                if h2 < 2 or w2 < 2:
                    d = len(feats) - 1
                    break
                feats.append(cv2.resize(np.ascontiguousarray(f[:2 * h2, :2 * w2]), (w2, h2),
                                        interpolation=cv2.INTER_AREA))
            z = 2.0 ** d
            to_level = lambda P: (P - origin + 0.5) / z - 0.5          # noqa: E731
            S_l = to_level(S)
            fix_l = None if fmask is None else (fmask, to_level(fpos))
            eps = self.eps / z if k == 0 else max(self.eps / z, _COARSE_EPS)
            state, it, ok, div = self._fit_level(lev, feats[d], S_l, fix_l, cap, eps, errors)
            level_iters.append(it)
            S = (state[3] + 0.5) * z - 0.5 + origin
            if div:
                diverged = True
                level_iters += [0] * k          # the finer levels were not run
                break
            converged = ok
        # final error at the finest level (or at the level where the fit diverged)
        if np.isfinite(S).all():
            errors.append(self._final_error(lev, feats[d], state[3],
                                            state[4] if len(state) > 4 else None))
        else:
            errors.append(float("nan"))
        M, t, c = state[:3]
        # image similarity N (level pixels -> image) after the level's frame_from_model
        mN = complex(M[0, 0], M[1, 0]) * z
        tN = complex(t[0], t[1]) * z + complex(0.5 * z - 0.5 + x0, 0.5 * z - 0.5 + y0)
        f = lev.frame_from_model
        mf = mN * cmath.rect(f.scale, f.rotation)
        tf = mN * complex(f.tx, f.ty) + tN
        pose = Similarity(abs(mf), cmath.phase(mf), tf.real, tf.imag)
        p = np.zeros(self.model.shape.n_modes)
        p[: lev.model_p_from_c.shape[0]] = lev.model_p_from_c @ c
        landmarks = S.copy()
        if fmask is not None:
            landmarks[fmask] = fpos[fmask]
        if np.isfinite(landmarks).all():     # = model.appearance.project (float32, one GEMV)
            q, q_from = None, lambda: self._appearance_q(image, landmarks)
        else:
            q, q_from = np.full(self.model.appearance.n_modes, np.nan), None
        return FitResult(landmarks=landmarks, pose=pose, p=p, q=q, errors=errors,
                         n_iters=int(sum(level_iters)), converged=bool(converged and not diverged),
                         level_iters=level_iters, _q_from=q_from)

    def _appearance_q(self, image: np.ndarray, landmarks: np.ndarray) -> np.ndarray:
        """``model.appearance.project(image, landmarks)`` (float32, one GEMV)."""
        a = self._appearance_sample(image, landmarks)
        with single_threaded_blas():
            return mv(self._app_components, a - self._app_mean).astype(float)

    def _appearance_sample(self, image: np.ndarray, landmarks: np.ndarray) -> np.ndarray:
        """``model.appearance.sample(image, landmarks)``; for a (H, W, 3) uint8 image taken
        with the finest level's precomputed maps (the same warp, positions and ``cv2.remap``,
        so the same values, without ``to_base``'s position arithmetic in NumPy)."""
        img = np.asarray(image)
        lev = self.levels[0]
        if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] != 3 \
                or lev.warp is not self.model.appearance.warp:
            return self.model.appearance.sample(image, landmarks)
        sm = lev.sampler
        vals = sm.remap(np.ascontiguousarray(img), sm.maps(landmarks)).reshape(-1, 3)
        return vals[: sm.n_pixels].astype(np.float32).reshape(-1) * np.float32(1.0 / 255.0)

    @classmethod
    def _final_error(cls, lev: FitLevel, img: np.ndarray, S: np.ndarray,
                     maps: np.ndarray | None = None) -> float:
        """``_error(lev, img, S)[0]`` (the fast sampler and the appearance rows only where
        the image is grey float32); ``maps`` the sampler's maps of S if known."""
        if lev.n_channels != 1 or img.ndim != 2 or img.dtype != np.float32:
            return cls._error(lev, img, S)[0]
        sm = lev.sampler
        rem = sm.remap(img, sm.maps(S) if maps is None else maps)
        return float(_kernels().residual_rms(rem, lev.A0, lev.A))

    # ------------------------------------------------------------------------------------------
    @staticmethod
    def _error(lev: FitLevel, img: np.ndarray, S: np.ndarray, stacked: np.ndarray | None = None):
        """(RMS residual after the best appearance fit, e0 = I(W) - A0, lambda_best, extra).

        The residual norm is ``|e0|^2 - |A e0|^2`` (the rows of A are orthonormal). With
        ``stacked`` = [X; A] one product gives ``extra = X e0`` as well."""
        if lev.n_channels == 1 and img.ndim == 2 and img.dtype == np.float32 \
                and np.isfinite(S).all():
            e0 = lev.sampler.sample(img, S)          # = warp.to_base, maps precomputed
        else:
            e0 = lev.warp.to_base(img, S).reshape(-1)
        e0 -= lev.A0
        m = lev.n_appearance
        if stacked is None:
            lam, extra = mv(lev.A, e0), None
        else:
            both = mv(stacked, e0)
            extra, lam = both[: len(both) - m], both[len(both) - m:]
        r2 = float(np.einsum("i,i->", e0, e0)) - float(np.dot(lam, lam))
        return float(np.sqrt(max(r2, 0.0) / len(e0))), e0, lam, extra

    @staticmethod
    def _project(lev: FitLevel, S: np.ndarray, M: np.ndarray, t: np.ndarray, P: np.ndarray,
                 P_unit: np.ndarray):
        """Project image vertices S (n, 2) onto N(s0 + Q_s c; M, t): returns (M, t, c).

        Complex form: a vertex is ``x + iy``, N is ``z -> m z + t`` with ``m = a + ib``, and a
        (n,) complex array viewed as float64 is the interleaved ``(x1, y1, ...)`` of ``Q``.
        With ``w = 1 / m`` the coefficients ``P view(w (S - t) - s0)`` are ``Re w P S + Im w
        P iS - Re(w t) P 1 - Im(w t) P i - P s0``: two products per call (``P_unit`` = ``P [1,
        i, s0]``), then a few scalar operations per similarity pass."""
        m, tz, c = _kernels().project_vertices(np.ascontiguousarray(S, dtype=np.float64), P,
                                               P_unit, lev.sim_from_c, complex(M[0, 0], M[1, 0]),
                                               complex(t[0], t[1]))
        return _mat(m), _vec(tz), c

    @staticmethod
    def _shape(lev: FitLevel, M: np.ndarray, t: np.ndarray, c: np.ndarray) -> np.ndarray:
        z = (lev.s0z + (lev.Q_shape @ c).view(np.complex128)) * complex(M[0, 0], M[1, 0])
        z += complex(t[0], t[1])
        return z.view(np.float64).reshape(-1, 2)

    def _fit_level(self, lev: FitLevel, img: np.ndarray, S: np.ndarray, fixed, cap: int,
                   eps: float, errors: list[float]):
        """Iterate at one level from the level-image shape S. Returns ((M, t, c, S), iters,
        stopped-on-small-update, diverged)."""
        compiled = self.algorithm == "project-out" or (lev.K2 is not None
                                                       and lev.n_appearance > 0)
        if fixed is None and self._update == "compose" and lev.n_channels == 1 \
                and img.ndim == 2 and img.dtype == np.float32 and compiled:
            return self._fit_level_fast(lev, img, S, cap, eps, errors)
        return self._fit_level_general(lev, img, S, fixed, cap, eps, errors)

    def _fit_level_fast(self, lev: FitLevel, img: np.ndarray, S: np.ndarray, cap: int,
                        eps: float, errors: list[float]):
        """:meth:`_fit_level_general` without fixed points, grey, compositional, compiled
        (issue #23; :mod:`core.fitting.loops`): the same iteration with the warp's maps
        precomputed (:class:`WarpSampler`), the composition and projection done in the
        reference frame from precomputed small products (``FitLevel._composition_tensor``),
        the similarity kept as complex scalars, and, for the simultaneous / alternating
        algorithms (with the packed quadratic forms), ``SD^T e`` as ``SD^T e0 - C^T lambda``
        (no template image is formed)."""
        if not np.isfinite(S).all():
            return (np.eye(2), np.zeros(2), np.zeros(lev.n_shape), S), 0, False, True
        m, tz = lev.similarity_to(S)
        scale0 = abs(m)
        lim = None if _CLAMP_SD is None else _CLAMP_SD * lev.shape_sd
        M, t, c = self._project(lev, S, _mat(m), _vec(tz), lev.Q.T, lev.Q_unit)
        m, tz = complex(M[0, 0], M[1, 0]), complex(t[0], t[1])
        if lim is not None:
            c = np.minimum(np.maximum(c, -lim), lim)
        caug = np.empty(len(c) + 1)          # (1, c): the state
        caug[0] = 1.0
        caug[1:] = c
        S = ((lev.s0_Qs @ caug).view(np.complex128) * m + tz).view(np.float64).reshape(-1, 2)
        if self.algorithm == "project-out":
            return _loops().project_out(lev, img, S, caug, m, tz, lim, cap, eps, scale0,
                                        _PREDICT, errors)
        return _loops().simultaneous(lev, img, S, caug, m, tz, lim, cap, eps, scale0, _PREDICT,
                                     errors, self.algorithm == "alternating")

    def _fit_level_general(self, lev: FitLevel, img: np.ndarray, S: np.ndarray, fixed,
                           cap: int, eps: float, errors: list[float]):
        """The iteration of any fit (fixed points, RGB, additive update): module docstring."""
        Q, n = lev.Q, lev.n_points
        if fixed is not None:
            w = np.where(fixed[0], _FIX_WEIGHT, 1.0).repeat(2)
            QtW = Q.T * w
            P = np.linalg.solve(QtW @ Q, QtW)
            P_unit = P @ lev.unit_fields
        else:
            P, P_unit = Q.T, lev.Q_unit
        if not np.isfinite(S).all():
            return (np.eye(2), np.zeros(2), np.zeros(lev.n_shape), S), 0, False, True
        M, t = _procrustes(lev.s0, S)
        scale0 = float(np.hypot(M[0, 0], M[1, 0]))
        lim = None if fixed is not None or _CLAMP_SD is None else _CLAMP_SD * lev.shape_sd
        M, t, c = self._project(lev, S, M, t, P, P_unit)
        if lim is not None:
            c = np.minimum(np.maximum(c, -lim), lim)      # = np.clip, without its wrapper
        S = self._shape(lev, M, t, c)
        if fixed is not None and self.algorithm == "project-out" and \
                self._update == "compose" and lev.n_channels == 1 and img.ndim == 2 and \
                img.dtype == np.float32:
            return _loops().project_out_fixed(
                lev, img, S, complex(M[0, 0], M[1, 0]), complex(t[0], t[1]), c, fixed, P,
                P_unit, cap, eps, scale0, _PREDICT, errors)
        lam = None
        prev_move = 0.0
        algo, additive = self.algorithm, self._update == "additive"
        for it in range(1, cap + 1):
            err, e0, lam_best, dc = self._error(lev, img, S, lev.RA)
            errors.append(err)
            if algo == "project-out":
                pass                        # dc = R e0, R = H^-1 SD_po^T (M&B Sec. 4.2)
            else:
                if algo == "alternating" or lam is None:
                    lam = lam_best.astype(np.float64)
                e = e0 - vm(lam.astype(np.float32), lev.A)
                g = lev.template_gradient(lam)
                b_p = lev.sd_times(g, e)
                H, Cm = lev.hessian_terms(lam, g)
                if algo == "simultaneous":
                    b_l = lam_best - lam          # = A e, the rows of A being orthonormal
                    dc = np.linalg.solve(H - Cm.T @ Cm, b_p - Cm.T @ b_l)
                    lam = lam + (b_l - Cm @ dc)
                else:
                    dc = np.linalg.solve(H, b_p)
            dc = np.asarray(dc, np.float64)
            if additive:   # first-order q <- q - dq, p <- p - dp (for comparison only)
                al, be, tx, ty = lev.sim_from_c @ dc[:4]
                M = M - np.array([[al, -be], [be, al]])
                t = t - np.array([tx, ty])
                c = c - dc[4:]
            else:          # (N o W) o (N o W)(dc)^-1 through the vertices (M&B Sec. 4.1.3)
                d = (Q @ dc).reshape(n, 2)
                S_new = S - np.einsum("nij,nj->ni", lev.vertex_jacobians(S), d)
                if fixed is not None:
                    S_new[fixed[0]] = fixed[1][fixed[0]]
                M, t, c = self._project(lev, S_new, M, t, P, P_unit)
            if lim is not None:
                np.minimum(np.maximum(c, -lim, out=c), lim, out=c)
            S_next = self._shape(lev, M, t, c)
            move = float(np.abs(S_next - S).max())               # NaN if S_next is not finite
            scale = float(np.hypot(M[0, 0], M[1, 0]))            # M = [[a, -b], [b, a]]
            if not move < np.inf or not 0.2 * scale0 < scale < 5.0 * scale0:
                return (M, t, c, S), it, False, True
            S = S_next
            if move < eps:
                return (M, t, c, S), it, True, False
            if _PREDICT is not None and prev_move > 0.0:
                r = move / prev_move
                if r < _PREDICT and move * r / (1.0 - r) < eps:
                    return (M, t, c, S), it, True, False
            prev_move = move
        return (M, t, c, S), cap, False, False
