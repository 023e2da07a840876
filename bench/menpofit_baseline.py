"""The baseline of ``bench.bench_fit`` and ``bench.bench_fit_real``: menpofit's Lucas-Kanade
(inverse-compositional) AAM fitters on the same data, run in their own virtual environment
(``make bench`` creates ``.venv-menpofit``: menpofit 0.7.1 needs scipy < 1.14 and numpy < 2,
which the workbench does not pin).

Usage: ``.venv-menpofit/bin/python bench/menpofit_baseline.py DATA.npz DIAGONAL [options]``
where DATA.npz holds ``train_images`` (n, H, W, 3) uint8, ``train_shapes`` (n, 68, 2),
``test_images`` (m, H, W, 3) uint8, ``test_shapes`` (m, 68, 2), ``starts`` (m, 68, 2) -- or
(s, m, 68, 2), s sets of starts named by ``start_kinds`` (s,) str -- all x then y, 0-based
pixels, and ``shape_modes``, ``appearance_modes``; DIAGONAL is the reference-frame diagonal in
pixels, chosen by the caller so that the model has about as many pixels as the workbench's.

The model: ``HolisticAAM`` of the training images in grey (BT.601 luma of RGB, [0, 1]), raw
pixels (``no_op`` features), two scales (0.5, 1), the given numbers of shape and appearance
components, built once; one ``LucasKanadeAAMFitter`` per algorithm on it.

Options:

* ``--algorithm A[,B...]``: ``project-out`` (``ProjectOutInverseCompositional``, the default),
  ``wiberg`` (``WibergInverseCompositional``, menpofit's default LK algorithm), ``simultaneous``
  (``SimultaneousInverseCompositional``), ``alternating`` (``AlternatingInverseCompositional``).
* ``--passes N``: timed passes over the starts (default 3); errors and iterations are taken
  from the first.
* ``--max-iters N``: iteration cap per scale (``max_iters=[N, N]``). Without it the cap is
  ``max_iters=30``, which menpofit splits evenly over the scales (15 per scale): the figure
  ``bench.bench_fit`` has always used.
* ``--eps E``: menpofit's stopping threshold (the norm over all points of the shape change in
  an iteration, pixels of the rescaled image; menpofit's default 1e-5).

Output, one JSON line. With one algorithm and one set of starts (``bench.bench_fit``):
median / best ms per fit, mean iterations, ms per iteration, mean point error against
``test_shapes``, success rate (< 1.5 px), pixels of the finest appearance model, build time.
Otherwise: ``{"runs": [...], "n_pixels", "build_s", "menpofit"}`` with one run per algorithm
and set of starts: ``algorithm``, ``start_kind``, ``median_ms``, ``best_ms``, ``mean_iters``,
``ms_per_iter``, ``n_iters`` (m,) and ``final_shapes`` (m, 68, 2) x then y (3 decimals), for the
caller to score.
"""
import argparse
import json
import time
import warnings

warnings.filterwarnings("ignore")

import menpo.image  # noqa: E402
import menpo.shape  # noqa: E402
import menpofit  # noqa: E402
import numpy as np  # noqa: E402
from menpo.feature import no_op  # noqa: E402
from menpofit.aam import HolisticAAM, LucasKanadeAAMFitter  # noqa: E402
from menpofit.aam.algorithm import lk  # noqa: E402

ALGORITHMS = {"project-out": lk.ProjectOutInverseCompositional,
              "wiberg": lk.WibergInverseCompositional,
              "simultaneous": lk.SimultaneousInverseCompositional,
              "alternating": lk.AlternatingInverseCompositional}


def _image(rgb, pts=None):
    grey = rgb.astype(np.float64) @ np.array([0.299, 0.587, 0.114]) / 255.0
    im = menpo.image.Image(grey[None])
    if pts is not None:
        im.landmarks["PTS"] = menpo.shape.PointCloud(pts[:, ::-1])     # menpo: (y, x)
    return im


def _fitter(aam, name, k, m, eps):
    f = LucasKanadeAAMFitter(aam, lk_algorithm_cls=ALGORITHMS[name], n_shape=k, n_appearance=m)
    if eps is not None:
        for alg in f.algorithms:
            alg.eps = float(eps)
    return f


