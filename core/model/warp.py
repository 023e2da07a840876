"""Piecewise-affine warps between a base (reference) shape and image shapes.

A shape is a set of landmarks, ``points : (n_points, 2) float, x then y, pixels`` (0-based,
pixel centres at integer coordinates, x = column, y = row). A mesh is ``triangles : (n_tri, 3)
int`` indices into the points. :class:`PiecewiseAffineWarp` precomputes, once per base shape,
the pixels of the base frame covered by the mesh, so that sampling an image into the base
frame (:meth:`~PiecewiseAffineWarp.to_base`, shape-normalised appearance) and rendering base
values into an image (:meth:`~PiecewiseAffineWarp.from_base`) are a few vectorised NumPy
operations plus one ``cv2.remap``.

Orientation: every triangle returned by :func:`triangulate` has a positive signed area
``0.5 * ((x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0))``, i.e. it is counter-clockwise in
the (x, y) coordinate plane (which, displayed with y pointing down, looks clockwise).

Sampling is bilinear ``cv2.remap`` with float32 maps: exact with OpenCV 5, quantised to
1/32 px by OpenCV 4; integer images give integer-rounded samples (pass float32 images for
smooth appearance values). cv2.remap limits images to fewer than 32767 px per side. A warp is
read-only after construction and may be shared between threads.
"""
from __future__ import annotations

import cv2
import numpy as np
from scipy.ndimage import distance_transform_edt
from scipy.spatial import Delaunay, QhullError

__all__ = ["DegenerateMeshError", "PiecewiseAffineWarp", "triangle_areas", "triangulate",
           "warp_points"]

_EPS = 1e-6          # px: a pixel centre this close to a triangle counts as inside it
_MAX_COLS = 4096     # cv2.remap needs maps narrower than SHRT_MAX
_RING = 2.0          # px: base values are extended this far outside the mask for rendering
_OUTSIDE = -1.0e6    # map coordinate that is outside every image


class DegenerateMeshError(ValueError):
    """A mesh has (near-)zero-area triangles, non-finite points or unusable points.

    Attributes ``triangles`` (offending triangle indices) and ``areas`` (their signed areas,
    px^2) are lists; either may be empty when the problem is about points.
    """

    def __init__(self, message: str, triangles=(), areas=()):
        super().__init__(message)
        self.triangles = [int(t) for t in triangles]
        self.areas = [float(a) for a in areas]


def _as_points(points, name: str = "points") -> np.ndarray:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"{name} must be (n, 2) x, y; got shape {p.shape}")
    return p


def _check_triangles(triangles, n_points: int) -> np.ndarray:
    t = np.asarray(triangles)
    if t.ndim != 2 or t.shape[1] != 3:
        raise ValueError(f"triangles must be (n_tri, 3); got shape {t.shape}")
    if t.size and not np.issubdtype(t.dtype, np.integer):
        if not (np.isfinite(t).all() and np.all(t == np.round(t))):
            raise ValueError("triangles must hold integer vertex indices")
    t = t.astype(np.intp)
    if t.size and (t.min() < 0 or t.max() >= n_points):
        raise ValueError(f"triangle vertex indices must lie in [0, {n_points}); "
                         f"got [{t.min()}, {t.max()}]")
    return t


def triangle_areas(points, triangles) -> np.ndarray:
    """Signed areas, (n_tri,) float64, px^2, of ``triangles : (n_tri, 3) int`` over
    ``points : (n_points, 2) float, x then y, pixels``; positive = counter-clockwise in the
    (x, y) plane (see the module docstring)."""
    p = _as_points(points)
    v = p[_check_triangles(triangles, len(p))]
    e1, e2 = v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]
    return 0.5 * (e1[:, 0] * e2[:, 1] - e2[:, 0] * e1[:, 1])


def _drop_hull_slivers(tri, neighbors, bad, n_points):
    """Peel degenerate triangles that touch the mesh boundary (Delaunay slivers on
    near-collinear hull points), as long as every point stays a vertex of some triangle."""
    alive = np.ones(len(tri), bool)
    uses = np.bincount(tri.ravel(), minlength=n_points)
    changed = True
    while changed:  # one-off: loops over the (few) degenerate triangles only
        changed = False
        for i in np.flatnonzero(bad & alive):
            nb = neighbors[i]
            on_boundary = (nb < 0) | ~alive[np.where(nb < 0, 0, nb)]
            if on_boundary.any() and np.all(uses[tri[i]] > 1):
                alive[i] = False
                uses[tri[i]] -= 1
                changed = True
    return tri[alive], bad[alive]


