"""A first shape without a model: face boxes from OpenCV's Haar cascade, and a scheme's template
(mean) shape placed in a box.

The template of ``ibug68`` ships beside this module as ``ibug68_template.json`` (read as plain
JSON): the generalised-Procrustes mean of the repository's hand annotations and their mirror
images, levelled, in units of the Haar face box, with the box-to-shape mapping calibrated on
the annotated images (see the file's ``note``; :func:`build_template` and
:func:`calibrate_template` make it, ``tests/test_placement.py`` rebuilds it and checks it). A
subset scheme of ``ibug68`` (``mouth38``) takes its points from it.

Boxes are ``(x, y, w, h)`` floats in image pixels (x right, y down, top-left corner and size).
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from core.shape.align import generalised_procrustes
from core.shape.landmarks import Scheme, SchemeError, get_scheme

__all__ = ["FaceTemplate", "detect_faces", "load_template", "place_template", "build_template",
           "calibrate_template", "make_template", "write_template", "upright_sample",
           "level_angle", "TEMPLATE_PATH", "DETECTOR", "BOX_KINDS"]

TEMPLATE_PATH = Path(__file__).with_name("ibug68_template.json")
#: the detector and its settings (``cv2.data.haarcascades`` + cascade; grey image equalised)
DETECTOR = {"cascade": "haarcascade_frontalface_default.xml", "scale_factor": 1.1,
            "min_neighbors": 5, "min_size_fraction": 0.08, "min_size_px": 24,
            "max_side_px": 640, "equalised": True}
#: what a box means: the detector's face box, or the landmarks' bounding box (dragged by hand)
BOX_KINDS = ("detector", "landmarks")


@dataclass(frozen=True)
class FaceTemplate:
    """A scheme's template shape in units of the detector's face box.

    Attributes
    ----------
    scheme : the scheme's name.
    points : (n_points, 2) float; a point lands at ``(x + u w, y + v h)`` in a box (x, y, w, h).
    note, sources, calibration : how it was made (kept from the JSON file).
    """

    scheme: str
    points: np.ndarray
    note: str = ""
    sources: tuple = ()
    calibration: dict = field(default_factory=dict)

    def in_box(self, box, kind: str = "detector") -> np.ndarray:
        """(n_points, 2) image pixels of the template in ``box`` (x, y, w, h).

        ``kind="detector"``: the box is a face box of :func:`detect_faces` (the calibrated
        mapping). ``kind="landmarks"``: the box is where the landmarks' bounding box should be
        (brows to chin, jaw edge to jaw edge, as a box dragged by hand): the template is
        stretched to fill it.
        """
        x, y, w, h = (float(v) for v in np.asarray(box, float).ravel()[:4])
        if not (w > 0 and h > 0):
            raise ValueError(f"a box needs a positive width and height, got {w} x {h}")
        uv = self.points
        if kind == "landmarks":
            lo, hi = uv.min(axis=0), uv.max(axis=0)
            uv = (uv - lo) / (hi - lo)
        elif kind != "detector":
            raise ValueError(f"box kind must be one of {', '.join(BOX_KINDS)}, got {kind!r}")
        return np.c_[x + uv[:, 0] * w, y + uv[:, 1] * h]

    def to_dict(self) -> dict:
        return {"format": "talking-face-workbench face template", "version": 1,
                "scheme": self.scheme, "detector": DETECTOR,
                "units": "x = box_x + u * box_w, y = box_y + v * box_h (box: Haar face box)",
                "note": self.note, "sources": list(self.sources),
                "calibration": self.calibration,
                "points": [[round(float(u), 6), round(float(v), 6)] for u, v in self.points]}

    @classmethod
    def from_dict(cls, d: dict, origin: str = "<dict>") -> "FaceTemplate":
        try:
            pts = np.asarray(d["points"], dtype=float)
            if pts.ndim != 2 or pts.shape[1] != 2 or not np.isfinite(pts).all():
                raise ValueError(f"points must be finite (n, 2), got shape {pts.shape}")
            return cls(str(d["scheme"]), pts, str(d.get("note", "")),
                       tuple(d.get("sources", ())), dict(d.get("calibration", {})))
        except (KeyError, TypeError, ValueError) as exc:
            raise SchemeError(f"{origin}: not a face template ({exc})") from None


@lru_cache(maxsize=8)
def _read_template(path: str) -> FaceTemplate:
    try:
        d = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise SchemeError(f"{path}: cannot read the face template ({exc})") from None
    return FaceTemplate.from_dict(d, origin=path)


def load_template(scheme: str | Scheme = "ibug68") -> FaceTemplate:
    """The shipped template of ``scheme`` (``ibug68``, or a subset of it such as ``mouth38``)."""
    s = get_scheme(scheme) if not isinstance(scheme, Scheme) else scheme
    base = _read_template(str(TEMPLATE_PATH))
    if s.name == base.scheme and s.n_points == len(base.points):
        return base
    if s.source is not None and s.source[0] == base.scheme:
        return FaceTemplate(s.name, base.points[list(s.source[1])], base.note, base.sources,
                            base.calibration)
    raise SchemeError(f"no face template for scheme {s.name!r}: one ships for {base.scheme} "
                      "and its subsets")


def place_template(box, scheme: str | Scheme = "ibug68", kind: str = "detector") -> np.ndarray:
    """(n_points, 2) image pixels: ``scheme``'s template placed in ``box`` (x, y, w, h); see
    :meth:`FaceTemplate.in_box` for ``kind``."""
    return load_template(scheme).in_box(box, kind)


@lru_cache(maxsize=1)
def _cascade():
    import cv2

    path = cv2.data.haarcascades + DETECTOR["cascade"]
    c = cv2.CascadeClassifier(path)
    if c.empty():
        raise RuntimeError(f"{path}: OpenCV's face cascade is missing or unreadable")
    return c


def detect_faces(image: np.ndarray, sizes: tuple[float, float] | None = None) -> np.ndarray:
    """Frontal faces in ``image`` by OpenCV's Haar cascade (settings: :data:`DETECTOR`).

    Parameters
    ----------
    image : (H, W, 3) uint8 RGB or (H, W) uint8 grey.
    sizes : optional (smallest, largest) box side in image pixels to search (e.g. around a
        face size known from the frame before: far fewer scales, ~4x faster on GRID).

    Returns
    -------
    (n_faces, 4) float boxes ``(x, y, w, h)`` in image pixels, largest first (none: (0, 4)).
    Images larger than ``max_side_px`` are searched at that size (boxes scaled back).
    """
    import cv2

    img = np.asarray(image)
    grey = img if img.ndim == 2 else cv2.cvtColor(np.ascontiguousarray(img[..., :3]),
                                                  cv2.COLOR_RGB2GRAY)
    grey = np.ascontiguousarray(grey, dtype=np.uint8)
    h, w = grey.shape
    f = min(1.0, DETECTOR["max_side_px"] / max(h, w))
    if f < 1.0:
        grey = cv2.resize(grey, (round(w * f), round(h * f)), interpolation=cv2.INTER_AREA)
    if DETECTOR["equalised"]:
        grey = cv2.equalizeHist(grey)
    side = max(DETECTOR["min_size_px"], round(DETECTOR["min_size_fraction"] * min(grey.shape)))
    extra = {}
    if sizes is not None:
        side = max(side, int(sizes[0] * f))
        top = max(side + 1, int(np.ceil(sizes[1] * f)))
        extra["maxSize"] = (top, top)
    found = _cascade().detectMultiScale(grey, scaleFactor=DETECTOR["scale_factor"],
                                        minNeighbors=DETECTOR["min_neighbors"],
                                        minSize=(side, side), **extra)
    boxes = np.asarray(found, dtype=float).reshape(-1, 4) / f
    return boxes[np.argsort(-boxes[:, 2] * boxes[:, 3], kind="stable")]


def level_angle(points: np.ndarray, scheme: Scheme) -> float:
    """Tilt of a face (radians, positive = turned clockwise on screen): the direction of the
    mean left-right vector over ``scheme``'s mirror pairs (points (n_points, 2) pixels)."""
    pairs = np.asarray(scheme.mirror_pairs, int).reshape(-1, 2)
    if not len(pairs):
        raise SchemeError(f"scheme {scheme.name!r} has no mirror pairs to level a face by")
    v = (points[pairs[:, 1]] - points[pairs[:, 0]]).sum(axis=0)
    return float(np.arctan2(v[1], v[0]))


