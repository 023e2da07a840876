"""The scheme's numbered diagram for Help: every point of the scheme drawn on its template face
(:func:`core.shape.load_template`, the mean of real annotations) with its number, in its
group's colour, the contours joining them, and the mouth enlarged beside the face. Rendered
from the scheme itself, so it always matches the numbers of the hint line and the legend.
"""
from __future__ import annotations

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

from core.shape import SchemeError, load_template
from workbench.items import point_colours

__all__ = ["SchemeDiagram", "render_scheme"]

BACKGROUND, SKIN, LINE = (28, 30, 34), (92, 74, 66), (200, 200, 200)
#: label direction per group family: "out" (from the group's centre), "in", or a fixed vector
DIRECTIONS = {"jaw": "face", "brow": (0.0, -1.0), "nose_bridge": (1.0, 0.0),
              "nose_base": (0.0, 1.0), "eye": "out", "outer_lip": "out", "inner_lip": "in"}
MOUTH_GROUPS = ("outer_lip", "inner_lip")


def _family(group: str) -> str:
    return group.rsplit("_", 1)[0] if group.endswith(("_right", "_left")) else group


def _directions(scheme, pts: np.ndarray) -> np.ndarray:
    """(n, 2) unit vectors: where each point's number goes, away from its neighbours."""
    out = np.zeros_like(pts)
    centre = pts.mean(axis=0)
    for g, idx in scheme.groups.items():
        idx = list(idx)
        rule = DIRECTIONS.get(_family(g), "out")
        c = pts[idx].mean(axis=0)
        if rule == "face":
            d = pts[idx] - centre
        elif rule in ("out", "in"):
            d = (pts[idx] - c) * (1 if rule == "out" else -1)
        else:
            d = np.tile(np.asarray(rule, float), (len(idx), 1))
        out[idx] = d
    norm = np.linalg.norm(out, axis=1, keepdims=True)
    out = np.where(norm > 1e-9, out / np.maximum(norm, 1e-9), (0.0, -1.0))
    return out


def _spread(centres: np.ndarray, half: np.ndarray, dots: np.ndarray, r: float,
            rounds: int = 80) -> np.ndarray:
    """Push label boxes (centres (n, 2), half sizes (n, 2)) apart from each other and off the
    dots (m, 2) of radius ``r`` (pixels); a few rounds of pairwise separation."""
    c = centres.copy()
    for _ in range(rounds):
        d = c[:, None, :] - c[None, :, :]
        gap = half[:, None, :] + half[None, :, :] - np.abs(d)
        hit = (gap > 0).all(axis=2) & ~np.eye(len(c), dtype=bool)
        dd = c[:, None, :] - dots[None, :, :]
        dgap = half[:, None, :] + r - np.abs(dd)
        dhit = (dgap > 0).all(axis=2)
        if not hit.any() and not dhit.any():
            break
        push = np.zeros_like(c)
        for hits, gaps, diff, share in ((hit, gap, d, 0.5), (dhit, dgap, dd, 1.0)):
            axis = np.argmin(gaps, axis=2)              # separate along the smaller overlap
            sign = np.where(np.take_along_axis(diff, axis[..., None], 2)[..., 0] >= 0, 1, -1)
            amount = np.take_along_axis(gaps, axis[..., None], 2)[..., 0] * share + 0.5
            for k in (0, 1):
                push[:, k] += np.where(hits & (axis == k), sign * amount, 0).sum(axis=1)
        c += np.clip(push, -4, 4)
    return c


