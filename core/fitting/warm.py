"""Compile the fitter's Numba kernels ahead of use: ``python -m core.fitting.warm``.

The kernels of :mod:`core.fitting.kernels` are compiled on their first call and cached on
disk (``core/fitting/__pycache__``, or ``$NUMBA_CACHE_DIR``). Compiling them all takes 10-20 s
on this 2-core machine, which a user must not wait for when they first press F in the
Annotate view or a tracking worker starts, so the set-up (``make run`` / ``make test``) runs
this once after installing. :func:`warm` fits a small synthetic model with every algorithm,
with and without fixed points, so every kernel is compiled for the argument types real fits
pass (uint8 RGB frames, float64 shapes, the warps' read-only arrays); later processes load
the cached machine code (~0.3 s).
"""
from __future__ import annotations

import sys
import time

import numpy as np

from core.fitting.fitter import ALGORITHMS, AAMFitter
from core.model import FaceModel
from core.shape import get_scheme
from core.shape.placement import load_template

__all__ = ["warm"]


def _training_set(n: int = 8, size: int = 96, seed: int = 0):
    """``n`` (size, size, 3) uint8 frames of a smooth random texture with the iBUG-68
    template placed in each, slightly moved: (images, shapes)."""
    import cv2

    rng = np.random.default_rng(seed)
    t = load_template("ibug68").points
    base = (t - t.min(axis=0)) / np.ptp(t, axis=0).max() * (0.6 * size) + 0.2 * size
    noise = rng.random((size // 4, size // 4, 3)).astype(np.float32)
    texture = cv2.resize(noise, (size, size), interpolation=cv2.INTER_CUBIC)
    images, shapes = [], []
    for _ in range(n):
        img = np.clip(texture * 200 + rng.normal(0, 4, texture.shape) + 20, 0, 255)
        images.append(img.astype(np.uint8))
        shapes.append(base + rng.normal(0, 0.8, base.shape))
    return images, shapes


def warm() -> float:
    """Compile (or load from the cache) every kernel; returns the seconds it took."""
    t0 = time.perf_counter()
    images, shapes = _training_set()
    model = FaceModel.train(images, shapes, scheme=get_scheme("ibug68"))
    fixed = (np.arange(len(shapes[0])) % 7 == 0, shapes[0])
    for algorithm in ALGORITHMS:
        f = AAMFitter(model, algorithm=algorithm, n_levels=2)
        r = f.fit(images[0], shapes[1])
        _ = r.q, r.errors[-1]
        f.fit(images[0], shapes[1], fixed=fixed)
    return time.perf_counter() - t0


if __name__ == "__main__":
    secs = warm()
    print(f"fitting kernels compiled or loaded in {secs:.1f} s", file=sys.stderr)
