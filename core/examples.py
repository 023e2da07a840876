"""Example data shipped with the repository, for tests, benchmarks and first use.

* :func:`astronaut_face` -- ``skimage.data.astronaut()`` (public domain) with its hand-placed
  iBUG-68 annotation, ``sample_data/astronaut/astronaut.pts``.
* :func:`perturbed_set` -- a training set made from one annotated photo by moving the
  articulators (jaw opening, lip spread, rounding) and the head (small similarity), warping the
  photo piecewise-affinely to each new shape. Real pixels, known landmarks.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .align import Similarity
from .formats import read_pts
from .landmarks import Scheme, ibug68
from .warp import PiecewiseAffineWarp, triangulate

__all__ = ["REPO_ROOT", "ASTRONAUT_PTS", "astronaut_face", "articulate", "perturbed_set"]

REPO_ROOT = Path(__file__).resolve().parents[1]
ASTRONAUT_PTS = REPO_ROOT / "sample_data" / "astronaut" / "astronaut.pts"


def astronaut_face() -> tuple[np.ndarray, np.ndarray, Scheme]:
    """(image (512, 512, 3) uint8 RGB, landmarks (68, 2) float pixels, the ibug68 scheme)."""
    from skimage import data

    return data.astronaut(), read_pts(ASTRONAUT_PTS), ibug68()


def articulate(shape: np.ndarray, jaw: float = 0.0, spread: float = 0.0, round_: float = 0.0,
               scheme: Scheme | None = None) -> np.ndarray:
    """Move the articulators of an iBUG-68 ``shape`` (68, 2) pixels.

    Parameters
    ----------
    jaw : jaw opening, as a fraction of the mouth width (0.3 is wide open); the lower lip and
        chin drop, the upper lip lifts a little.
    spread : lip spread (positive) or narrowing, fraction of the mouth width per corner.
    round_ : lip rounding, pulls the lips towards the mouth centre (0..1).
    """
    s = np.asarray(shape, dtype=float).copy()
    scheme = scheme or ibug68()
    g = scheme.groups
    outer, inner, jaw_idx = np.array(g["outer_lip"]), np.array(g["inner_lip"]), np.array(g["jaw"])
    width = np.linalg.norm(s[54] - s[48])
    centre = s[list(outer)].mean(axis=0)
    drop = jaw * width
    # jaw points fall off towards the ears
    w_jaw = np.clip(1.0 - np.abs(np.arange(17) - 8) / 8.0, 0, 1) ** 1.5
    s[jaw_idx, 1] += drop * w_jaw
    lower = [55, 56, 57, 58, 59, 65, 66, 67]
    upper = [49, 50, 51, 52, 53, 61, 62, 63]
    s[lower, 1] += drop * np.array([0.55, 0.85, 1.0, 0.85, 0.55, 0.8, 0.9, 0.8])
    s[[48, 54, 60, 64], 1] += drop * 0.35
    s[upper, 1] -= drop * 0.12
    # spread: corners move out, neighbours follow
    for idx, sign in (([48, 60, 49, 59], -1), ([54, 64, 53, 55], 1)):
        s[idx, 0] += sign * spread * width * np.array([1.0, 0.9, 0.5, 0.5])
    # rounding: lips contract towards the centre and protrude (outer lips thicken)
    mouth = np.concatenate([outer, inner])
    s[mouth] = centre + (s[mouth] - centre) * np.array([1 - 0.35 * round_, 1 + 0.1 * round_])
    return s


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
        new = articulate(shape, jaw=rng.uniform(0.0, 0.35), spread=rng.uniform(-0.06, 0.08),
                         round_=rng.uniform(0.0, 0.6))
        head = Similarity(1.0 + head_motion * rng.uniform(-0.03, 0.03),
                          head_motion * rng.uniform(-0.04, 0.04), 0.0, 0.0)
        new = head.apply(new - centre) + centre + head_motion * rng.uniform(-4, 4, size=2)
        out, _ = warp.from_base(base, new, image.shape[:2], background=base)
        images.append(np.clip(out + 0.5, 0, 255).astype(np.uint8))
        shapes.append(new + rng.normal(scale=noise_px, size=new.shape))
    return images, np.stack(shapes)
