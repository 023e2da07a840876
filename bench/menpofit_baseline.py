"""The baseline of ``bench.bench_fit``: menpofit's project-out inverse-compositional AAM on the
same data, run in its own virtual environment (``make bench`` creates ``.venv-menpofit``:
menpofit 0.7 needs scipy < 1.14 and numpy < 2, which the workbench does not pin).

Usage: ``.venv-menpofit/bin/python bench/menpofit_baseline.py DATA.npz DIAGONAL`` where
DATA.npz (written by ``bench.bench_fit``) holds ``train_images`` (n, H, W, 3) uint8,
``train_shapes`` / ``test_shapes`` / ``starts`` (n, 68, 2) x then y, ``test_images``,
``shape_modes``, ``appearance_modes``; DIAGONAL is the reference-frame diagonal in pixels,
chosen by the caller so that the model has about as many pixels as the workbench's. Prints one
JSON object: median / best ms per fit (3 passes over the test starts), mean iterations, mean
point error against the truth, pixels of the finest appearance model. Greyscale, two scales
(0.5, 1), no features (raw pixels), the same numbers of shape and appearance modes, at most 30
iterations per scale, menpofit's own stopping rule.
"""
import json
import sys
import time
import warnings

warnings.filterwarnings("ignore")

import menpo.image  # noqa: E402
import menpo.shape  # noqa: E402
import numpy as np  # noqa: E402
from menpo.feature import no_op  # noqa: E402
from menpofit.aam import HolisticAAM, LucasKanadeAAMFitter  # noqa: E402
from menpofit.aam.algorithm.lk import ProjectOutInverseCompositional  # noqa: E402


def _image(rgb, pts):
    grey = rgb.astype(np.float64) @ np.array([0.299, 0.587, 0.114]) / 255.0
    im = menpo.image.Image(grey[None])
    im.landmarks["PTS"] = menpo.shape.PointCloud(pts[:, ::-1])     # menpo: (y, x)
    return im


def main(path, diagonal):
    d = np.load(path)
    k, m = int(d["shape_modes"]), int(d["appearance_modes"])
    train = [_image(a, p) for a, p in zip(d["train_images"], d["train_shapes"])]
    t0 = time.perf_counter()
    aam = HolisticAAM(train, group="PTS", holistic_features=no_op, diagonal=float(diagonal),
                      scales=(0.5, 1.0), max_shape_components=k, max_appearance_components=m,
                      verbose=False)
    build = time.perf_counter() - t0
    fitter = LucasKanadeAAMFitter(aam, lk_algorithm_cls=ProjectOutInverseCompositional,
                                  n_shape=k, n_appearance=m)
    tests = [_image(a, p) for a, p in zip(d["test_images"], d["test_shapes"])]
    secs, iters, errs = [], [], []
    for rep in range(3):
        for im, s0, gt in zip(tests, d["starts"], d["test_shapes"]):
            t = time.perf_counter()
            r = fitter.fit_from_shape(im, menpo.shape.PointCloud(s0[:, ::-1]), max_iters=30)
            secs.append(time.perf_counter() - t)
            if rep == 0:
                errs.append(float(np.linalg.norm(r.final_shape.points[:, ::-1] - gt,
                                                 axis=1).mean()))
                iters.append(r.n_iters)
    med = float(np.median(secs))
    print(json.dumps({"median_ms": round(1e3 * med, 3), "best_ms": round(1e3 * min(secs), 3),
                      "mean_iters": round(float(np.mean(iters)), 2),
                      "ms_per_iter": round(1e3 * float(np.sum(secs)) / (3 * float(np.sum(iters))), 4),
                      "mean_point_error_px": round(float(np.mean(errs)), 4),
                      "success_rate": round(float(np.mean(np.array(errs) < 1.5)), 3),
                      "n_pixels": int(aam.appearance_models[-1].mean().n_true_pixels()),
                      "build_s": round(build, 2), "runs": len(secs)}))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
