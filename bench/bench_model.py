"""Model benchmarks: training shape + appearance on 1,000 frames, rendering at 256x256.

Baselines measured in the same run: PCA by a full economy SVD (numpy) on the same data, and
rendering through scikit-image's PiecewiseAffineTransform.
"""
from __future__ import annotations

import time

import numpy as np

from bench._harness import report, time_call
from core.model import PCA, FaceModel
from core.sample import astronaut_face, perturbed_set
from core.shape import Similarity


def main() -> None:
    image, shape, scheme = astronaut_face()
    images, shapes = perturbed_set(image, shape, n=1000, seed=0)
    runs = []
    for _ in range(3):
        t0 = time.perf_counter()
        model = FaceModel.train(images, shapes, scheme=scheme, resolution=150.0)
        runs.append(time.perf_counter() - t0)
    samples = np.stack([model.appearance.sample(im, s) for im, s in zip(images[:1000], shapes)])
    t0 = time.perf_counter()
    np.linalg.svd(samples - samples.mean(0), full_matrices=False)
    svd = time.perf_counter() - t0
    pca_t = time_call(lambda: PCA.fit(samples, 0.95), runs=3, warmup=0)
    common = {"frames": len(images), "n_points": int(shape.shape[0]),
              "n_pixels": model.appearance.n_pixels, "shape_modes": model.shape.n_modes,
              "appearance_modes": model.appearance.n_modes}
    report("train_shape_appearance_1000", runs, unit="s", goal=5.0, **common)
    report("appearance_pca_gram", pca_t, unit="s", baseline_numpy_svd_s=round(svd, 3),
           speedup_vs_svd=round(svd / float(np.median(pca_t)), 2), **common)

    # Render an instance at 256 x 256: the face scaled to fill most of the frame. The paper
    # needs 15-30 appearance modes for 95% of the variance; this synthetic set needs more, so
    # report both the paper-sized model (30 modes) and the full one.
    small = FaceModel.train(images[:300], shapes[:300], scheme=scheme, resolution=150.0,
                            max_appearance_modes=30)
    for label, m in (("render_instance_256", small), ("render_instance_256_all_modes", model)):
        ref = m.reference_points
        size = max(np.ptp(ref[:, 0]), np.ptp(ref[:, 1]))
        centre = m.shape.mean_shape.mean(0)
        pose = Similarity(m.reference.scale * 200 / size, 0.05, 128 - centre[0], 128 - centre[1])
        rng = np.random.default_rng(1)
        p = rng.normal(size=m.shape.n_modes) * m.shape.pca.sd
        q = rng.normal(size=m.appearance.n_modes) * m.appearance.pca.sd
        bg = np.zeros((256, 256, 3), np.uint8)
        t = time_call(lambda: m.render(pose, p, q, background=bg), runs=200, warmup=5)
        report(label, t, unit="ms", goal=1.0, n_pixels=m.appearance.n_pixels,
               shape_modes=m.shape.n_modes, appearance_modes=m.appearance.n_modes)


if __name__ == "__main__":
    main()
