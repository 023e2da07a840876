"""The synthetic talker: a real photograph made to speak, with the ground truth of every frame.

Geometry: :func:`controls_to_shape` maps the six articulatory controls of
:mod:`core.sample.articulation` to displacements of the iBUG-68 landmarks (jaw opening drops the
chin, jaw line and lower lip; spread and rounding move the corners and thin or thicken the lips;
closure brings the inner lips together; tuck lifts the lower lip under the upper teeth).

Appearance: :class:`SyntheticTalker` warps the annotated photo piecewise-affinely to each
frame's landmarks (plus anchors on the frame border, so the whole frame moves with the head),
draws the mouth interior (:mod:`core.sample.mouth`) and adds mild sensor noise.
"""
from __future__ import annotations

import cv2
import numpy as np

from core.model.warp import PiecewiseAffineWarp, triangulate
from core.sample.articulation import CONTROLS
from core.sample.mouth import draw_mouth_interior, smooth_closed_curve
from core.shape.align import Similarity

__all__ = ["controls_to_shape", "SyntheticTalker", "head_motion", "inner_gap"]

_UP_IN, _LOW_IN = [61, 62, 63], [67, 66, 65]   # vertically paired inner-lip points
_UP_OUT, _LOW_OUT = [49, 50, 51, 52, 53], [59, 58, 57, 56, 55]


def _interp_y(x: np.ndarray, pts: np.ndarray) -> np.ndarray:
    order = np.argsort(pts[:, 0])
    return np.interp(x, pts[order, 0], pts[order, 1])


def inner_gap(shape: np.ndarray) -> float:
    """Mean vertical inner-lip opening of an iBUG-68 shape (pixels)."""
    return float(np.mean(shape[_LOW_IN, 1] - shape[_UP_IN, 1]))


def controls_to_shape(base: np.ndarray, controls: np.ndarray) -> np.ndarray:
    """iBUG-68 landmarks for one frame of controls.

    Parameters
    ----------
    base : (68, 2) float, the talker's rest shape (the annotated photo), pixels.
    controls : (6,) float, values of ``core.sample.CONTROLS``.

    Returns
    -------
    (68, 2) float, pixels.
    """
    jaw, spread, rnd, clo, tuck, _ = (float(v) for v in controls)
    s = np.asarray(base, dtype=float).copy()
    W = float(np.linalg.norm(s[54] - s[48]))
    mouth = np.arange(48, 68)
    cx = s[48:60, 0].mean()
    # 1. spread and rounding: horizontal scaling about the mouth centre; lip thickness
    h = 1.0 + 0.14 * spread - 0.30 * rnd
    s[mouth, 0] = cx + (s[mouth, 0] - cx) * h
    s[[60, 64], 0] = cx + (s[[60, 64], 0] - cx) * (1 - 0.12 * rnd)
    thick = 1.0 - 0.15 * max(spread, 0.0) + 0.35 * rnd
    up_in = s[[60, 61, 62, 63, 64]]
    low_in = s[[60, 67, 66, 65, 64]]
    ref_u = _interp_y(s[_UP_OUT, 0], up_in)
    ref_l = _interp_y(s[_LOW_OUT, 0], low_in)
    s[_UP_OUT, 1] = ref_u + (s[_UP_OUT, 1] - ref_u) * thick
    s[_LOW_OUT, 1] = ref_l + (s[_LOW_OUT, 1] - ref_l) * thick
    # rounding drops the smile's raised corners towards the lip mid-line and opens a round
    # aperture: the inner lips part at the centre and their side points draw in
    mid_y = 0.5 * (s[51, 1] + s[57, 1])
    s[[48, 54, 60, 64], 1] += (mid_y - s[[48, 54, 60, 64], 1]) * 0.5 * rnd
    s[[61, 63, 65, 67], 0] = cx + (s[[61, 63, 65, 67], 0] - cx) * (1 - 0.25 * rnd)
    ap = 0.12 * W * rnd * np.array([0.9, 1.0, 0.9])
    s[_UP_IN, 1] -= 0.4 * ap
    s[_LOW_IN, 1] += 0.6 * ap
    s[_UP_OUT, 1] -= np.interp(s[_UP_OUT, 0], s[_UP_IN, 0], 0.4 * ap)
    s[_LOW_OUT, 1] += np.interp(s[_LOW_OUT, 0], s[_LOW_IN, 0], 0.6 * ap)
    # 2. jaw opening
    chin_drop, lip_drop = jaw * 0.30 * W, jaw * 0.36 * W
    w_jaw = np.clip(1.0 - np.abs(np.arange(17) - 8) / 8.0, 0, 1) ** 1.3
    s[:17, 1] += chin_drop * w_jaw
    s[_LOW_OUT, 1] += lip_drop * np.array([0.6, 0.9, 1.0, 0.9, 0.6])
    s[_LOW_IN, 1] += lip_drop * np.array([0.85, 1.0, 0.85])
    s[[48, 54], 1] += lip_drop * 0.35
    s[[60, 64], 1] += lip_drop * 0.4
    s[_UP_IN, 1] -= lip_drop * 0.05
    s[_UP_OUT, 1] -= lip_drop * 0.03
    # 3. tuck: the lower lip rises under the upper teeth and rolls in
    if tuck > 0:
        lift = 0.04 * W * tuck
        s[_UP_IN, 1] -= lift
        s[_UP_OUT, 1] -= lift
        target = s[_UP_IN, 1] + 0.10 * W
        old = s[_LOW_IN, 1].copy()
        s[_LOW_IN, 1] = (1 - tuck) * old + tuck * target
        dy = s[_LOW_IN, 1] - old
        shift = np.interp(s[_LOW_OUT, 0], s[_LOW_IN, 0], dy)
        ref = _interp_y(s[_LOW_OUT, 0], s[[60, 67, 66, 65, 64]])
        s[_LOW_OUT, 1] = ref + (s[_LOW_OUT, 1] + shift - ref) * (1 - 0.35 * tuck)
    # 4. closure (last, so bilabials close whatever else moved): the inner lips meet (upper lip moves 40% of the way, lower 60%)
    gap = s[_LOW_IN, 1] - s[_UP_IN, 1]
    closed = np.maximum(gap, 0) * (1.0 - (1.0 - min(max(clo, 0.0), 1.0)) ** 1.5)
    du, dl = 0.4 * closed, -0.6 * closed
    s[_UP_IN, 1] += du
    s[_LOW_IN, 1] += dl
    s[_UP_OUT, 1] += np.interp(s[_UP_OUT, 0], s[_UP_IN, 0], du)
    s[_LOW_OUT, 1] += np.interp(s[_LOW_OUT, 0], s[_LOW_IN, 0], dl)
    return s


