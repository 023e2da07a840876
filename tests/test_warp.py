"""Tests for core.model.warp (piecewise-affine warps)."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import Delaunay
from skimage.transform import PiecewiseAffineTransform
from skimage.transform import warp as sk_warp

from core.model import (DegenerateMeshError, PiecewiseAffineWarp, triangle_areas, triangulate,
                        warp_points)


# ----------------------------------------------------------------------------- helpers
def make_shape(seed: int = 2) -> np.ndarray:
    """36 points: a centre and three jittered elliptical rings; x in ~[5, 142], y in ~[5, 116]."""
    rng = np.random.default_rng(seed)
    pts = [np.zeros((1, 2))]
    for n, r, phase in ((8, 22, 0.2), (12, 44, 0.0), (15, 64, 0.1)):
        a = phase + np.arange(n) * 2 * np.pi / n + rng.uniform(-0.08, 0.08, n)
        rr = r * (1 + rng.uniform(-0.06, 0.06, n))
        pts.append(np.stack([1.05 * rr * np.cos(a), 0.9 * rr * np.sin(a)], axis=1))
    p = np.vstack(pts)
    return p - p.min(axis=0) + 5


def similarity(pts, scale, angle, tx, ty):
    c, s = np.cos(angle), np.sin(angle)
    return pts @ (scale * np.array([[c, s], [-s, c]])) + [tx, ty]


def perturbed_target(base, seed=1, noise=2.0):
    """Similarity of ``base`` (~[25, 195] x [30, 170]) plus Gaussian noise (px)."""
    rng = np.random.default_rng(seed)
    return similarity(base - base.mean(0), 1.15, 0.12, 110, 100) + rng.normal(0, noise, base.shape)


def tri_set(tris):
    return {tuple(sorted(t)) for t in np.asarray(tris).tolist()}


def edge_distance(points, px):
    """Distance (px) from each query pixel to the nearest edge of its Delaunay triangle of
    ``points`` (the triangulation skimage uses); -inf outside the mesh."""
    d = Delaunay(points)
    s = d.find_simplex(px)
    T = d.transform[np.maximum(s, 0)]
    b = np.einsum("nij,nj->ni", T[:, :2], px - T[:, 2])
    lam = np.c_[b, 1 - b.sum(1)]
    v = points[d.simplices[np.maximum(s, 0)]]
    e1, e2 = v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]
    twice_area = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    opp = np.stack([np.linalg.norm(v[:, (i + 1) % 3] - v[:, (i + 2) % 3], axis=1)
                    for i in range(3)], axis=1)
    dist = (lam * twice_area[:, None] / opp).min(axis=1)
    return np.where(s >= 0, dist, -np.inf)


def same_triangle(points, tris, px):
    """True where the Delaunay triangle of ``points`` containing a pixel is one of ``tris``."""
    n = len(points)
    d = Delaunay(points)
    s = d.find_simplex(px)

    def key(t):
        t = np.sort(np.asarray(t), axis=1)
        return (t[:, 0] * n + t[:, 1]) * n + t[:, 2]
    return (s >= 0) & np.isin(key(d.simplices[np.maximum(s, 0)]), key(tris))


def smooth_image(h, w, channels=None):
    y, x = np.mgrid[0:h, 0:w].astype(np.float64)
    img = 120 + 60 * np.sin(x / 9.0) * np.cos(y / 7.0) + 0.3 * x - 0.2 * y
    if channels:
        img = np.stack([img + 10 * c for c in range(channels)], axis=2)
    return img.astype(np.float32)


@pytest.fixture(scope="module")
def base():
    return make_shape()


@pytest.fixture(scope="module")
def warp(base):
    return PiecewiseAffineWarp(base, None)


# ----------------------------------------------------------------------------- structure
def test_square_rasterisation_exact():
    pts = np.array([[2, 2], [12, 2], [12, 12], [2, 12]], float)
    w = PiecewiseAffineWarp(pts, [[0, 1, 2], [0, 2, 3]], shape=(20, 20))
    assert w.n_pixels == 121  # closed square: every centre on an edge is covered exactly once
    assert w.mask.sum() == 121 and w.mask[2:13, 2:13].all()
    flat = w.pixels[:, 1] * 20 + w.pixels[:, 0]
    assert np.all(np.diff(flat) > 0)  # row-major, no duplicates
    assert w.bary.dtype == np.float32 and w.bary.min() >= -1e-6
    np.testing.assert_allclose(w.bary.sum(1), 1, atol=1e-6)
    recon = np.einsum("nk,nkd->nd", w.bary.astype(float), pts[w.vertex_index])
    np.testing.assert_allclose(recon, w.pixels, atol=1e-4)
    np.testing.assert_array_equal(w.vertex_index, w.triangles[w.pixel_triangle])


def test_orientation_and_default_shape(base, warp):
    assert np.all(triangle_areas(base, warp.triangles) > 0)
    clockwise = triangulate(base)[:, [0, 2, 1]]
    assert np.all(triangle_areas(base, triangulate(base, clockwise)) > 0)
    assert warp.shape == (int(np.ceil(base[:, 1].max())) + 1, int(np.ceil(base[:, 0].max())) + 1)
    assert tri_set(warp.triangles) == tri_set(Delaunay(base).simplices)


# ----------------------------------------------------------------------------- identity
def test_identity(base, warp):
    h, w = warp.shape
    np.testing.assert_allclose(warp.sample_positions(base), warp.pixels, atol=1e-4)
    rng = np.random.default_rng(3)
    img = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    v = warp.to_base(img, base)
    assert v.dtype == np.float32 and v.shape == (warp.n_pixels, 3)
    np.testing.assert_array_equal(v, img[warp.mask])
    out, m = warp.from_base(v, base, (h, w))
    np.testing.assert_array_equal(m, warp.mask)
    np.testing.assert_allclose(out[m], img[m], atol=1e-3)
    assert np.all(out[~m] == 0)
    grey = img[..., 0].astype(np.float64)
    np.testing.assert_array_equal(warp.to_base(grey, base), grey[warp.mask])
    assert warp.to_base(img[..., :1], base).shape == (warp.n_pixels, 1)
    full = warp.to_base_image(img, base)
    np.testing.assert_array_equal(full[warp.mask], img[warp.mask])
    assert full.shape == (h, w, 3) and np.all(full[~warp.mask] == 0)
    out2, m2 = warp.from_base(full, base, (h, w))  # base-frame image input
    np.testing.assert_array_equal(out2, out)


# ----------------------------------------------------------------------------- vs skimage
def test_sample_positions_match_skimage(base, warp):
    target = perturbed_target(base)
    tform = PiecewiseAffineTransform.from_estimate(base, target)
    assert tform
    interior = edge_distance(base, warp.pixels) >= 1.0
    assert interior.mean() > 0.6
    ref = tform(warp.pixels)
    err = np.abs(warp.sample_positions(target) - ref)[interior]
    assert err.max() < 0.5
    assert err.max() < 1e-3  # both are exact piecewise affines of the same mesh


def test_from_base_matches_skimage_warp(base, warp):
    target = perturbed_target(base)
    H, W = 230, 240
    base_img = smooth_image(*warp.shape)
    out, m = warp.from_base(base_img[warp.mask], target, (H, W))
    tform = PiecewiseAffineTransform.from_estimate(target, base)  # output -> base
    ref = sk_warp(base_img.astype(np.float64), tform, output_shape=(H, W), order=1,
                  preserve_range=True)
    y, x = np.mgrid[0:H, 0:W]
    px = np.stack([x.ravel(), y.ravel()], 1).astype(float)
    # skimage triangulates the target itself: compare where its triangle is one of ours;
    # >= 2 px from edges so that no bilinear tap falls outside the base mesh (where we
    # extend by the nearest mesh pixel and skimage reads the rest of base_img)
    interior = ((edge_distance(target, px) >= 2.0)
                & same_triangle(target, warp.triangles, px)).reshape(H, W)
    assert interior.sum() > 0.4 * m.sum() and np.all(m[interior])
    err = np.abs(out - ref)[interior]
    assert err.max() < 0.5, err.max()


# ----------------------------------------------------------------------------- degenerate
def test_degenerate_collinear():
    with pytest.raises(DegenerateMeshError):
        triangulate(np.array([[0, 0], [1, 1], [2, 2], [3, 3]], float))
    pts = np.array([[0, 0], [10, 0], [20, 0], [10, 10]], float)
    with pytest.raises(DegenerateMeshError, match="#0") as info:
        triangulate(pts, [[0, 1, 2], [0, 2, 3]])
    assert info.value.triangles == [0] and info.value.areas == [0.0]
    with pytest.raises(DegenerateMeshError, match="#0"):
        PiecewiseAffineWarp(pts, [[0, 1, 2], [0, 2, 3]])


def test_degenerate_duplicated_and_nan():
    pts = np.array([[0, 0], [10, 0], [10, 10], [10, 0], [0, 10]], float)
    with pytest.raises(DegenerateMeshError, match="#1") as info:
        triangulate(pts, [[0, 1, 2], [1, 3, 2], [0, 2, 4]])
    assert info.value.triangles == [1]
    with pytest.raises(DegenerateMeshError, match="3"):
        triangulate(pts)  # Delaunay leaves the duplicate out
    bad = pts.copy()
    bad[2] = np.nan
    with pytest.raises(DegenerateMeshError):
        triangulate(bad)
    with pytest.raises(DegenerateMeshError, match="#0"):
        triangulate(bad, [[0, 1, 2], [0, 3, 4]])
    with pytest.raises(ValueError):
        triangulate(pts, [[0, 1, 5]])


def test_near_degenerate_relative_tolerance():
    pts = np.array([[0, 0], [100, 0], [100, 100], [0, 100], [50, 50.02]], float)
    tris = [[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4], [0, 4, 2]]
    with pytest.raises(DegenerateMeshError, match="#4"):  # 0, 4, 2 nearly collinear
        triangulate(pts, tris)
    assert len(triangulate(pts, tris[:4])) == 4


def test_hull_sliver_dropped():
    # (50, 0.01) sits just inside the hull edge (0,0)-(100,0): Delaunay makes a sliver there
    pts = np.array([[0, 0], [100, 0], [100, 100], [0, 100], [50, 0.01], [40, 60], [70, 40]])
    assert np.abs(triangle_areas(pts, Delaunay(pts).simplices)).min() < 1.0
    tri = triangulate(pts)
    area = triangle_areas(pts, tri)
    assert area.min() > 1e-3 * np.median(area)
    assert set(np.unique(tri)) == set(range(len(pts)))
    assert tri_set(tri) < tri_set(Delaunay(pts).simplices)


# ----------------------------------------------------------------------------- outside
def test_warp_points_extrapolates(base, warp):
    A = np.array([[1.1, 0.2], [-0.15, 0.9]])
    target = base @ A.T + [7.0, -3.0]
    q = np.array([[-50.0, -50.0], [500.0, 20.0], [60.0, 60.0], [70.0, 1e4]])
    expect = q @ A.T + [7.0, -3.0]
    np.testing.assert_allclose(warp.warp_points(q, target), expect, atol=1e-6)
    np.testing.assert_allclose(warp_points(base, target, warp.triangles, q), expect, atol=1e-6)
    tgt = perturbed_target(base)
    sub = warp.pixels[::37]
    np.testing.assert_allclose(warp.warp_points(sub, tgt), warp.sample_positions(tgt)[::37],
                               atol=1e-3)
    # just outside a hull edge: the affine of the triangle owning that edge
    i, j = Delaunay(base).convex_hull[0]
    t = next(k for k, tr in enumerate(warp.triangles) if {i, j} <= set(tr.tolist()))
    mid = (base[i] + base[j]) / 2
    normal = np.array([base[j, 1] - base[i, 1], base[i, 0] - base[j, 0]])
    normal *= np.sign(normal @ (mid - base.mean(0))) / np.linalg.norm(normal)
    p = mid + 3.0 * normal
    v = base[warp.triangles[t]]
    lam = np.linalg.solve(np.vstack([v.T, np.ones(3)]), [p[0], p[1], 1.0])
    np.testing.assert_allclose(warp.warp_points(p[None], tgt)[0], lam @ tgt[warp.triangles[t]],
                               atol=1e-6)
    assert np.isnan(warp.warp_points(np.array([[np.nan, 1.0]]), tgt)).all()


def test_render_partly_outside_matches_big_canvas(base, warp):
    vals = smooth_image(*warp.shape, channels=3)[warp.mask]
    target = perturbed_target(base) + [-60.0, 40.0]       # crosses left and bottom borders
    H, W, pad = 120, 150, 100
    out, m = warp.from_base(vals, target, (H, W))
    big, bm = warp.from_base(vals, target + pad, (H + 2 * pad, W + 2 * pad))
    assert m.shape == (H, W) and out.shape == (H, W, 3)
    assert 0 < m.sum() < bm.sum()
    np.testing.assert_array_equal(m, bm[pad:pad + H, pad:pad + W])
    np.testing.assert_allclose(out, big[pad:pad + H, pad:pad + W], atol=1e-4)
    # wholly outside / NaN: background untouched, empty mask
    bg = np.full((H, W, 3), 7.0)
    for pts in (target + 1e4, np.where(np.arange(len(base))[:, None] == 3, np.nan, target)):
        o, mm = warp.from_base(vals, pts, (H, W), background=bg)
        assert not mm.any() and np.all(o == 7.0) and o.dtype == np.float32
    # background shows outside the mask only
    o, mm = warp.from_base(vals, target, (H, W), background=bg)
    assert np.all(o[~mm] == 7.0)
    np.testing.assert_allclose(o[mm], out[mm])


def test_folded_and_huge_points_do_not_raise(base, warp):
    vals = np.ones(warp.n_pixels, np.float32)
    tgt = perturbed_target(base)
    folded = tgt.copy()
    folded[14] = folded[14] + [60.0, 45.0]   # an interior vertex pulled across neighbours
    assert (triangle_areas(folded, warp.triangles) < 0).any()
    out, m = warp.from_base(vals, folded, (240, 240))
    assert m.any() and np.all(out[m] == 1.0)
    huge = tgt.copy()
    huge[0] = [1e12, -1e12]
    out, m = warp.from_base(vals, huge, (240, 240))
    assert out.shape == (240, 240) and m.any()
    assert np.isfinite(warp.to_base(np.zeros((240, 240), np.uint8), huge)).all()


def test_to_base_fill_and_nan(base, warp):
    img = np.full((100, 100, 3), 50, np.uint8)
    tgt = perturbed_target(base)                   # extends beyond the 100 x 100 image
    v = warp.to_base(img, tgt, fill=200)
    pos = warp.sample_positions(tgt)
    far = (pos[:, 0] > 101) | (pos[:, 1] > 101)
    near = (pos >= 1).all(1) & (pos <= 98).all(1)
    assert far.any() and near.any()
    assert np.all(v[far] == 200) and np.all(v[near] == 50)
    nan_pts = tgt.copy()
    nan_pts[14] = np.nan
    v = warp.to_base(np.full((300, 300), 50.0), nan_pts, fill=-7.0)
    hit = (warp.vertex_index == 14).any(1)
    assert hit.any() and np.all(v[hit] == -7.0) and np.all(v[~hit] == 50.0)


# ----------------------------------------------------------------------------- round trip
def test_round_trip(base, warp):
    base_img = smooth_image(*warp.shape)
    values = base_img[warp.mask]
    target = perturbed_target(base, noise=1.5)
    rendered, m = warp.from_base(values, target, (240, 240))
    back = warp.to_base(rendered, target)
    interior = edge_distance(base, warp.pixels) >= 2.0
    err = np.abs(back - values)[interior]
    # two bilinear interpolations of a curved image (|f''| <= ~1.2 grey/px^2)
    assert err.max() < 1.0 and err.mean() < 0.25, (err.max(), err.mean())


# ----------------------------------------------------------------------------- property
@settings(max_examples=60, deadline=None)
@given(scale=st.floats(0.3, 3.0), angle=st.floats(-np.pi, np.pi),
       tx=st.floats(-200, 200), ty=st.floats(-200, 200))
def test_similarity_is_exact(warp, base, scale, angle, tx, ty):
    target = similarity(base, scale, angle, tx, ty)
    np.testing.assert_allclose(warp.sample_positions(target),
                               similarity(warp.pixels, scale, angle, tx, ty), atol=1e-3)
    q = np.array([[-40.0, 10.0], [70.0, 60.0], [300.0, 300.0]])
    np.testing.assert_allclose(warp.warp_points(q, target), similarity(q, scale, angle, tx, ty),
                               atol=1e-6)
