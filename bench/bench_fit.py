"""Benchmark core.fitting.fitter: inverse-compositional AAM fitting speed and convergence.

Run from the repository root: ``python -m bench.bench_fit``. Prints JSON lines:

* ``fit_<algorithm>``: median ms per fit, ``fits_per_s``, ``ms_per_iter`` (whole-fit time over
  the iterations of all levels, so per-fit overheads included) and mean iterations
  for "project-out", "simultaneous" and "alternating" (2 levels, greyscale, eps 0.01 px, max
  30 iterations per level; ``fit_project-out_eps0.001`` the same with eps 0.001 px) on a 68-point model of ~9,500 grey reference pixels, from the
  test-style perturbed starts (5% of the face width translation, 5% scale, 5 degrees, 0.5 sd
  of shape noise) on held-out frames. Goal: >= 300 fits/s for project-out.
  ``mean_point_error_px``: mean landmark error against the truth after the fit.
* ``fit_<algorithm>_vs_today`` (issue #23): this checkout's fitter against today's
  (``core/fitting`` at :data:`bench._fit_baseline.BASELINE_COMMIT`) on the same jobs, timed
  interleaved fit by fit: both medians, ``ratio`` (today / new), both mean point errors.
* ``convergence_<algorithm>``: Matthews & Baker-style convergence rates: the percentage of
  trials whose final mean point error is < 1.5 px, against the point-to-point RMS distance of
  the starting shape from the truth (multiples 0.5, 1, 2, 3, 4, 5, 6 of 4% of the face
  width, ~3.6 px; the perturbation is a random similarity plus 1 sd of shape noise per mode,
  rescaled to that RMS). ``flagged_converged_pct`` is how often the fitter itself reported
  convergence.

* ``fit_baseline_menpofit``: menpofit 0.7's project-out inverse-compositional fitter on the
  same training and test images and the same starts, the same numbers of modes, two scales,
  greyscale, a reference frame of the same diagonal (~9,500 pixels), measured in the same run
  (:mod:`bench.menpofit_baseline`, in ``.venv-menpofit``, which ``make bench`` creates), with
  ``speedup`` = its median / the workbench's median.

Each figure carries the machine's 1-minute load average and the fastest fit (``best_ms``):
on a shared 2-core machine the medians move by 2x from run to run with the load.
"""
from __future__ import annotations

import json
import os
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from bench._harness import report, time_call
from core.fitting import AAMFitter
from core.model import FaceModel
from core.sample import astronaut_face, perturbed_set
from core.shape import Similarity

ALGOS = ("project-out", "simultaneous", "alternating")
VARIANTS = (("project-out", 1e-2), ("project-out", 1e-3), ("simultaneous", 1e-2),
            ("alternating", 1e-2))
MULTIPLES = (0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)


def _model(target_pixels: int = 9500):
    image, shape, scheme = astronaut_face()
    images, shapes = perturbed_set(image, shape, n=40, seed=3)
    res = float(np.ptp(shape[:, 0]))
    model = None
    for _ in range(3):          # reference resolution giving ~target_pixels pixels
        model = FaceModel.train(images, shapes, scheme=scheme, resolution=res)
        res *= np.sqrt(target_pixels / model.appearance.n_pixels)
    test_images, test_shapes = perturbed_set(image, shape, n=20, seed=99)
    _model.training = (images, shapes)
    return model, test_images, test_shapes, float(np.ptp(shape[:, 0]))


ROOT = Path(__file__).resolve().parents[1]
BASELINE_PYTHON = Path(os.environ.get("BENCH_MENPOFIT_PYTHON",
                                      ROOT / ".venv-menpofit" / "bin" / "python"))


