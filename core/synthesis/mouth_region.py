"""The region of the face that speech moves, derived from the model (issue 22, part 1).

For each pixel of the model's reference frame (the appearance model's base mask) two
quantities are taken over the codebook's speech directions ``A[:, :n_speech]`` (each one
standard deviation of its coordinate ``z_j``, :class:`core.synthesis.speech_space.SpeechSpace`):

* ``appearance``: the RMS change of the rendered RGB value, ``sqrt(sum_j |G dq_j|^2)`` with
  ``G`` the appearance modes (Eq. 2) and ``dq_j`` the appearance part of direction ``j``;
* ``motion``: the RMS displacement of the pixel, ``sqrt(sum_j |B dp_j|^2)`` in reference
  pixels, ``dp_j`` the shape part, ``B`` Eq. 1's modes carried to the pixel by its
  barycentric weights; the pixel change it causes is that times the mean appearance's
  gradient, but the displacement itself counts too (flat cheeks that move stay in the
  region, so no seam moves across them).

The pixel change (appearance change plus the mean's gradient times the displacement, RMS over
the directions, smoothed over a tenth of the face) is normalised by its 99th percentile; the
displacement, taken relative to the head (the eyes, brows and nose bridge), counts where it
reaches ``MIN_MOTION`` px and ``threshold`` of its 99th percentile. The region is the score
``>= threshold`` (default 0.3), closed, holes filled, its largest connected part kept.
:meth:`SpeechRegion.alpha` is the blend weight in the reference frame: the region dilated by
``grow`` px, blurred with sigma ``feather`` px, and faded to 0 over ``edge`` px inside the
mesh's own border (the warp's outermost pixels mix the background). Warped with the face at
every frame (:meth:`SpeechRegion.image_alpha`), the blend moves with the head and the mouth:
the same weight on the same skin from frame to frame, so the seam does not flicker.

Without a speech space (an old codebook) the speech directions are the shape and appearance
modes themselves weighted by how much they move the lips (the mouth's landmarks), which is
the same region on the talkers tried.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

__all__ = ["SpeechRegion", "speech_region", "speech_directions", "region_for"]

#: default threshold on the normalised speech score.
THRESHOLD = 0.3
#: reference-frame px per sd below which a pixel's motion alone does not put it in the region.
MIN_MOTION = 1.0


def _rigid_points(model) -> np.ndarray:
    sch = model.scheme
    names = ("brow_right", "brow_left", "eye_right", "eye_left", "nose_bridge")
    if sch is not None:
        idx = [i for g in names for i in sch.groups.get(g, ())]
        if idx:
            return np.asarray(idx, int)
    return np.arange(17, 48) if model.n_points == 68 else np.zeros(0, int)


def speech_directions(model, codebook=None) -> tuple[np.ndarray, np.ndarray]:
    """``(dp (m, k), dq (m, l))``: the raw shape and appearance change of one sd along each
    speech direction (the codebook's speech space), else along each mode weighted by its share
    of the lips' motion (module docstring)."""
    k, l = model.shape.n_modes, model.appearance.n_modes
    sp = getattr(codebook, "speech", None) if codebook is not None else None
    if sp is not None and sp.A.shape[0] == k + l:
        D = (sp.A[:, :sp.n_speech] * np.asarray(sp.scale, float)[:, None]).T
        return D[:, :k], D[:, k:]
    # fallback: shape modes by how much they move the lips relative to the rest of the face
    sd_p = np.asarray(model.shape.pca.sd, float)
    modes = model.shape.modes * sd_p[:, None, None]                 # (k, n, 2) at 1 sd
    lips = _lip_points(model)
    mv = np.linalg.norm(modes, axis=2)                              # (k, n)
    w = mv[:, lips].mean(1) / np.maximum(mv.mean(1), 1e-12)
    w = np.clip((w - 1.0), 0.0, None)
    w = w / max(float(w.max()), 1e-12)
    dp = np.diag(w * sd_p)
    return dp, np.zeros((k, l))


def _lip_points(model) -> np.ndarray:
    sch = model.scheme
    if sch is not None:
        idx = [i for g in ("outer_lip", "inner_lip") for i in sch.groups.get(g, ())]
        if idx:
            return np.asarray(idx, int)
    if model.n_points == 68:
        return np.arange(48, 68)
    return np.arange(model.n_points)


@dataclass(eq=False)
class SpeechRegion:
    """The speech region in the model's reference frame.

    Attributes
    ----------
    score : (h, w) float32, the normalised speech score (0 outside the mesh).
    appearance, motion : (h, w) float32, the two parts (RGB units in [0, 1]; reference px).
    mask : (h, w) bool, the region. mesh : (h, w) bool, the reference mesh.
    threshold : the score threshold used.
    """

    score: np.ndarray
    appearance: np.ndarray
    motion: np.ndarray
    mask: np.ndarray
    mesh: np.ndarray
    threshold: float = THRESHOLD

    def alpha(self, feather: float = 3.0, *, grow: float = 2.0, edge: float = 3.0) -> np.ndarray:
        """(h, w) float32 in [0, 1]: the blend weight in the reference frame (module
        docstring): 1 well inside the region, 0 outside the region grown by ``grow`` px and
        within ``edge`` px of the mesh border, a Gaussian ramp of sigma ``feather`` between."""
        a = self.mask.astype(np.float32)
        if grow > 0:
            r = int(round(grow))
            a = cv2.dilate(a, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1,) * 2))
        if feather > 0:
            a = cv2.GaussianBlur(a, (0, 0), float(feather))
            a = np.clip((a - 0.02) / 0.96, 0.0, 1.0)    # exactly 0 far out, 1 well inside
        inside = ndimage.distance_transform_edt(self.mesh).astype(np.float32)
        ramp = np.clip((inside - 1.5) / max(edge, 1e-6), 0.0, 1.0) if edge > 0 else \
            self.mesh.astype(np.float32)
        return (a * ramp).astype(np.float32)

    @property
    def fraction(self) -> float:
        """The region's share of the mesh's pixels."""
        return float(self.mask.sum() / max(self.mesh.sum(), 1))

    def bounds(self) -> tuple[int, int, int, int]:
        """``(y0, y1, x0, x1)`` of the region in the reference frame."""
        ys, xs = np.nonzero(self.mask)
        return int(ys.min()), int(ys.max()) + 1, int(xs.min()), int(xs.max()) + 1