def triangulate(points, triangles=None, *, rel_tol: float = 1e-3) -> np.ndarray:
    """Delaunay-triangulate ``points`` (or validate ``triangles``) and orient the result.

    Parameters
    ----------
    points : (n_points, 2) float, x then y, pixels.
    triangles : (n_tri, 3) int or None. None: scipy Delaunay; boundary slivers it makes on
        near-collinear hull points are dropped when that leaves every point in the mesh.
    rel_tol : a triangle is degenerate when ``|area| < rel_tol * median(|area|)`` or area == 0.

    Returns
    -------
    (n_tri, 3) intp, each row ordered so that its signed area is positive.

    Raises
    ------
    DegenerateMeshError : degenerate triangles (message lists index, vertices, area),
        non-finite points, or points Delaunay left out (duplicated / coincident points).
    ValueError : malformed ``triangles`` (shape, non-integer or out-of-range indices).
    """
    p = _as_points(points)
    n = len(p)
    finite = np.isfinite(p).all(axis=1)
    neighbors = None
    if triangles is None:
        if not finite.all():
            raise DegenerateMeshError(
                f"non-finite points {np.flatnonzero(~finite).tolist()}: cannot triangulate")
        try:
            d = Delaunay(p)
        except (QhullError, ValueError) as exc:
            raise DegenerateMeshError(f"Delaunay triangulation failed (fewer than 3 points, "
                                      f"all collinear or coincident?): {exc}") from None
        tri, neighbors = d.simplices.astype(np.intp), d.neighbors
        unused = np.setdiff1d(np.arange(n), tri)
        if unused.size:
            raise DegenerateMeshError(f"points {unused.tolist()} are not vertices of the "
                                      "Delaunay mesh (duplicated or coincident points?)")
    else:
        tri = _check_triangles(triangles, n).copy()
        if len(tri) == 0:
            raise DegenerateMeshError("empty triangle list")
    area = triangle_areas(p, tri)
    flip = area < 0
    tri[flip] = tri[flip][:, [0, 2, 1]]
    area = np.abs(area)
    with np.errstate(invalid="ignore"):
        bad = ~((area >= rel_tol * np.median(area)) & (area > 0))  # NaN -> bad
    if neighbors is not None and bad.any():
        tri, bad = _drop_hull_slivers(tri, neighbors, bad, n)
        area = triangle_areas(p, tri)
    if bad.any():
        idx = np.flatnonzero(bad)
        parts = [f"#{i} {tri[i].tolist()} area {area[i]:.3g}" for i in idx[:10]]
        more = f" and {idx.size - 10} more" if idx.size > 10 else ""
        raise DegenerateMeshError(
            f"degenerate triangles (|area| < {rel_tol:g} * median |area| "
            f"{np.nanmedian(np.abs(area)):.3g} px^2, or non-finite): "
            + "; ".join(parts) + more, idx, area[idx])
    return tri