def _menpofit_baseline(model, jobs, ours_ms: float, ours_err: float) -> dict:
    """Run bench/menpofit_baseline.py on the same data in menpofit's own venv."""
    if not BASELINE_PYTHON.exists():
        return {"name": "fit_baseline_menpofit",
                "skipped": f"{BASELINE_PYTHON} not found (make bench creates .venv-menpofit)"}
    images, shapes = _model.training
    diagonal = float(np.hypot(*np.ptp(model.reference.apply(model.shape.mean_shape), axis=0)))
    with tempfile.TemporaryDirectory(prefix="bench-menpofit-") as tmp:
        data = Path(tmp) / "data.npz"
        np.savez(data, train_images=np.stack(images), train_shapes=np.stack(shapes),
                 test_images=np.stack([j[0] for j in jobs]),
                 test_shapes=np.stack([j[2] for j in jobs]), starts=np.stack([j[1] for j in jobs]),
                 shape_modes=model.shape.n_modes, appearance_modes=model.appearance.n_modes)
        run = subprocess.run([str(BASELINE_PYTHON), str(ROOT / "bench" / "menpofit_baseline.py"),
                              str(data), f"{diagonal:.3f}"], capture_output=True, text=True,
                             timeout=1800)
    if run.returncode != 0:
        return {"name": "fit_baseline_menpofit", "skipped": run.stderr.strip()[-400:]}
    base = json.loads(run.stdout.strip().splitlines()[-1])
    return dict(name="fit_baseline_menpofit", unit="ms", median=base["median_ms"], **base,
                workbench_median_ms=round(ours_ms, 3), workbench_mean_point_error_px=ours_err,
                speedup=round(base["median_ms"] / ours_ms, 1),
                load_avg_1min=round(os.getloadavg()[0], 2))


def _test_start(model, gt, rng, width):
    pose, p = model.shape.project(gt)
    shp = model.landmarks(pose, p + rng.normal(size=p.shape) * model.shape.pca.sd * 0.5)
    c = shp.mean(axis=0)
    ang = rng.uniform(0, 2 * np.pi)
    shift = rng.uniform(0, 0.05) * width * np.array([np.cos(ang), np.sin(ang)])
    T = Similarity(1 + rng.uniform(-0.05, 0.05), np.radians(rng.uniform(-5, 5)))
    return T.apply(shp - c) + c + shift


def _start_at_rms(model, gt, rng, width, rms):
    """A similarity + shape perturbation of ``gt`` scaled to point-to-point RMS ``rms`` px."""
    pose, p = model.shape.project(gt)
    shp = model.landmarks(pose, p + rng.normal(size=p.shape) * model.shape.pca.sd)
    c = shp.mean(axis=0)
    T = Similarity(1 + rng.normal(0, 0.05), rng.normal(0, np.radians(5)),
                   *rng.normal(0, 0.05 * width, 2))
    d = T.apply(shp - c) + c - gt
    return gt + d * (rms / np.sqrt(np.mean(np.sum(d * d, axis=1))))


def _point_error(a, b) -> float:
    return float(np.linalg.norm(a - b, axis=1).mean())


