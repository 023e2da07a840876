"""Drawing the mouth interior of the synthetic talker: cavity, teeth and tongue.

Inside the inner-lip contour the warped photograph says nothing true once the mouth opens wider
or closes further than in the photo, so the interior is drawn: a dark cavity, the upper teeth
hanging from the upper lip, the lower teeth when the jaw is well open, the tongue body low in
the cavity and the tongue tip between the teeth for dental fricatives. The contour is a smooth
closed Catmull-Rom curve through the eight iBUG inner-lip points; edges are anti-aliased by
drawing at 4x and averaging down.
"""
from __future__ import annotations

import cv2
import numpy as np

__all__ = ["smooth_closed_curve", "draw_mouth_interior"]

_SS = 4  # supersampling factor


def smooth_closed_curve(points: np.ndarray, samples_per_span: int = 8) -> np.ndarray:
    """Closed centripetal-free (uniform) Catmull-Rom curve through ``points`` (n, 2).

    Returns (n * samples_per_span, 2): the curve, starting at ``points[0]``, in order.
    """
    p = np.asarray(points, dtype=float)
    n = len(p)
    t = np.linspace(0, 1, samples_per_span, endpoint=False)[:, None]
    out = []
    for i in range(n):
        p0, p1, p2, p3 = p[i - 1], p[i], p[(i + 1) % n], p[(i + 2) % n]
        out.append(0.5 * ((2 * p1) + (-p0 + p2) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t ** 2
                          + (-p0 + 3 * p1 - 3 * p2 + p3) * t ** 3))
    return np.concatenate(out)


def _profile(curve: np.ndarray, xs: np.ndarray) -> np.ndarray:
    order = np.argsort(curve[:, 0])
    return np.interp(xs, curve[order, 0], curve[order, 1])


def draw_mouth_interior(frame: np.ndarray, inner: np.ndarray, mouth_width: float,
                        jaw: float, tongue: float, teeth_rgb: np.ndarray) -> None:
    """Paint the mouth interior into ``frame`` in place.

    Parameters
    ----------
    frame : (H, W, 3) float32 RGB, 0..255.
    inner : (8, 2) float, the inner-lip points (iBUG 60..67) in frame pixels.
    mouth_width : outer mouth width in pixels (sets teeth and tongue sizes).
    jaw : jaw opening control (0..1): shows the lower teeth when well open.
    tongue : tongue-tip control (0..1): the tip shows between the teeth.
    teeth_rgb : (3,) the talker's tooth colour.
    """
    curve = smooth_closed_curve(inner)
    lo = np.floor(curve.min(axis=0)).astype(int) - 2
    hi = np.ceil(curve.max(axis=0)).astype(int) + 3
    H, W = frame.shape[:2]
    lo = np.maximum(lo, 0)
    hi = np.minimum(hi, [W, H])
    if (hi - lo < 2).any():
        return
    bw, bh = (hi - lo) * _SS
    local = (curve - lo + 0.5) * _SS - 0.5
    mask = np.zeros((bh, bw), np.uint8)
    cv2.fillPoly(mask, [np.round(local * 16).astype(np.int32)], 255, lineType=cv2.LINE_8, shift=4)
    if not mask.any():
        return
    ys, xs = np.mgrid[0:bh, 0:bw].astype(np.float32)
    n = len(curve) // 8
    upper = local[: 4 * n + 1]                      # 60 -> 61 -> 62 -> 63 -> 64
    lower = np.concatenate([local[4 * n:], local[:1]])  # 64 -> 65 -> 66 -> 67 -> 60
    xcol = np.arange(bw, dtype=float)
    top = _profile(upper, xcol)[None, :]
    bottom = _profile(lower, xcol)[None, :]
    gap = np.maximum(bottom - top, 1e-3)
    mw = mouth_width * _SS
    cx = 0.5 * (local[0, 0] + local[4 * n, 0])
    half = max(abs(local[4 * n, 0] - local[0, 0]) / 2, 1.0)
    u = (xcol[None, :] - cx) / half                 # -1 .. 1 across the mouth
    taper = np.sqrt(np.clip(1 - (u / 0.95) ** 2, 0, 1))
    depth = np.clip((ys - top) / gap, 0, 1)
    # cavity: dark, darkest in the middle depth
    img = np.empty((bh, bw, 3), np.float32)
    shade = 0.55 + 0.45 * np.abs(2 * depth - 1) ** 1.5
    img[:] = (np.array([62.0, 22.0, 28.0]) * shade[..., None] * (0.75 + 0.25 * np.abs(u)[..., None]))
    # tongue body, low in the cavity
    ty = bottom - 0.06 * mw
    tongue_body = ((xcol[None, :] - cx) / (0.30 * mw)) ** 2 + ((ys - ty) / (0.11 * mw)) ** 2 < 1
    img[tongue_body] = img[tongue_body] * 0.3 + np.array([150.0, 62.0, 72.0]) * 0.7
    # lower teeth when the jaw is well open
    centre_taper = np.sqrt(np.clip(1 - (u / 0.55) ** 2, 0, 1))
    low_h = 0.05 * mw * np.clip((jaw - 0.4) / 0.35, 0, 1) * centre_taper
    lower_teeth = (ys > bottom - low_h) & (ys <= bottom)
    img[lower_teeth] = np.asarray(teeth_rgb, np.float32) * 0.72
    # upper teeth hanging from the upper lip, with gaps between teeth
    up_h = 0.15 * mw * taper
    upper_teeth = (ys >= top) & (ys < top + up_h)
    edges = np.array([0.0, 0.105, 0.19, 0.27, 0.34]) * mw
    dist = np.min(np.abs(np.abs(xcol - cx)[None, :, None] - edges[None, None, :]), axis=2)
    groove = 1.0 - 0.12 * np.exp(-(dist / (0.45 * _SS)) ** 2)
    tooth_shade = (0.8 + 0.2 * taper) * groove * (1.0 - 0.18 * ((ys - top) / np.maximum(up_h, 1)) ** 2)
    tc = np.asarray(teeth_rgb, np.float32)[None, None, :] * tooth_shade[..., None]
    img[upper_teeth] = tc[upper_teeth]
    # tongue tip between the teeth (th, dh)
    if tongue > 0.05:
        tip_y = top + 0.14 * mw
        tip = ((xcol[None, :] - cx) / (0.17 * mw)) ** 2 + ((ys - tip_y) / (0.06 * mw * tongue)) ** 2 < 1
        a = np.clip(tongue * 1.2, 0, 1)
        img[tip] = img[tip] * (1 - a) + np.array([178.0, 88.0, 98.0]) * a
    # shadow under the upper lip
    img *= (0.7 + 0.3 * np.clip((ys - top) / (0.05 * mw + 1), 0, 1))[..., None]
    alpha = mask.astype(np.float32) * (1 / 255)
    small = cv2.resize(img * alpha[..., None], (bw // _SS, bh // _SS), interpolation=cv2.INTER_AREA)
    a_small = cv2.resize(alpha, (bw // _SS, bh // _SS), interpolation=cv2.INTER_AREA)[..., None]
    region = frame[lo[1]:hi[1], lo[0]:hi[0]]
    region[:] = region * (1 - a_small) + small
