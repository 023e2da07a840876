"""Draw the iBUG-68 annotation of the astronaut photo as an enlarged overlay.

    python sample_data/astronaut/draw_overlay.py OUT.png [--pts FILE] [--image FILE]
                                                     [--scale 3] [--inset-scale 8] [--margin 12]

Reads ``astronaut.pts`` (iBUG ``.pts``, 1-based on disk) from this folder unless ``--pts``
is given, crops the face region (the points' bounding box plus a margin), enlarges it
``--scale`` times (cubic) and draws the iBUG contours (jaw open, brows, nose bridge, nose
base, eyes closed, outer and inner lip closed), the points and their 0-based indices.

The image is ``--image`` if given, else ``skimage.data.astronaut()`` (public domain).
Drawing uses numpy and OpenCV only (no Qt).
"""
from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

HERE = Path(__file__).resolve().parent

# (first index, last index, closed) for each iBUG-68 contour, 0-based.
CONTOURS = [
    (0, 16, False),   # jaw, subject's right ear side -> chin (8) -> left
    (17, 21, False),  # right brow (image left), outer -> inner
    (22, 26, False),  # left brow, inner -> outer
    (27, 30, False),  # nose bridge, top -> tip (30)
    (31, 35, False),  # nose base, image-left ala -> subnasale (33) -> image-right ala
    (36, 41, True),   # right eye (image left)
    (42, 47, True),   # left eye
    (48, 59, True),   # outer lip
    (60, 67, True),   # inner lip
]
# contour colours (BGR)
COLOURS = {0: (60, 220, 60), 17: (0, 200, 255), 22: (0, 200, 255), 27: (255, 160, 0),
           31: (255, 160, 0), 36: (255, 255, 0), 42: (255, 255, 0), 48: (40, 40, 255),
           60: (255, 60, 220)}
# groups whose labels go towards the group's centre instead of away from it
INWARD = {60}


def read_pts(path: Path) -> np.ndarray:
    """Minimal iBUG .pts reader: returns (n, 2) float, x then y, 0-based pixels."""
    lines = [ln.strip() for ln in Path(path).read_text(encoding="utf-8-sig").splitlines()]
    lines = [ln for ln in lines if ln]
    n = None
    for ln in lines:
        key, sep, value = ln.partition(":")
        if sep and key.strip().lower() == "n_points":
            n = int(value)
    start = lines.index("{") + 1
    end = lines.index("}", start)
    pts = np.array([[float(v) for v in ln.split()] for ln in lines[start:end]], dtype=np.float64)
    if n is not None and len(pts) != n:
        raise ValueError(f"{path}: n_points says {n} but the file lists {len(pts)} points")
    return pts.reshape(-1, 2) - 1.0


def load_image(path: str | None) -> np.ndarray:
    """RGB uint8 image."""
    if path:
        bgr = cv2.imread(path, cv2.IMREAD_COLOR)
        if bgr is None:
            raise SystemExit(f"cannot read image {path}")
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    from skimage import data  # only to fetch the bundled public-domain photo
    return data.astronaut()


def _label_dirs(P: np.ndarray) -> np.ndarray:
    """Unit vector per point saying where its index label goes (away from its contour)."""
    dirs = np.zeros_like(P)
    for a, b, _ in CONTOURS:
        group = P[a:b + 1]
        centre = group.mean(axis=0)
        if a == 31:              # nose base: labels above (the upper lip is below)
            centre = centre + [0.0, 10.0]
        for i in range(a, b + 1):
            d = P[i] - centre
            if a in INWARD:
                d = -d
            if a in (17, 22):    # brows: labels above
                d = np.array([0.0, -1.0])
            if a == 27:          # nose bridge: labels to the image right
                d = np.array([1.0, 0.0])
            n = np.hypot(*d)
            dirs[i] = d / n if n > 1e-6 else (0.0, -1.0)
    return dirs