def head_motion(n_frames: int, fps: float, rng: np.random.Generator, rotation: float = 0.012,
                translation: float = 2.0, scale: float = 0.01) -> np.ndarray:
    """Slow, small head motion: (n_frames, 4) of (rotation rad, dx px, dy px, scale - 1)."""
    t = np.arange(n_frames) / fps
    out = np.zeros((n_frames, 4))
    for j, amp in enumerate((rotation, translation, translation, scale)):
        f = rng.uniform(0.1, 0.5, size=3)
        ph = rng.uniform(0, 2 * np.pi, size=3)
        w = rng.uniform(0.5, 1.0, size=3)
        out[:, j] = amp * (w[None] * np.sin(2 * np.pi * f[None] * t[:, None] + ph[None])).sum(1) / w.sum()
    return out


class SyntheticTalker:
    """Renders frames of the annotated photo speaking.

    Parameters
    ----------
    photo : (H0, W0, 3) uint8 RGB.
    landmarks : (68, 2) float, the photo's iBUG-68 annotation, photo pixels.
    frame_size : (height, width) of the output frames (even numbers, for H.264).
    zoom : photo pixels -> frame pixels scale (the face is enlarged by this much).
    noise : sensor noise standard deviation (grey levels).
    """

    def __init__(self, photo: np.ndarray, landmarks: np.ndarray, frame_size=(256, 256),
                 zoom: float = 2.0, noise: float = 1.5, margin: int = 32):
        fh, fw = frame_size
        self.frame_size = (int(fh), int(fw))
        self.noise = float(noise)
        lm = np.asarray(landmarks, dtype=float)
        centre = lm[[8, 27]].mean(axis=0)          # between chin and the top of the nose bridge
        self.photo_to_frame = Similarity(zoom, 0.0, fw / 2 - zoom * centre[0], fh / 2 - zoom * centre[1])
        m = margin
        M = self.photo_to_frame.matrix()[:2].copy()
        M[:, 2] += m
        canvas = cv2.warpAffine(photo, M, (fw + 2 * m, fh + 2 * m), flags=cv2.INTER_CUBIC,
                                borderMode=cv2.BORDER_REFLECT)
        self.margin = m
        self.rest = self.photo_to_frame.apply(lm)
        # The photo's own mouth interior (her teeth) would be squashed into a bright line when
        # the lips close: fill it from the surrounding lips; the drawn interior covers it open.
        inside = np.zeros(canvas.shape[:2], np.uint8)
        curve = smooth_closed_curve(self.rest[60:68] + m)
        cv2.fillPoly(inside, [np.round(curve).astype(np.int32)], 255)
        inside = cv2.dilate(inside, np.ones((3, 3), np.uint8))
        canvas = cv2.inpaint(canvas, inside, 5, cv2.INPAINT_TELEA)
        self.canvas = canvas.astype(np.float32)
        xs = np.linspace(-m, fw + m - 1, 7)
        ys = np.linspace(-m, fh + m - 1, 7)
        border = np.array([(x, y) for x in xs for y in (ys[0], ys[-1])]
                          + [(x, y) for y in ys[1:-1] for x in (xs[0], xs[-1])])
        self.anchors = border
        pts = np.concatenate([self.rest, border]) + m
        self.triangles = triangulate(pts)
        self.warp = PiecewiseAffineWarp(pts, self.triangles, canvas.shape[:2])
        self.mouth_width = float(np.linalg.norm(self.rest[54] - self.rest[48]))
        self.teeth_rgb = self._teeth_colour(photo, lm)
        self.face_centre = self.rest[[8, 27]].mean(axis=0)

    @staticmethod
    def _teeth_colour(photo: np.ndarray, lm: np.ndarray) -> np.ndarray:
        mask = np.zeros(photo.shape[:2], np.uint8)
        cv2.fillPoly(mask, [np.round(lm[60:68]).astype(np.int32)], 1)
        px = photo[mask.astype(bool)].astype(float)
        if len(px) < 4:
            return np.array([225.0, 220.0, 205.0])
        bright = px[px.sum(1) >= np.percentile(px.sum(1), 60)]
        return np.clip(bright.mean(axis=0) * 0.95, 0, 255)

    def shape(self, controls: np.ndarray, head: np.ndarray | None = None) -> np.ndarray:
        """Frame landmarks (68, 2) for controls (6,) and head motion (4,) (rot, dx, dy, ds)."""
        s = controls_to_shape(self.rest, controls)
        return self._head(head).apply(s) if head is not None else s

    def _head(self, head: np.ndarray) -> Similarity:
        rot, dx, dy, ds = (float(v) for v in head)
        c = self.face_centre
        about = Similarity(1.0 + ds, rot, 0.0, 0.0)
        shift = c - about.apply(c) + np.array([dx, dy])
        return Similarity(1.0 + ds, rot, float(shift[0]), float(shift[1]))

    def render(self, controls: np.ndarray, head: np.ndarray | None = None,
               rng: np.random.Generator | None = None) -> tuple[np.ndarray, np.ndarray]:
        """One frame: (image (H, W, 3) uint8 RGB, landmarks (68, 2) float frame pixels)."""
        controls = np.asarray(controls, dtype=float)
        if controls.shape != (len(CONTROLS),):
            raise ValueError(f"expected {len(CONTROLS)} controls, got shape {controls.shape}")
        shape = controls_to_shape(self.rest, controls)
        anchors = self.anchors
        if head is not None:
            T = self._head(head)
            shape, anchors = T.apply(shape), T.apply(anchors)
        pts = np.concatenate([shape, anchors])
        img, _ = self.warp.from_base(self.canvas, pts, self.frame_size)
        jaw, tongue = controls[CONTROLS.index("jaw")], controls[CONTROLS.index("tongue")]
        draw_mouth_interior(img, shape[60:68], self.mouth_width, jaw, tongue, self.teeth_rgb)
        if self.noise > 0:
            rng = rng or np.random.default_rng(0)
            img += rng.normal(scale=self.noise, size=img.shape).astype(np.float32)
        return np.clip(img + 0.5, 0, 255).astype(np.uint8), shape