def _rotate(points: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return points @ np.array([[c, s], [-s, c]])  # rows: (c x - s y, s x + c y)


def build_template(shapes: np.ndarray, scheme: str | Scheme = "ibug68") -> np.ndarray:
    """The template shape: generalised Procrustes mean of ``shapes`` and their mirror images.

    Parameters
    ----------
    shapes : (n_shapes, n_points, 2) float pixels, complete annotations in ``scheme``.

    Returns
    -------
    (n_points, 2) float: the mean, centred, unit Frobenius norm, levelled (mirror pairs
    horizontal) and, with the mirror images in the mean, left-right symmetric.
    """
    s = get_scheme(scheme) if not isinstance(scheme, Scheme) else scheme
    X = np.asarray(shapes, dtype=float)
    both = np.concatenate([X, np.stack([s.mirror(p, 0.0) for p in X])])
    mean = generalised_procrustes(both).mean
    return _rotate(mean, -level_angle(mean, s))


def _fit_scale_shift(template: np.ndarray, points: np.ndarray) -> tuple[float, np.ndarray]:
    """Least-squares ``k, c`` with ``k * template + c ~ points`` (no rotation)."""
    a, b = template - template.mean(axis=0), points - points.mean(axis=0)
    k = float((a * b).sum() / (a * a).sum())
    return k, points.mean(axis=0) - k * template.mean(axis=0)


def calibrate_template(mean: np.ndarray, samples, scheme: str | Scheme = "ibug68",
                       note: str = "", sources=()) -> FaceTemplate:
    """The box-to-shape mapping, from face boxes and the hand annotations in them.

    Parameters
    ----------
    mean : (n_points, 2) the template shape (:func:`build_template`).
    samples : iterable of ``(name, box (x, y, w, h), points (n_points, 2))``: a detector box
        and the annotation of the same upright face, pixels.

    Returns
    -------
    FaceTemplate whose points are ``k mean + c`` in box units, with ``k`` and ``c`` the means
    over the samples of each one's least-squares scale and shift (no rotation) divided by its
    box width; ``calibration`` lists each sample's mean point error when placed from its box,
    and the same with that annotation left out of the mapping (all samples whose names agree
    up to a " (" suffix, e.g. " (mirrored)"), in pixels and box widths.
    """
    s = get_scheme(scheme) if not isinstance(scheme, Scheme) else scheme
    samples = [(str(n), np.asarray(b, float)[:4], np.asarray(p, float)) for n, b, p in samples]
    if not samples:
        raise ValueError("calibrating a template needs at least one (box, annotation) sample")
    ks, cs = [], []
    for _, (x, y, w, _h), pts in samples:
        k, c = _fit_scale_shift(mean, pts)
        ks.append(k / w)
        cs.append((c - (x, y)) / w)
    ks, cs = np.asarray(ks), np.asarray(cs)
    rows = []
    groups = np.asarray([n.split(" (")[0] for n, _, _ in samples])
    for i, (name, box, pts) in enumerate(samples):
        others = groups != groups[i]  # leave out every view of this annotation
        err = {}
        for what, sel in (("mean_error", slice(None)), ("left_out_error", others)):
            if not others.any() and what == "left_out_error":
                continue
            uv = ks[sel].mean() * mean + cs[sel].mean(axis=0)
            e = float(np.linalg.norm(FaceTemplate(s.name, uv).in_box(box) - pts, axis=1).mean())
            err[what + "_px"], err[what + "_box"] = round(e, 3), round(e / box[2], 5)
        rows.append({"sample": name, "box": [round(float(v), 2) for v in box], **err})
    uv = ks.mean() * mean + cs.mean(axis=0)
    summary = {"samples": rows,
               "mean_error_box": round(float(np.mean([r["mean_error_box"] for r in rows])), 5)}
    if all("left_out_error_box" in r for r in rows):
        summary["left_out_error_box"] = round(
            float(np.mean([r["left_out_error_box"] for r in rows])), 5)
    return FaceTemplate(s.name, uv, note, tuple(sources), summary)


def write_template(template: FaceTemplate, path: str | Path = TEMPLATE_PATH) -> None:
    """Save ``template`` as JSON (atomically)."""
    from core.media.atomic import atomic_write_text

    atomic_write_text(path, json.dumps(template.to_dict(), indent=1) + "\n")
    _read_template.cache_clear()


def upright_sample(name: str, image: np.ndarray, points: np.ndarray,
                   scheme: str | Scheme = "ibug68", mirror: bool = False):
    """One calibration sample: the image turned upright about the annotation's centre (and
    mirrored if asked), its annotation moved with it, and the detector box on it that holds
    the annotation's centre (the nearest such; None when the detector misses the face).

    Returns ``(name, box (4,), points (n_points, 2))`` or None.
    """
    import cv2

    s = get_scheme(scheme) if not isinstance(scheme, Scheme) else scheme
    img, pts = np.asarray(image), np.asarray(points, float)
    if mirror:
        img, pts = np.ascontiguousarray(img[:, ::-1]), s.mirror(pts, img.shape[1])
    centre = pts.mean(axis=0)
    a = level_angle(pts, s)
    m = cv2.getRotationMatrix2D((float(centre[0]), float(centre[1])), float(np.degrees(a)), 1.0)
    img = cv2.warpAffine(img, m, (img.shape[1], img.shape[0]), flags=cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_REPLICATE)
    pts = pts @ m[:, :2].T + m[:, 2]
    mid = (pts.min(axis=0) + pts.max(axis=0)) / 2
    boxes = [b for b in detect_faces(img)
             if b[0] <= mid[0] <= b[0] + b[2] and b[1] <= mid[1] <= b[1] + b[3]]
    if not boxes:
        return None
    box = min(boxes, key=lambda b: float(np.hypot(*(b[:2] + b[2:] / 2 - mid))))
    return (name + (" (mirrored)" if mirror else ""), box, pts)


def make_template(annotated, scheme: str | Scheme = "ibug68", note: str = "") -> FaceTemplate:
    """Build and calibrate a template from hand annotations.

    Parameters
    ----------
    annotated : list of ``(name, image (H, W, 3) uint8, points (n_points, 2) pixels)``,
        complete annotations of ``scheme``.

    Returns
    -------
    FaceTemplate: the shape of :func:`build_template` of all the annotations, the mapping of
    :func:`calibrate_template` over every image, and its mirror image, turned upright, on which
    the detector finds the face (``sources`` names each annotation and says which it missed).
    """
    annotated = list(annotated)
    mean = build_template(np.stack([p for _, _, p in annotated]), scheme)
    samples, sources = [], []
    for name, image, pts in annotated:
        found = [upright_sample(name, image, pts, scheme, mirror=m) for m in (False, True)]
        samples += [f for f in found if f is not None]
        missed = sum(f is None for f in found)
        sources.append(name + (f" (detector missed {missed} of 2 views)" if missed else ""))
    return calibrate_template(mean, samples, scheme, note, sources)