def speech_region(model, codebook=None, *, threshold: float = THRESHOLD) -> SpeechRegion:
    """:class:`SpeechRegion` of ``model`` for ``codebook``'s speech space (module docstring)."""
    warp = model.appearance.warp
    h, w = warp.shape
    dp, dq = speech_directions(model, codebook)
    # appearance: per pixel RGB change of each direction (Eq. 2)
    comps = np.asarray(model.appearance.pca.components, np.float64)  # (l, n_pix * 3)
    dA = (dq @ comps).reshape(len(dq), -1, 3)                       # (m, n_pix, 3)
    dA = dA - np.median(dA, axis=1, keepdims=True)   # a shift of the whole face's colour is
    app = np.sqrt((dA ** 2).sum(axis=(0, 2)))        # lighting, not where speech is
    # motion: landmark displacement in reference px, carried to the pixels barycentrically
    modes = model.shape.modes                                        # (k, n, 2) model frame
    dL = np.einsum("mk,knc->mnc", dp, modes) * float(model.reference.scale)
    rigid = _rigid_points(model)
    if len(rigid):                    # relative to the head (eyes, brows, nose bridge)
        dL = dL - dL[:, rigid].mean(axis=1, keepdims=True)
    vi, bary = warp.vertex_index, warp.bary.astype(np.float64)
    dpix = np.einsum("pv,mpvc->mpc", bary, dL[:, vi])                # (m, n_pix, 2)
    mot = np.sqrt((dpix ** 2).sum(axis=(0, 2)))
    # the pixel change, to first order: appearance change plus the mean's gradient times the
    # displacement, per direction, RMS over the directions
    mean = np.zeros(warp.shape + (3,), np.float32)
    mean[warp.mask] = np.asarray(model.appearance.pca.mean, np.float32).reshape(-1, 3)
    inner = ndimage.binary_erosion(warp.mask, iterations=2)[warp.mask][:, None]
    gx = cv2.Sobel(mean, cv2.CV_32F, 1, 0, ksize=3)[warp.mask] / 8.0 * inner  # (n_pix, 3)
    gy = cv2.Sobel(mean, cv2.CV_32F, 0, 1, ksize=3)[warp.mask] / 8.0 * inner  # not the rim
    dI = dA + dpix[..., :1] * gx[None] + dpix[..., 1:] * gy[None]
    change = np.sqrt((dI ** 2).sum(axis=(0, 2)))
    # smooth the pixel change over about a tenth of the face: the region is a patch, not texture
    ch_img = cv2.GaussianBlur(_frame(warp, change), (0, 0), max(1.0, w / 40.0))
    wt = cv2.GaussianBlur(warp.mask.astype(np.float32), (0, 0), max(1.0, w / 40.0))
    ch = (ch_img / np.maximum(wt, 1e-6))[warp.mask]
    norm = lambda v: v / max(float(np.percentile(v, 99)), 1e-12)
    # moving skin counts where it moves visibly: by MIN_MOTION px and by `threshold` of the
    # largest motion (the jaw line and the cheeks with it), so the score is the larger of the
    # two normalised measures, the motion's scaled to reach `threshold` at that displacement
    mot_at = max(MIN_MOTION, threshold * float(np.percentile(mot, 99)))
    score = np.maximum(norm(ch), mot * (threshold / max(mot_at, 1e-12)))
    img = lambda v: _frame(warp, v)
    S, mesh = img(score), warp.mask.copy()
    mask = _clean(S >= threshold, mesh)
    return SpeechRegion(S, img(app), img(mot), mask, mesh, float(threshold))


def _frame(warp, v) -> np.ndarray:
    out = np.zeros(warp.shape, np.float32)
    out[warp.mask] = np.asarray(v, np.float32)  # mask order is row-major, as the pixels
    return out


def _clean(mask: np.ndarray, mesh: np.ndarray) -> np.ndarray:
    if not mask.any():
        return mask
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
    m = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_CLOSE, k).astype(bool)
    m = ndimage.binary_fill_holes(m) & mesh
    lab, n = ndimage.label(m)
    if n > 1:
        sizes = ndimage.sum(m, lab, range(1, n + 1))
        m = lab == (1 + int(np.argmax(sizes)))
    return m


_CACHE: dict = {}


def region_for(model, codebook=None, *, threshold: float = THRESHOLD) -> SpeechRegion:
    """:func:`speech_region`, computed once per (model, codebook) object pair."""
    key = (id(model), id(getattr(codebook, "speech", None)), float(threshold))
    hit = _CACHE.get(key)
    if hit is not None and hit[0] is model:
        return hit[1]
    reg = speech_region(model, codebook, threshold=threshold)
    if len(_CACHE) > 8:
        _CACHE.clear()
    _CACHE[key] = (model, reg)
    return reg