def _run(fitter, tests, starts, passes, max_iters):
    """Per-fit seconds over ``passes`` passes, final shapes (x, y) and iterations of pass 1."""
    secs, finals, iters = [], [], []
    for rep in range(passes):
        for im, s0 in zip(tests, starts):
            t = time.perf_counter()
            r = fitter.fit_from_shape(im, menpo.shape.PointCloud(s0[:, ::-1]),
                                      max_iters=max_iters)
            secs.append(time.perf_counter() - t)
            if rep == 0:
                finals.append(r.final_shape.points[:, ::-1])
                iters.append(int(r.n_iters))
    return secs, np.asarray(finals), iters


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("data")
    ap.add_argument("diagonal", type=float)
    ap.add_argument("--algorithm", default="project-out")
    ap.add_argument("--passes", type=int, default=3)
    ap.add_argument("--max-iters", type=int)
    ap.add_argument("--eps", type=float)
    args = ap.parse_args(argv)
    names = [a.strip() for a in args.algorithm.split(",") if a.strip()]
    bad = [a for a in names if a not in ALGORITHMS]
    if bad or not names:
        ap.error(f"--algorithm: choose from {', '.join(ALGORITHMS)} (got {args.algorithm!r})")
    d = np.load(args.data, allow_pickle=False)
    k, m = int(d["shape_modes"]), int(d["appearance_modes"])
    max_iters = 30 if args.max_iters is None else [args.max_iters] * 2
    train = [_image(a, p) for a, p in zip(d["train_images"], d["train_shapes"])]
    t0 = time.perf_counter()
    aam = HolisticAAM(train, group="PTS", holistic_features=no_op, diagonal=args.diagonal,
                      scales=(0.5, 1.0), max_shape_components=k, max_appearance_components=m,
                      verbose=False)
    build = time.perf_counter() - t0
    n_pixels = int(aam.appearance_models[-1].mean().n_true_pixels())
    tests = [_image(a) for a in d["test_images"]]
    gts = d["test_shapes"]
    starts = d["starts"]
    kinds = [str(s) for s in d["start_kinds"]] if "start_kinds" in d.files else ["start"]
    if starts.ndim == 3:
        starts = starts[None]
    if len(names) == 1 and len(starts) == 1 and "start_kinds" not in d.files:
        secs, finals, iters = _run(_fitter(aam, names[0], k, m, args.eps), tests, starts[0],
                                   args.passes, max_iters)
        errs = np.linalg.norm(finals - gts, axis=2).mean(axis=1)
        med = float(np.median(secs))
        print(json.dumps({"median_ms": round(1e3 * med, 3), "best_ms": round(1e3 * min(secs), 3),
                          "mean_iters": round(float(np.mean(iters)), 2),
                          "ms_per_iter": round(1e3 * float(np.sum(secs))
                                               / (args.passes * float(np.sum(iters))), 4),
                          "mean_point_error_px": round(float(np.mean(errs)), 4),
                          "success_rate": round(float(np.mean(errs < 1.5)), 3),
                          "n_pixels": n_pixels, "build_s": round(build, 2), "runs": len(secs),
                          "algorithm": names[0]}))
        return
    runs = []
    for name in names:
        fitter = _fitter(aam, name, k, m, args.eps)
        for kind, s in zip(kinds, starts):
            secs, finals, iters = _run(fitter, tests, s, args.passes, max_iters)
            runs.append({"algorithm": name, "start_kind": kind,
                         "median_ms": round(1e3 * float(np.median(secs)), 3),
                         "best_ms": round(1e3 * min(secs), 3),
                         "mean_iters": round(float(np.mean(iters)), 2),
                         "ms_per_iter": round(1e3 * float(np.sum(secs))
                                              / (args.passes * max(1, sum(iters))), 4),
                         "timed_fits": len(secs), "n_iters": iters,
                         "final_shapes": np.round(finals, 3).tolist()})
    print(json.dumps({"runs": runs, "n_pixels": n_pixels, "build_s": round(build, 2),
                      "menpofit": menpofit.__version__,
                      "max_iters": max_iters, "eps": args.eps if args.eps is not None else 1e-5}))


if __name__ == "__main__":
    main()
