"""The synthesised mouth drawn into the talker's video at the recording's sharpness (issue 22).

Renderers (:data:`RENDERERS`):

* ``whole-face``: the paper's face, the appearance model's reconstruction warped onto the
  whole mesh and feathered into the frame (:func:`core.synthesis.render.render_frames`);
* ``mouth`` (the default wherever a face goes into video): only the speech region
  (:mod:`core.synthesis.mouth_region`) is replaced, the recording's own pixels everywhere
  else. Its detail is **sample-based**: each frame's pixels are a recorded frame of the talker
  (:mod:`core.synthesis.mouth_samples`: the training frame nearest the synthesised speech
  parameters, with a cost for leaving a recorded run, as Cosatto & Graf 2000 select mouth
  samples) warped in one bilinear resampling from its own tracked landmarks onto the
  synthesised shape. One recorded texture per frame, so teeth and tongue never ghost. Its low
  frequencies (below ``detail_sigma`` px) are replaced by the model's rendering of the
  synthesised parameters, so the mouth's opening, shading and the backdrop's lighting are the
  model's, and the texture the recording's. Without samples (new faces, a sample project
  without video) the model's pixels fill the region;
* ``mouth-model``: the region only, the model's pixels (for comparison).

The seam: the region's blend weight is feathered in the reference frame and warped with the
face at every frame, so it sits on the same skin from frame to frame; and before blending, the
face's colour is pulled to the recording's around the region's edge by a membrane (the
difference recording - face on the blend's outer half, spread inward by normalised Gaussian
convolution: a smooth approximation of gradient-domain cloning, Farbman et al. 2009), so
neither colour nor brightness steps at the edge. Outside the region (weight exactly 0) every
output pixel is the recording's own byte.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["RENDERERS", "DEFAULT_RENDERER", "check_renderer", "RegionCompositor",
           "region_inputs", "render_region_frames"]

RENDERERS = ("mouth", "mouth-model", "whole-face")
DEFAULT_RENDERER = "mouth"
_MARGIN = 6          # px around the face's landmarks in the working crop


def check_renderer(name: str) -> str:
    if name not in RENDERERS:
        raise ValueError(f"renderer must be one of {', '.join(RENDERERS)}, got {name!r}")
    return name


@dataclass(eq=False)
class RegionCompositor:
    """Per-frame region compositing for one model (precomputed base-frame arrays).

    ``region`` a :class:`core.synthesis.mouth_region.SpeechRegion` of ``model``; ``feather``
    the region's soft edge (px, reference frame); ``detail_sigma`` the scale (px) below which
    the recorded sample's detail is kept and above which the model's image is; ``membrane``
    the colour correction's reach (px, None: a third of the region's size; 0: none)."""

    model: object
    region: object
    feather: float = 3.0
    detail_sigma: float = 4.0
    membrane: float | None = None

    def __post_init__(self):
        warp = self.model.appearance.warp
        a = self.region.alpha(self.feather)
        self._alpha = a[warp.mask].astype(np.float32)                    # (n_pix,)
        y0, y1, x0, x1 = self.region.bounds()
        self._reach = float(self.membrane if self.membrane is not None
                            else max(y1 - y0, x1 - x0) / 3.0)
        self._warp = warp

    def composite(self, bg: np.ndarray, pts: np.ndarray, app: np.ndarray,
                  sample: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """(H, W, 3) uint8: ``bg`` (H, W, 3) uint8 with the region of the face of landmarks
        ``pts`` (n, 2) and appearance ``app`` (n_pix, 3) in [0, 1] blended in; ``sample``:
        ``(image (h, w, 3) uint8, its landmarks (n, 2))`` whose pixels give the detail."""
        H, W = bg.shape[:2]
        out = bg.copy()
        if not np.isfinite(pts).all():
            return out
        lo = np.floor(pts.min(0)).astype(int) - _MARGIN
        hi = np.ceil(pts.max(0)).astype(int) + _MARGIN + 1
        x0, y0 = max(lo[0], 0), max(lo[1], 0)
        x1, y1 = min(hi[0], W), min(hi[1], H)
        if x1 <= x0 or y1 <= y0:
            return out
        shape = (y1 - y0, x1 - x0)
        local = pts - np.array([x0, y0], float)
        chans = [app.reshape(-1, 3) * np.float32(255.0), self._alpha[:, None]]
        if sample is not None:
            chans.append(self._warp.sample_positions(sample[1]))      # where it is in the sample
        vals, mask = self._warp.from_base(np.concatenate(chans, 1).astype(np.float32), local,
                                          shape)
        a = vals[..., 3] * mask
        if not (a > 0).any():
            return out
        face = vals[..., :3]
        crop = bg[y0:y1, x0:x1].astype(np.float32)
        if sample is not None:
            img = sample[0]
            src = cv2.remap(img, vals[..., 4:6], None, cv2.INTER_CUBIC,
                            borderMode=cv2.BORDER_REPLICATE).astype(np.float32)
            s = self.detail_sigma
            m = mask.astype(np.float32)
            lp = lambda x: _masked_blur(x, m, s)
            face = src + (lp(face) - lp(src))
        if self._reach > 0:
            w = ((a > 0) & (a < 0.5)).astype(np.float32)
            d = _masked_blur(crop - face, w, self._reach, min_weight=1e-3)
            face = face + d
        sel = a > 0
        blend = crop[sel] + a[sel, None] * (face[sel] - crop[sel])
        region = out[y0:y1, x0:x1]
        region[sel] = np.clip(blend + 0.5, 0, 255).astype(np.uint8)
        return out


def _masked_blur(x: np.ndarray, w: np.ndarray, sigma: float, min_weight: float = 1e-6):
    """Normalised Gaussian convolution of ``x`` (h, w, c) with weights ``w`` (h, w); a wide
    kernel is applied at a reduced resolution (factor ``sigma / 2``: the result is smooth at
    that scale anyway), which keeps a frame within its time budget."""
    num, den = x * w[..., None], w
    h, wd = w.shape
    f = int(min(max(sigma / 2.0, 1.0), 8.0))
    if f > 1 and min(h, wd) >= 4 * f:
        size = (max(wd // f, 1), max(h // f, 1))
        num = cv2.resize(num, size, interpolation=cv2.INTER_AREA)
        den = cv2.resize(den, size, interpolation=cv2.INTER_AREA)
        num = cv2.GaussianBlur(num, (0, 0), sigma / f)
        den = cv2.GaussianBlur(den, (0, 0), sigma / f)
        num = cv2.resize(num, (wd, h), interpolation=cv2.INTER_LINEAR)
        den = cv2.resize(den, (wd, h), interpolation=cv2.INTER_LINEAR)
    else:
        num = cv2.GaussianBlur(num, (0, 0), sigma)
        den = cv2.GaussianBlur(den, (0, 0), sigma)
    return num.reshape(x.shape) / np.maximum(den, min_weight)[..., None]


def render_region_frames(model, params: np.ndarray, poses: np.ndarray, backgrounds,
                         region, *, n_shape: int, samples=None, feather: float = 3.0,
                         progress=None, cancel=None, detail_sigma: float = 4.0):
    """Yield (H, W, 3) uint8 frames: each background with the speech region of the face of
    ``params`` (n, K) raw at ``poses`` (n, 4) drawn in (:class:`RegionCompositor`);
    ``samples`` a :class:`core.synthesis.mouth_samples.MouthSamples` (None: model pixels)."""
    from core.media.progress import Reporter
    from core.model.face_model import _rgb
    from core.synthesis.evaluation import landmark_track

    rep, n = Reporter(progress, cancel), len(params)
    comp = RegionCompositor(model, region, feather=feather, detail_sigma=detail_sigma)
    pca, chunk = model.appearance.pca, 32
    bgs = iter(backgrounds)
    for c0 in range(0, n, chunk):
        c1 = min(c0 + chunk, n)
        pts = landmark_track(model, params[c0:c1, :n_shape], poses[c0:c1])
        app = pca.reconstruct(params[c0:c1, n_shape:]).reshape(c1 - c0, -1, 3)
        for i in range(c0, c1):
            rep.step(i / max(n, 1), f"rendering frame {i + 1}/{n}")
            bg = _rgb(np.asarray(next(bgs)))
            smp = samples.get(i) if samples is not None else None
            yield comp.composite(bg, pts[i - c0], app[i - c0], smp)
    rep.step(1.0, "rendered")


def region_inputs(renderer: str, model, codebook, params: np.ndarray, *, directory=None,
                  exclude=()) -> tuple[object, object, list]:
    """``(region, samples, notes)`` for :func:`core.synthesis.render.render_frames` with
    ``renderer``: the speech region of ``model`` for ``codebook`` and, for ``mouth`` with the
    project ``directory``, the recorded samples of ``params`` (n, K) raw (None and a note if
    they cannot be had: the region then takes the model's pixels)."""
    check_renderer(renderer)
    if renderer == "whole-face":
        return None, None, []
    from core.synthesis.mouth_region import region_for

    region = region_for(model, codebook)
    if renderer != "mouth" or directory is None or not len(params):
        return region, None, []
    from core.synthesis.mouth_samples import mouth_samples

    try:
        smp = mouth_samples(directory, codebook, model, params, exclude=exclude)
    except (ValueError, KeyError) as exc:
        return region, None, [f"no recorded mouth samples ({exc}): model pixels in the region"]
    return region, smp, list(smp.notes)