def main() -> None:
    model, imgs, gts, width = _model()
    info = dict(n_pixels=model.appearance.n_pixels, n_points=model.n_points,
                shape_modes=model.shape.n_modes, appearance_modes=model.appearance.n_modes,
                greyscale=True, n_levels=2, max_iters=30)
    rng = np.random.default_rng(0)
    jobs = [(imgs[i], _test_start(model, gts[i], rng, width), gts[i]) for i in range(len(imgs))]
    for algo, eps in VARIANTS:
        t0 = time.perf_counter()
        f = AAMFitter(model, algorithm=algo, eps=eps)
        build = time.perf_counter() - t0
        results = [f.fit(img, s0) for img, s0, _ in jobs]
        iters = [r.n_iters for r in results]
        errs = [_point_error(r.landmarks, gt) for r, (_, _, gt) in zip(results, jobs)]
        ok = np.mean(np.array(errs) < 1.5)
        k = [0]

        def one():
            img, s0, _ = jobs[k[0] % len(jobs)]
            k[0] += 1
            return f.fit(img, s0)
        secs = time_call(one, runs=3 * len(jobs), warmup=len(jobs) // 2)
        t0 = time.perf_counter()
        n_it = 0
        for img, s0, _ in jobs:
            n_it += f.fit(img, s0).n_iters
        per_iter = (time.perf_counter() - t0) / n_it
        med = float(np.median(secs))
        extra = dict(info, algorithm=algo, eps_px=eps, fits_per_s=round(1.0 / med, 1),
                     best_ms=round(float(np.min(secs)) * 1e3, 3),
                     ms_per_iter=round(per_iter * 1e3, 4),
                     mean_iters=round(float(np.mean(iters)), 2),
                     level_pixels=[lv.n_pixels for lv in f.levels],
                     success_rate=round(float(ok), 3),
                     mean_point_error_px=round(float(np.mean(errs)), 4), build_s=round(build, 3),
                     load_avg_1min=round(os.getloadavg()[0], 2))
        name = f"fit_{algo}" if eps == 1e-2 else f"fit_{algo}_eps{eps:g}"
        if algo == "project-out":
            extra.update(goal_fits_per_s=300)
        report(name, secs, **extra)
        if name == "fit_project-out":
            ours = (med * 1e3, round(float(np.mean(errs)), 4))
    print(json.dumps(_menpofit_baseline(model, jobs, *ours)), flush=True)
    from bench._fit_baseline import BASELINE_COMMIT, baseline_fitter
    for algo in ALGOS:
        new, old = AAMFitter(model, algorithm=algo), baseline_fitter(model, algorithm=algo)
        r_new = [new.fit(img, s0) for img, s0, _ in jobs]
        r_old = [old.fit(img, s0) for img, s0, _ in jobs]
        t_new, t_old = [], []
        for _ in range(3):
            for img, s0, _ in jobs:
                t0 = time.perf_counter()
                old.fit(img, s0)
                t1 = time.perf_counter()
                new.fit(img, s0)
                t_new.append(time.perf_counter() - t1)
                t_old.append(t1 - t0)
        e_new = float(np.mean([_point_error(r.landmarks, gt) for r, (_, _, gt) in
                               zip(r_new, jobs)]))
        e_old = float(np.mean([_point_error(r.landmarks, gt) for r, (_, _, gt) in
                               zip(r_old, jobs)]))
        report(f"fit_{algo}_vs_today", t_new, median_today=round(1e3 * float(np.median(
            t_old)), 4), ratio=round(float(np.median(t_old) / np.median(t_new)), 2),
            mean_point_error_px=round(e_new, 4), mean_point_error_px_today=round(e_old, 4),
            mean_iters=round(float(np.mean([r.n_iters for r in r_new])), 2),
            mean_iters_today=round(float(np.mean([r.n_iters for r in r_old])), 2),
            today=BASELINE_COMMIT[:10], load_avg_1min=round(os.getloadavg()[0], 2), **info)
    # --- convergence rate vs perturbation magnitude (Matthews & Baker 2004, Fig. 7 style) ----
    base = 0.04 * width
    n_trials = 40
    for algo in ALGOS:
        f = AAMFitter(model, algorithm=algo)
        rates, flagged, mean_iters = [], [], []
        for mult in MULTIPLES:
            rng = np.random.default_rng(1)
            ok = conv = its = 0
            for t in range(n_trials):
                i = t % len(imgs)
                r = f.fit(imgs[i], _start_at_rms(model, gts[i], rng, width, mult * base))
                ok += _point_error(r.landmarks, gts[i]) < 1.5
                conv += r.converged
                its += r.n_iters
            rates.append(round(100.0 * ok / n_trials, 1))
            flagged.append(round(100.0 * conv / n_trials, 1))
            mean_iters.append(round(its / n_trials, 1))
        print(json.dumps(dict(name=f"convergence_{algo}", unit="% trials < 1.5 px",
                              start_rms_px=[round(m * base, 2) for m in MULTIPLES],
                              multiples_of_base=list(MULTIPLES), base_px=round(base, 3),
                              converged_pct=rates, flagged_converged_pct=flagged,
                              mean_iters=mean_iters, trials=n_trials, **info)), flush=True)


if __name__ == "__main__":
    main()
