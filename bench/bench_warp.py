"""Benchmark core.model.warp: sampling into the base frame and rendering from it.

Run from the repository root: ``python -m bench.bench_warp``. Prints JSON lines:

* ``warp_to_base_rgb``: ``PiecewiseAffineWarp.to_base`` of a 512x512 uint8 RGB image onto a
  68-point face mesh whose base frame has ~20,000 pixels (goal <= 0.3 ms);
* ``render_256``: ``from_base`` of those values into a 256x256 float32 RGB output (goal <= 1 ms);
* ``*_skimage``: the same jobs with ``skimage.transform.PiecewiseAffineTransform.from_estimate``
  + ``skimage.transform.warp`` (order 1), timed in the same run; the fast figures carry
  ``speedup_vs_skimage`` = skimage median / our median.
"""
from __future__ import annotations

import numpy as np

from bench._harness import report, time_call
from core.model import PiecewiseAffineWarp


def face_shape() -> np.ndarray:
    """A 68-point face-like shape (iBUG-style layout) in unit coordinates, (68, 2) x, y."""
    def arc(n, cx, cy, a, b, t0, t1):
        t = np.linspace(t0, t1, n)
        return np.stack([cx + a * np.cos(t), cy + b * np.sin(t)], axis=1)

    def ring(n, cx, cy, a, b):
        return arc(n, cx, cy, a, b, np.pi, 3 * np.pi - 2 * np.pi / n)

    jaw = arc(17, 0.0, 0.0, 1.0, 1.2, np.pi, 0.0)
    brows = np.vstack([arc(5, -0.45, -0.35, 0.35, 0.12, np.pi, 2 * np.pi),
                       arc(5, 0.45, -0.35, 0.35, 0.12, np.pi, 2 * np.pi)])
    bridge = np.stack([np.zeros(4), np.linspace(-0.2, 0.25, 4)], axis=1)
    nostrils = np.stack([np.linspace(-0.2, 0.2, 5), 0.35 + 0.03 * np.abs(np.arange(-2, 3))], 1)
    eyes = np.vstack([ring(6, -0.42, -0.12, 0.17, 0.07), ring(6, 0.42, -0.12, 0.17, 0.07)])
    mouth = np.vstack([ring(12, 0.0, 0.72, 0.38, 0.15), ring(8, 0.0, 0.72, 0.25, 0.06)])
    pts = np.vstack([jaw, brows, bridge, nostrils, eyes, mouth])
    assert pts.shape == (68, 2)
    return pts


def similarity(pts, scale, angle_deg, tx, ty):
    c, s = np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))
    return pts @ (scale * np.array([[c, s], [-s, c]])) + [tx, ty]


def main() -> None:
    from skimage.transform import PiecewiseAffineTransform
    from skimage.transform import warp as sk_warp

    rng = np.random.default_rng(0)
    unit = face_shape()
    scale = 80.0
    for _ in range(3):  # scale the base shape so that the mask has ~20,000 pixels
        base = (unit - unit.min(axis=0)) * scale + 2.0
        w = PiecewiseAffineWarp(base, None)
        scale *= np.sqrt(20000 / w.n_pixels)
    info = dict(n_pixels=w.n_pixels, n_points=len(base), n_triangles=len(w.triangles))
    centred = base - base.mean(axis=0)

    # --- image -> base frame -------------------------------------------------------------
    image = rng.integers(0, 256, (512, 512, 3), dtype=np.uint8)
    target = similarity(centred, 1.3, 10.0, 256, 250) + rng.normal(0, 1.5, base.shape)
    ours = time_call(lambda: w.to_base(image, target), runs=500, warmup=20, inner=5)

    def sk_to_base():
        tform = PiecewiseAffineTransform.from_estimate(base, target)   # base -> image
        return sk_warp(image, tform, output_shape=w.shape, order=1, preserve_range=True)
    sk = time_call(sk_to_base, runs=5, warmup=1)
    report("warp_to_base_rgb_skimage", sk, **info)
    report("warp_to_base_rgb", ours, speedup_vs_skimage=round(np.median(sk) / np.median(ours), 1),
           goal_ms=0.3, image="512x512x3 uint8", **info)

    # --- base frame -> 256x256 render ------------------------------------------------------
    values = w.to_base(image, target)
    fit = 220.0 / np.ptp(centred, axis=0).max()
    target256 = similarity(centred, fit, -6.0, 128, 130) + rng.normal(0, 1.0, base.shape)
    img, mask = w.from_base(values, target256, (256, 256))
    ours = time_call(lambda: w.from_base(values, target256, (256, 256)), runs=300, warmup=10,
                     inner=3)
    base_img = w.to_base_image(image, target)

    def sk_render():
        tform = PiecewiseAffineTransform.from_estimate(target256, base)  # output -> base
        return sk_warp(base_img, tform, output_shape=(256, 256), order=1, preserve_range=True)
    sk = time_call(sk_render, runs=5, warmup=1)
    extra = dict(info, n_rendered=int(mask.sum()), output="256x256x3 float32")
    report("render_256_skimage", sk, **extra)
    report("render_256", ours, speedup_vs_skimage=round(np.median(sk) / np.median(ours), 1),
           goal_ms=1.0, **extra)


if __name__ == "__main__":
    main()