def _draw_panel(p: QtGui.QPainter, scheme, pts: np.ndarray, keep: np.ndarray,
                rect: QtCore.QRectF, font_px: int, dot_px: float, silhouette: bool) -> np.ndarray:
    """Draw the points ``keep`` (indices) of ``pts`` (n, 2 template units) into ``rect``;
    returns (n, 2) pixel positions of all points (NaN for those not drawn)."""
    sub = pts[keep]
    lo, hi = sub.min(axis=0), sub.max(axis=0)
    pad = 2.6 * font_px
    s = min((rect.width() - 2 * pad) / (hi - lo)[0], (rect.height() - 2 * pad) / (hi - lo)[1])
    off = np.array([rect.center().x(), rect.center().y()]) - s * (lo + hi) / 2
    xy = np.full_like(pts, np.nan)
    xy[keep] = pts[keep] * s + off
    kept = set(int(i) for i in keep)
    if silhouette and "jaw" in scheme.groups and len(scheme.groups["jaw"]) >= 3:
        jaw = xy[list(scheme.groups["jaw"])]
        top = np.nanmin(xy[:, 1]) - 0.18 * (jaw[:, 1].max() - np.nanmin(xy[:, 1]))
        path = QtGui.QPainterPath(QtCore.QPointF(*jaw[0]))
        for q in jaw[1:]:
            path.lineTo(QtCore.QPointF(*q))
        path.cubicTo(QtCore.QPointF(jaw[-1, 0], top), QtCore.QPointF(jaw[0, 0], top),
                     QtCore.QPointF(*jaw[0]))
        p.setPen(QtCore.Qt.PenStyle.NoPen)
        p.setBrush(QtGui.QColor(*SKIN))
        p.drawPath(path)
    p.setPen(QtGui.QPen(QtGui.QColor(*LINE), 1.2))
    for a, b in scheme.edges():
        if a in kept and b in kept:
            p.drawLine(QtCore.QPointF(*xy[a]), QtCore.QPointF(*xy[b]))
    colours = point_colours(scheme)
    font = QtGui.QFont()
    font.setPixelSize(font_px)
    p.setFont(font)
    metrics = QtGui.QFontMetricsF(font)
    half = np.array([[metrics.horizontalAdvance(str(i)) / 2 + 1, metrics.height() / 2]
                     for i in keep])
    dirs = _directions(scheme, pts)[keep]
    start = xy[keep] + dirs * (dot_px + half * np.abs(dirs) * 1.1 + 1)
    centres = _spread(start, half, xy[keep], dot_px)
    for k, i in enumerate(keep):
        colour = QtGui.QColor(*(int(c) for c in colours[i]))
        p.setPen(QtGui.QPen(QtGui.QColor(0, 0, 0), 1))
        p.setBrush(colour)
        p.drawEllipse(QtCore.QPointF(*xy[i]), dot_px, dot_px)
        p.setPen(colour)
        box = QtCore.QRectF(centres[k, 0] - half[k, 0], centres[k, 1] - half[k, 1],
                            2 * half[k, 0], 2 * half[k, 1])
        p.drawText(box, QtCore.Qt.AlignmentFlag.AlignCenter, str(i))
    return xy


def render_scheme(scheme, size=(980, 560)) -> tuple[QtGui.QImage, np.ndarray]:
    """The numbered diagram of ``scheme`` as an ARGB image ``size`` (w, h) pixels, and the
    (n_points, 2) pixel positions of its points in the whole-face panel. Raises SchemeError
    if the scheme has no template."""
    pts = load_template(scheme).points
    w, h = size
    img = QtGui.QImage(w, h, QtGui.QImage.Format.Format_ARGB32)
    img.fill(QtGui.QColor(*BACKGROUND))
    p = QtGui.QPainter(img)
    p.setRenderHint(QtGui.QPainter.RenderHint.Antialiasing)
    title = QtGui.QFont()
    title.setPixelSize(14)
    p.setFont(title)
    p.setPen(QtGui.QColor(235, 235, 235))
    p.drawText(QtCore.QRectF(12, 6, w - 24, 40), QtCore.Qt.TextFlag.TextWordWrap,
               f"{scheme.name}: {scheme.n_points} points, numbered as in the hint line (from 0), "
               "on the template face. \"Right\" is the subject's right: the image's left.")
    mouth = [i for g in MOUTH_GROUPS for i in scheme.groups.get(g, ())]
    split = 0.5 if mouth else 1.0
    face = _draw_panel(p, scheme, pts, np.arange(len(pts)),
                       QtCore.QRectF(0, 44, w * split, h - 44), 11, 3.5, True)
    if mouth:
        p.setPen(QtGui.QColor(235, 235, 235))
        p.setFont(title)
        p.drawText(QtCore.QRectF(w * split, 44, w * (1 - split), 24),
                   QtCore.Qt.AlignmentFlag.AlignHCenter, "the mouth, enlarged")
        _draw_panel(p, scheme, pts, np.asarray(sorted(set(mouth))),
                    QtCore.QRectF(w * split, 70, w * (1 - split), h - 90), 15, 5.0, False)
    p.end()
    return img, face


class SchemeDiagram(QtWidgets.QLabel):
    """The diagram of a scheme in a label (a Help page); says so when there is no template."""

    def __init__(self, scheme, parent=None):
        super().__init__(parent)
        self.scheme = scheme
        self.setAlignment(QtCore.Qt.AlignmentFlag.AlignCenter)
        try:
            self.image, self.positions = render_scheme(scheme)
        except SchemeError as exc:
            self.image, self.positions = None, None
            self.setText(f"No diagram for scheme {scheme.name}: {exc}")
            return
        self.setPixmap(QtGui.QPixmap.fromImage(self.image))