def render_panel(image: np.ndarray, pts: np.ndarray, box, scale: float, font_size: int = 9,
                 label_dist: float = 2.6, title: str | None = None) -> np.ndarray:
    """Crop ``box = (x0, y0, x1, y1)`` (exclusive ends) of the RGB ``image``, enlarge it
    ``scale`` times and draw contours, points and 0-based indices; returns BGR uint8."""
    from PIL import Image, ImageDraw, ImageFont

    x0, y0, x1, y1 = box
    crop = cv2.cvtColor(np.ascontiguousarray(image[y0:y1, x0:x1]), cv2.COLOR_RGB2BGR)
    W, H = int(round((x1 - x0) * scale)), int(round((y1 - y0) * scale))
    # map output pixel X to source x0 + (X + 0.5) / scale - 0.5 (pixel centres at integers)
    c = 0.5 * scale - 0.5
    M = np.float32([[scale, 0, c], [0, scale, c]])
    big = cv2.warpAffine(crop, M, (W, H), flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REPLICATE)
    P = (pts - [x0, y0] + 0.5) * scale - 0.5
    SHIFT = 4                        # sub-pixel drawing, 1/16 px
    fix = lambda q: tuple(int(round(v * (1 << SHIFT))) for v in q)
    for a, b, closed in CONTOURS:
        poly = np.array([fix(q) for q in P[a:b + 1]], np.int32)
        cv2.polylines(big, [poly], closed, COLOURS[a], 1, cv2.LINE_AA, SHIFT)
    r = max(1.2, min(2.2, scale * 0.33))
    for q in P:
        cv2.circle(big, fix(q), int((r + 0.6) * (1 << SHIFT)), (0, 0, 0), -1, cv2.LINE_AA, SHIFT)
        cv2.circle(big, fix(q), int(r * (1 << SHIFT)), (255, 255, 255), -1, cv2.LINE_AA, SHIFT)

    pil = Image.fromarray(cv2.cvtColor(big, cv2.COLOR_BGR2RGB))
    draw = ImageDraw.Draw(pil)
    font = ImageFont.load_default(size=font_size)
    dirs = _label_dirs(pts)
    for i, q in enumerate(P):
        c = q + dirs[i] * (r + label_dist + font_size * 0.35)
        if -10 < c[0] < W + 10 and -10 < c[1] < H + 10:
            draw.text((float(c[0]), float(c[1])), str(i), font=font, anchor="mm",
                      fill=(255, 255, 255), stroke_width=1, stroke_fill=(0, 0, 0))
    if title:
        draw.text((4, H - 4), title, font=ImageFont.load_default(size=10), anchor="ld",
                  fill=(255, 255, 255), stroke_width=1, stroke_fill=(0, 0, 0))
    return cv2.cvtColor(np.asarray(pil), cv2.COLOR_RGB2BGR)


def draw_overlay(image: np.ndarray, pts: np.ndarray, scale: float = 3, margin: int = 12,
                 inset_scale: float = 8) -> np.ndarray:
    """BGR overlay: the face (points' bounding box + ``margin``) at ``scale`` x, and beside
    it the nose base and mouth at ``inset_scale`` x, where the labels are legible."""
    h, w = image.shape[:2]
    x0 = max(int(np.floor(pts[:, 0].min())) - margin, 0)
    y0 = max(int(np.floor(pts[:, 1].min())) - margin, 0)
    x1 = min(int(np.ceil(pts[:, 0].max())) + margin + 1, w)
    y1 = min(int(np.ceil(pts[:, 1].max())) + margin + 1, h)
    face = render_panel(image, pts, (x0, y0, x1, y1), scale, 9, 1.5,
                        f"iBUG-68, x {x0}-{x1 - 1}, y {y0}-{y1 - 1}, {scale:g}x")
    m = pts[list(range(31, 36)) + list(range(48, 68))]
    ix0, iy0 = int(np.floor(m[:, 0].min())) - 5, int(np.floor(m[:, 1].min())) - 5
    ix1, iy1 = int(np.ceil(m[:, 0].max())) + 6, int(np.ceil(m[:, 1].max())) + 6
    inset = render_panel(image, pts, (ix0, iy0, ix1, iy1), inset_scale, 12, 2.0,
                         f"nose base + lips, x {ix0}-{ix1 - 1}, y {iy0}-{iy1 - 1}, {inset_scale:g}x")
    # mark the inset region on the face panel
    p = lambda x, y: (int(round((x - x0) * scale)), int(round((y - y0) * scale)))
    cv2.rectangle(face, p(ix0, iy0), p(ix1, iy1), (200, 200, 200), 1, cv2.LINE_AA)
    gap = 6
    H = max(face.shape[0], inset.shape[0])
    out = np.full((H, face.shape[1] + gap + inset.shape[1], 3), 40, np.uint8)
    out[:face.shape[0], :face.shape[1]] = face
    out[:inset.shape[0], face.shape[1] + gap:] = inset
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", help="output PNG")
    ap.add_argument("--pts", default=str(HERE / "astronaut.pts"))
    ap.add_argument("--image", default=None, help="image file (default skimage.data.astronaut())")
    ap.add_argument("--scale", type=float, default=3)
    ap.add_argument("--inset-scale", type=float, default=8)
    ap.add_argument("--margin", type=int, default=12)
    args = ap.parse_args(argv)
    pts = read_pts(Path(args.pts))
    out = draw_overlay(load_image(args.image), pts, args.scale, args.margin, args.inset_scale)
    if not cv2.imwrite(args.out, out):
        raise SystemExit(f"cannot write {args.out}")
    print(f"wrote {args.out} ({out.shape[1]}x{out.shape[0]}) from {args.pts}")


if __name__ == "__main__":
    main()