def _bary_coeffs(verts: np.ndarray) -> np.ndarray:
    """(t, 3, 2) vertices -> (t, 3, 3) C with barycentric ``lam_i = C[i,0]*x + C[i,1]*y +
    C[i,2]``; rows of degenerate triangles are inf/nan."""
    x, y = verts[..., 0], verts[..., 1]
    j, k = [1, 2, 0], [2, 0, 1]
    c = np.stack([y[:, j] - y[:, k], x[:, k] - x[:, j],
                  x[:, j] * y[:, k] - x[:, k] * y[:, j]], axis=-1)
    det = c[:, 0, 0] * x[:, 0] + c[:, 0, 1] * y[:, 0] + c[:, 0, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        return c / det[:, None, None]


def _offsets(counts: np.ndarray) -> np.ndarray:
    """For run lengths ``counts`` (r,): offset of each element within its run, (N,) int64."""
    ends = np.cumsum(counts)
    return np.arange(ends[-1] if len(ends) else 0) - np.repeat(ends - counts, counts)


def _items(a: np.ndarray) -> np.ndarray:
    """(N, C) C-contiguous array -> (N,) view with one opaque item per row."""
    return a.view(np.dtype((np.void, a.dtype.itemsize * a.shape[1]))).reshape(-1)


def _put_rows(dst: np.ndarray, index: np.ndarray, rows: np.ndarray) -> None:
    """``dst[index] = rows`` for (N, C) / (n, C) C-contiguous arrays; much faster than
    numpy's 2-D fancy assignment because each row moves as one item."""
    np.put(_items(dst), index, _items(np.ascontiguousarray(rows, dtype=dst.dtype)))


def _spans(verts: np.ndarray, valid: np.ndarray, h: int, w: int):
    """Scan-convert triangles into horizontal runs of pixel centres (inclusive edges).

    verts (t, 3, 2) float64; valid (t,) bool. Returns tri, row, col0, count (s,) int64 for the
    non-empty runs clipped to an (h, w) frame. Pixels on shared edges appear in both runs.
    """
    valid = valid & np.isfinite(verts).all(axis=(1, 2))
    v = np.take_along_axis(verts, np.argsort(verts[..., 1], axis=1)[..., None], axis=1)
    v = np.where(valid[:, None, None], v, 0.0)
    (x0, x1, x2), (y0, y1, y2) = v[..., 0].T, v[..., 1].T
    with np.errstate(divide="ignore", invalid="ignore"):   # inverse slopes dx/dy, 0 if flat
        slopes = [np.where(yb > ya, (xb - xa) / (yb - ya), 0.0)
                  for xa, ya, xb, yb in ((x0, y0, x2, y2), (x0, y0, x1, y1), (x1, y1, x2, y2))]
    r0 = np.maximum(np.ceil(y0 - _EPS), 0)
    r1 = np.minimum(np.floor(y2 + _EPS), h - 1)
    nrows = np.where(valid & (r1 >= r0), r1 - r0 + 1, 0).astype(np.int64)
    tri = np.repeat(np.arange(len(v)), nrows)
    y = (r0 - (np.cumsum(nrows) - nrows))[tri] + np.arange(tri.size)
    X0, X1, Y0, Y1, Y2, SL, S1, S2 = np.stack([x0, x1, y0, y1, y2, *slopes]).take(tri, axis=1)
    yc = np.minimum(np.maximum(y, Y0), Y2)
    x_long = X0 + (yc - Y0) * SL
    x_short = np.where(yc < Y1, X0 + (yc - Y0) * S1, X1 + (yc - Y1) * S2)
    c0 = np.maximum(np.ceil(np.minimum(x_long, x_short) - _EPS), 0)
    cnt = np.minimum(np.floor(np.maximum(x_long, x_short) + _EPS), w - 1) - c0 + 1
    keep = np.flatnonzero(cnt > 0)
    return (tri[keep], y[keep].astype(np.int64), c0[keep].astype(np.int64),
            cnt[keep].astype(np.int64))


def _layout(n: int):
    rows = max(1, -(-n // _MAX_COLS))
    return rows, max(1, -(-n // rows))


def _expand(s: np.ndarray, c: np.ndarray, counts: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Per-run start ``s`` and per-pixel step ``c`` (complex x + iy) -> (N, 2) float32 map."""
    out = np.repeat(c.astype(np.complex64), counts)
    out *= k
    out += np.repeat(s.astype(np.complex64), counts)
    return out.view(np.float32).reshape(-1, 2)


def _remap(img, maps, border, value=0.0):
    """cv2.remap with (rows, cols, 2) float32 maps; splits images of more than 4 channels."""
    if img.ndim == 3 and img.shape[2] > 4:
        return np.concatenate([_remap(np.ascontiguousarray(img[..., i:i + 4]), maps, border,
                                      value).reshape(maps.shape[:2] + (-1,))
                               for i in range(0, img.shape[2], 4)], axis=2)
    return cv2.remap(img, maps, None, cv2.INTER_LINEAR, borderMode=border,
                     borderValue=(float(value),) * 4)


def _locate(query: np.ndarray, coef: np.ndarray, verts: np.ndarray):
    """Barycentrics (m, 3) of each query point w.r.t. its containing triangle, or else the
    nearest one (extrapolated), and that triangle's index (m,)."""
    valid = np.isfinite(coef).all(axis=(1, 2))
    a = verts
    d = verts[:, [1, 2, 0]] - a                                   # (t, 3, 2) edge vectors
    dd = np.where(valid[:, None] & ((d ** 2).sum(-1) > 0), (d ** 2).sum(-1), 1.0)
    tri = np.zeros(len(query), np.intp)
    lam = np.empty((len(query), 3))
    step = max(1, 1_000_000 // (3 * len(coef)))
    for i in range(0, len(query), step):  # chunks bound memory; no per-point loop
        q = query[i:i + step]
        la = (coef[None, :, :, 0] * q[:, None, None, 0] + coef[None, :, :, 1] * q[:, None, None, 1]
              + coef[None, :, :, 2])                                           # (m, t, 3)
        rel = q[:, None, None, :] - a[None]                                    # (m, t, 3, 2)
        tpar = np.clip((rel * d[None]).sum(-1) / dd[None], 0.0, 1.0)
        dist = ((rel - tpar[..., None] * d[None]) ** 2).sum(-1).min(-1)        # (m, t)
        dist = np.where(la.min(-1) >= -1e-9, 0.0, dist)
        dist[:, ~valid] = np.inf
        tri[i:i + step] = np.argmin(dist, axis=1)
        lam[i:i + step] = la[np.arange(len(q)), tri[i:i + step]]
    return lam, tri


def warp_points(src_points, dst_points, triangles, query) -> np.ndarray:
    """Map ``query`` ((m, 2) float, x then y, source pixels) through the piecewise affine
    taking ``src_points`` to ``dst_points`` ((n_points, 2) each) over ``triangles`` ((n_tri, 3)
    int, any orientation): (m, 2) float64 destination pixels, as
    :meth:`PiecewiseAffineWarp.warp_points` (nearest-triangle extrapolation outside)."""
    src, dst, q = _as_points(src_points), _as_points(dst_points), _as_points(query, "query")
    if src.shape != dst.shape:
        raise ValueError(f"src_points {src.shape} and dst_points {dst.shape} differ")
    tri = _check_triangles(triangles, len(src))
    coef = _bary_coeffs(src[tri])
    if not np.isfinite(coef).all(axis=(1, 2)).any():
        raise DegenerateMeshError("no non-degenerate source triangle")
    lam, t = _locate(q, coef, src[tri])
    return np.einsum("mk,mkd->md", lam, dst[tri[t]])


class PiecewiseAffineWarp:
    """Piecewise-affine warp precomputed for one base shape and mesh.

    Parameters
    ----------
    base_points : (n_points, 2) float, x then y, base-frame pixels.
    triangles : (n_tri, 3) int, or None for Delaunay; validated and re-oriented by
        :func:`triangulate` (``self.triangles`` holds the oriented copy).
    shape : (h, w) of the base frame; default ``(ceil(max y) + 1, ceil(max x) + 1)``. Mesh
        parts outside the frame are clipped away (and render with replicated border values),
        so keep the base shape inside the frame, ideally with a margin of a pixel or two.

    Attributes
    ----------
    mask : (h, w) bool, pixel centres inside the closed mesh.
    pixels : (n_pix, 2) float64, x then y of the mask pixels in row-major order.
    pixel_triangle : (n_pix,) intp; a pixel on a shared edge belongs to one triangle only.
    bary : (n_pix, 3) float32 barycentric weights; vertex_index : (n_pix, 3) intp.
    """

    def __init__(self, base_points, triangles, shape=None):
        base = _as_points(base_points, "base_points").copy()
        if not np.isfinite(base).all():
            raise DegenerateMeshError("base_points contain non-finite values")
        self.triangles = triangulate(base, triangles)
        self.base_points = base
        if shape is None:
            shape = (int(np.ceil(base[:, 1].max())) + 1, int(np.ceil(base[:, 0].max())) + 1)
        h, w = int(shape[0]), int(shape[1])
        if h <= 0 or w <= 0:
            raise ValueError(f"shape must be positive, got {shape}")
        self.shape = (h, w)
        self._verts = verts = base[self.triangles]
        self._coef = coef = _bary_coeffs(verts)
        tri, row, col0, cnt = _spans(verts, np.ones(len(verts), bool), h, w)
        run = np.repeat(np.arange(len(cnt)), cnt)
        ctri, cy, cx = tri[run], row[run], col0[run] + _offsets(cnt)
        lam = np.einsum("nkc,nc->nk", coef[ctri], np.stack([cx, cy, np.ones_like(cx)], 1))
        flat = cy * w + cx
        if flat.size == 0:
            raise ValueError("the mesh covers no pixel centre of the base frame")
        order = np.lexsort((-lam.min(axis=1), flat))   # best-contained triangle first
        order = order[np.r_[True, np.diff(flat[order]) != 0]]
        flat, ptri, lam = flat[order], ctri[order], lam[order]
        n = flat.size
        self.mask = np.zeros((h, w), bool)
        self.mask.reshape(-1)[flat] = True
        self.pixels = np.stack([cx[order], cy[order]], axis=1).astype(np.float64)
        self.pixel_triangle = ptri
        self.bary = lam.astype(np.float32)
        self.vertex_index = self.triangles[ptri]
        # runs of consecutive pixels sharing a triangle: positions are linear along a run
        starts = np.flatnonzero(np.r_[True, (np.diff(flat) != 1) | (np.diff(ptri) != 0)])
        # per run (plus one padding run): vertex ids (3, r+1) and weights (2, 3, r+1) giving
        # the start position and the per-pixel step as combinations of the vertices
        self._run_vi = np.c_[self.triangles[ptri[starts]].T, np.zeros(3, np.intp)]
        self._run_w = np.concatenate([np.stack([lam[starts].T, coef[ptri[starts], :, 0].T]),
                                      np.zeros((2, 3, 1))], axis=2)
        self._layout = _layout(n)
        n_pad = self._layout[0] * self._layout[1]
        self._run_counts = np.diff(np.r_[starts, n, n_pad])  # last run: layout padding
        self._k = _offsets(self._run_counts).astype(np.float32)
        # nearest-mask-pixel extension used when rendering (no dark rim at the mesh border)
        dist, (iy, ix) = distance_transform_edt(~self.mask, return_indices=True)
        ring = (~self.mask) & (dist <= _RING)
        index = np.full(h * w, -1, np.intp)
        index[flat] = np.arange(n)
        self._ring_flat = np.flatnonzero(ring)
        self._ring_src = index[(iy * w + ix)[ring]]
        self._flat = flat
        self._base_z = base[:, 0] + 1j * base[:, 1]
        for a in (self.triangles, self.base_points, self.mask, self.pixels, self.bary,
                  self.pixel_triangle, self.vertex_index):
            a.flags.writeable = False

    @property
    def n_pixels(self) -> int:
        """Number of base-frame pixels inside the mesh (``n_pix``)."""
        return int(self.pixels.shape[0])

    def _check(self, points) -> np.ndarray:
        p = _as_points(points)
        if len(p) != len(self.base_points):
            raise ValueError(f"expected {len(self.base_points)} points, got {len(p)}")
        return p

    def _positions(self, p: np.ndarray) -> np.ndarray:
        z = (p[:, 0] + 1j * p[:, 1])[self._run_vi]          # (3, r+1) complex x + iy
        w = self._run_w
        sc = z[0] * w[:, 0]                                 # (2, r+1): start, step
        sc += z[1] * w[:, 1]
        sc += z[2] * w[:, 2]
        return _expand(sc[0], sc[1], self._run_counts, self._k)  # (n_pad, 2)

    def sample_positions(self, points) -> np.ndarray:
        """Where each base pixel lands in an image whose shape is ``points`` ((n_points, 2)
        float, x then y, pixels): (n_pix, 2) float32, x then y, equal to
        ``sum_k bary[:, k] * points[vertex_index[:, k]]`` (NaN where a vertex is NaN)."""
        return self._positions(self._check(points))[: self.n_pixels]

    def to_base(self, image, points, *, fill: float = 0.0) -> np.ndarray:
        """Sample ``image`` (shape ``points``) at the base pixels: shape-free appearance.

        Parameters
        ----------
        image : (H, W) or (H, W, C) uint8 / uint16 / float32 / float64 array.
        points : (n_points, 2) float, x then y, pixels of ``image``.
        fill : value (image units) for samples outside the image, blended bilinearly at the
            border; also used for pixels of triangles with a non-finite vertex.

        Returns
        -------
        (n_pix,) or (n_pix, C) float32 in row-major mask order. Bilinear (cv2.remap); for
        integer images OpenCV rounds the interpolated values to integers.
        """
        img = np.asarray(image)
        if img.ndim not in (2, 3):
            raise ValueError(f"image must be (H, W) or (H, W, C); got shape {img.shape}")
        ok = img.dtype in (np.uint8, np.uint16, np.float32, np.float64)
        img, p = np.ascontiguousarray(img if ok else img.astype(np.float32)), self._check(points)
        pos = self._positions(p)
        if not np.isfinite(p).all():
            pos[~np.isfinite(pos).all(axis=1)] = _OUTSIDE
        out = _remap(img, pos.reshape(*self._layout, 2), cv2.BORDER_CONSTANT, fill)
        out = out.reshape(pos.shape[0], -1)[: self.n_pixels]
        if img.ndim == 2:
            out = out[:, 0]
        return out.astype(np.float32, copy=False)

    def to_base_image(self, image, points, *, fill: float = 0.0) -> np.ndarray:
        """:meth:`to_base` laid out as the base frame: (h, w[, C]) float32, 0 outside ``mask``."""
        v = self.to_base(image, points, fill=fill)
        out = np.zeros(self.shape + v.shape[1:], np.float32)
        _put_rows(out.reshape(self.shape[0] * self.shape[1], -1), self._flat, v.reshape(len(v), -1))
        return out

    def _base_frame(self, values) -> np.ndarray:
        v = np.asarray(values, dtype=np.float32)
        if v.shape[:2] == self.shape and v.ndim in (2, 3):
            v = np.ascontiguousarray(v).reshape(-1, *v.shape[2:]).take(self._flat, axis=0)
        elif v.ndim not in (1, 2) or v.shape[0] != self.n_pixels:
            raise ValueError(f"values must be (n_pix={self.n_pixels}[, C]) or "
                             f"{self.shape}[+(C,)]; got shape {v.shape}")
        img = np.zeros(self.shape + v.shape[1:], np.float32)
        flat_img, v2 = img.reshape(self.shape[0] * self.shape[1], -1), v.reshape(len(v), -1)
        _put_rows(flat_img, self._flat, v2)
        _put_rows(flat_img, self._ring_flat, v2.take(self._ring_src, axis=0))
        return img

    def from_base(self, values, points, out_shape, *, background=None):
        """Render base-frame values into an image whose shape is ``points``.

        Parameters
        ----------
        values : (n_pix[, C]) as returned by :meth:`to_base`, or a (h, w[, C]) base-frame
            image (only its ``mask`` pixels are used).
        points : (n_points, 2) float, x then y, target pixels; may lie partly or wholly
            outside the output, triangles may be folded (overlaps: one of them wins).
        out_shape : (H, W) of the output image.
        background : None (zeros) or an array broadcastable to (H, W[, C]); it is copied.

        Returns
        -------
        image : (H, W[, C]) float32, bilinear base values inside the target mesh.
        mask : (H, W) bool, pixel centres inside the (closed) target mesh.
        If any point is non-finite, the background and an all-False mask are returned.
        """
        H, W = int(out_shape[0]), int(out_shape[1])
        base_img = self._base_frame(values)
        chan = base_img.shape[2:]
        if background is None:
            out = np.zeros((H, W) + chan, np.float32)
        else:
            out = np.array(np.broadcast_to(np.asarray(background, np.float32), (H, W) + chan))
        mask = np.zeros((H, W), bool)
        p = self._check(points)
        if not np.isfinite(p).all() or H <= 0 or W <= 0:
            return out, mask
        verts = p[self.triangles]
        coef = _bary_coeffs(verts)                              # target -> barycentric
        bz = self._base_z[self.triangles][:, :, None]           # (t, 3, 1) complex base
        abc = (coef * bz).sum(axis=1)                           # (t, 3): base = a x + b y + c
        tri, row, col0, cnt = _spans(verts, np.isfinite(coef).all(axis=(1, 2)), H, W)
        n = int(cnt.sum())
        if n == 0:
            return out, mask
        rows, cols = _layout(n)
        counts = np.r_[cnt, rows * cols - n]
        k = _offsets(counts)
        a = abc[tri]
        s = np.r_[a[:, 0] * col0 + a[:, 1] * row + a[:, 2], 0]
        maps = _expand(s, np.r_[a[:, 0], 0], counts, k.astype(np.float32))
        vals = _remap(base_img, maps.reshape(rows, cols, 2), cv2.BORDER_REPLICATE)
        flat = np.repeat(row * W + col0, cnt) + k[:n]
        _put_rows(out.reshape(H * W, -1), flat, vals.reshape(rows * cols, -1)[:n])
        mask.reshape(-1)[flat] = True
        return out, mask

    def warp_points(self, points_in_base, points) -> np.ndarray:
        """Map ``points_in_base`` ((m, 2) float, x then y, base-frame pixels) through the
        piecewise affine base -> ``points`` ((n_points, 2), target pixels): (m, 2) float64.

        Points outside the base mesh use the nearest triangle's affine (extrapolation; never
        raises); non-finite inputs give NaN.
        """
        p = self._check(points)
        lam, t = _locate(_as_points(points_in_base, "points_in_base"), self._coef, self._verts)
        return np.einsum("mk,mkd->md", lam, p[self.triangles[t]])
