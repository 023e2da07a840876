"""Example data shipped with the repository, for tests, benchmarks and first use.

* :func:`astronaut_face` -- ``skimage.data.astronaut()`` (public domain) with its hand-placed
  iBUG-68 annotation, ``sample_data/astronaut/astronaut.pts``.
* :func:`perturbed_set` -- a training set made from one annotated photo by moving the
  articulators (:func:`core.sample.controls_to_shape`: jaw, spread, rounding, closure) and the
  head (small similarity), warping the photo piecewise-affinely to each new shape. Real pixels,
  known landmarks.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from core.model.warp import PiecewiseAffineWarp, triangulate
from core.sample.talker import controls_to_shape
from core.shape.align import Similarity
from core.shape.formats import read_pts
from core.shape.landmarks import Scheme, ibug68

__all__ = ["REPO_ROOT", "ASTRONAUT_PTS", "astronaut_face", "perturbed_set"]

REPO_ROOT = Path(__file__).resolve().parents[2]
ASTRONAUT_PTS = REPO_ROOT / "sample_data" / "astronaut" / "astronaut.pts"


def astronaut_face() -> tuple[np.ndarray, np.ndarray, Scheme]:
    """(image (512, 512, 3) uint8 RGB, landmarks (68, 2) float pixels, the ibug68 scheme)."""
    from skimage import data

    return data.astronaut(), read_pts(ASTRONAUT_PTS), ibug68()


def perturbed_set(image: np.ndarray, shape: np.ndarray, n: int, seed: int = 0,
                  head_motion: float = 1.0, noise_px: float = 0.3
                  ) -> tuple[list[np.ndarray], np.ndarray]:
    """``n`` images of the annotated face with new mouth shapes and small head motion.

    Returns (images: list of (H, W, 3) uint8, shapes: (n, 68, 2) float pixels). The photo is
    warped piecewise-affinely from ``shape`` to each new shape (outside the face mesh the
    photo is kept), so pixels and landmarks agree exactly apart from ``noise_px`` of landmark
    jitter and interpolation.
    """
    rng = np.random.default_rng(seed)
    image = np.ascontiguousarray(image)
    tris = triangulate(shape)
    warp = PiecewiseAffineWarp(shape, tris, image.shape[:2])
    base = image.astype(np.float32)
    centre = shape.mean(axis=0)
    images, shapes = [], []
    for _ in range(n):
        controls = [rng.uniform(0.0, 0.6), rng.uniform(-0.3, 0.5), rng.uniform(0.0, 0.6),
                    rng.uniform(0.0, 1.0), 0.0, 0.0]
        new = controls_to_shape(shape, np.array(controls))
        head = Similarity(1.0 + head_motion * rng.uniform(-0.03, 0.03),
                          head_motion * rng.uniform(-0.04, 0.04), 0.0, 0.0)
        new = head.apply(new - centre) + centre + head_motion * rng.uniform(-4, 4, size=2)
        out, _ = warp.from_base(base, new, image.shape[:2], background=base)
        images.append(np.clip(out + 0.5, 0, 255).astype(np.uint8))
        shapes.append(new + rng.normal(scale=noise_px, size=new.shape))
    return images, np.stack(shapes)
