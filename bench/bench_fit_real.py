"""Benchmark AAM fitting on real GRID frames against menpofit (issue #13): the 40 hand-corrected
frames of ``sample_data/grid-s1-reference`` (20 clips), a model trained on 80 dlib-proposed
frames of 80 other clips (:func:`bench.grid_fixture.grid_training_project`, cached).

Run from the repository root: ``python -m bench.bench_fit_real``. Prints JSON lines:

* ``fit_real_setup``: the data, the model, and how menpofit's model and fitting differ.
* ``fit_real_start_<kind>``: the starts' own point error. Two kinds of start, the same for
  every fitter: ``face_box``: OpenCV's Haar frontal face box on the frame
  (:func:`core.shape.detect_faces`, largest box), the shipped iBUG-68 template placed in it
  (:func:`core.shape.place_template`, the Annotate view's placement), and the model's mean
  shape put on that template by a least-squares similarity; ``previous_frame``: dlib's
  68-point proposal on frame i-1 of the same clip (an independent estimate one frame earlier,
  as a tracker starts from the frame before; 40 ms of dlib per frame).
* ``fit_real_dlib``: dlib's own proposal on the reference frames (``index.json``). Biased low:
  the reference points were corrected by hand starting from it.
* ``fit_real_<algorithm>_<kind>``: the workbench :class:`core.fitting.AAMFitter` (defaults: 2
  levels, greyscale, eps 0.01 px, 30 iterations per level), each of its algorithms; and
  ``fit_real_<algorithm>-additive_<kind>``: the same with the constructor's ``_update="additive"``
  (first-order parameter update ``c <- c - dc``, as menpofit's "inverse compositional" does),
  because on these frames the default vertex composition diverges (notes below).
* ``fit_real_menpofit_<algorithm>_<kind>``: menpofit 0.7.1's project-out, Wiberg and
  simultaneous inverse-compositional fitters (:mod:`bench.menpofit_baseline` in
  ``.venv-menpofit``) on the same training frames and shapes, the same modes, the same test
  frames and starts, 30 iterations per scale, its own stopping rule; ``speedup`` = its median /
  the workbench default's (project-out) median, and whether the workbench's mean and 95th
  percentile errors are lower (``goal_met``: speedup >= 10 and both lower); ``vs_workbench``
  gives the same for every workbench variant.

* ``fit_real_<algorithm>_<kind>_vs_today`` (issue #23): this checkout's fitter against today's
  (``core/fitting`` at :data:`bench._fit_baseline.BASELINE_COMMIT`, loaded from git), same
  defaults, same frames and starts, timed interleaved fit by fit over ``PASSES`` passes:
  both medians, ``ratio`` = today's median / the new median (``fits_per_s`` ratio), both
  errors and the largest landmark difference between the two (goal: project-out >= 3x,
  simultaneous >= 2.5x, errors equal or lower).

Every fitting line has: median ms per fit over ``passes`` passes over the 40 starts,
``fits_per_s``, ``mean_iters``, and the point error against the hand landmarks in pixels:
``err_all_mean`` / ``err_all_p95`` over all 68 points and ``err_lips_mean`` / ``err_lips_p95``
over the lips (48-67), mean and 95th percentile of the point distances pooled over the frames.
The face is ~100 px wide. Each line carries the 1-minute load average (2 shared cores).

Notes (measured 2026-12-18 with this benchmark): the default compositional update of
``core.fitting`` diverges on these frames even from the hand landmarks (project-out: 44 px mean
error from the face box). The mean shape of this model has a sliver triangle on the jaw
(iBUG 0-1-2, 0.27 px^2 in the reference frame), whose affine enters the per-vertex Jacobians
of the composition (``FitLevel.vertex_jacobians``, a plain mean over the triangles around a
vertex) with a gain of ~26, so the jaw vertices are thrown off at every update. Weighting that
mean by the triangles' reference areas (not done here: ``core/fitting`` belongs to another
change) gives 0.99 px mean / 2.82 px p95 (project-out) and 0.95 / 2.66 (simultaneous) from
both kinds of start; ``_update="additive"`` gives about the same.
"""
from __future__ import annotations

import json
import os
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from bench._harness import report
from bench.grid_fixture import FixtureUnavailable, grid_dir, grid_training_project

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "sample_data" / "grid-s1-reference"
BASELINE_PYTHON = Path(os.environ.get("BENCH_MENPOFIT_PYTHON",
                                      ROOT / ".venv-menpofit" / "bin" / "python"))
KINDS = ("face_box", "previous_frame")
MENPOFIT_ALGOS = ("project-out", "wiberg", "simultaneous")
LIPS = slice(48, 68)
PASSES = 5              # timed passes of the workbench fitters (menpofit: 3, it is slower)
MENPOFIT_PASSES = 3


def _load() -> float:
    return round(os.getloadavg()[0], 2)


def reference_frames(video_dir: Path | None = None) -> list[dict]:
    """The reference frames: per file ``name``, ``clip``, ``frame``, ``image`` (288, 360, 3)
    uint8, ``previous`` (frame - 1), ``truth`` (68, 2) and ``dlib`` (68, 2) pixels."""
    from core.media import VideoReader
    from core.shape import read_pts

    index = json.loads((REFERENCE / "index.json").read_text())
    video_dir = video_dir or ROOT / index["video_dir"]
    out, readers = [], {}
    for f in index["files"]:
        r = readers.setdefault(f["clip"], VideoReader(video_dir / f"{f['clip']}.mpg"))
        out.append({"name": f["file"].removesuffix(".pts"), "clip": f["clip"],
                    "frame": int(f["frame"]), "image": r.frame(int(f["frame"])),
                    "previous": r.frame(int(f["frame"]) - 1),
                    "truth": read_pts(REFERENCE / f["file"]),
                    "dlib": np.asarray(f["dlib_proposal_xy_0based"], float)})
    return out


def face_box_start(model, image: np.ndarray) -> np.ndarray | None:
    """The model's mean shape on the template placed in the largest Haar face box (None: no
    face found)."""
    from core.shape import detect_faces, place_template, procrustes

    boxes = detect_faces(image)
    if not len(boxes):
        return None
    template = place_template(boxes[0], model.scheme if hasattr(model, "scheme") else "ibug68")
    mean = model.shape.mean_shape
    return procrustes(mean, template).apply(mean)


def previous_frame_starts(frames: list[dict]) -> list[np.ndarray | None]:
    """dlib's proposal on each frame's previous frame (None where it finds no face)."""
    from core.shape.proposals import LandmarkProposer

    proposer = LandmarkProposer()
    found = [proposer.best(f["previous"]) for f in frames]
    return [None if p is None else p.points for p in found]


def errors(finals: np.ndarray, truths: np.ndarray) -> dict:
    """Mean and 95th percentile of the point distances (px), all 68 points and lips 48-67,
    pooled over the frames; ``finals``, ``truths`` (n, 68, 2)."""
    d = np.linalg.norm(np.asarray(finals, float) - truths, axis=2)
    return {"err_all_mean": round(float(d.mean()), 3),
            "err_all_p95": round(float(np.percentile(d, 95)), 3),
            "err_lips_mean": round(float(d[:, LIPS].mean()), 3),
            "err_lips_p95": round(float(np.percentile(d[:, LIPS], 95)), 3),
            "worst_frame_mean": round(float(d.mean(axis=1).max()), 3)}


def _workbench(model, images, starts, truths, algorithm: str, **settings) -> tuple[list, dict]:
    from core.fitting import AAMFitter

    f = AAMFitter(model, algorithm=algorithm, **settings)
    results = [f.fit(im, s0) for im, s0 in zip(images, starts)]
    secs = []
    for _ in range(PASSES):
        for im, s0 in zip(images, starts):
            t0 = time.perf_counter()
            f.fit(im, s0)
            secs.append(time.perf_counter() - t0)
    finals = np.stack([r.landmarks for r in results])
    med = float(np.median(secs))
    extra = dict(algorithm=algorithm, fits_per_s=round(1.0 / med, 1),
                 best_ms=round(1e3 * min(secs), 3),
                 mean_iters=round(float(np.mean([r.n_iters for r in results])), 2),
                 converged_pct=round(100.0 * np.mean([r.converged for r in results]), 1),
                 **errors(finals, truths), n_levels=f.n_levels, greyscale=f.greyscale,
                 eps_px=f.eps, max_iters_per_level=f.max_iters, settings=settings,
                 level_pixels=[lv.n_pixels for lv in f.levels])
    return secs, extra, finals


def _versus_today(model, images, starts, truths, algorithm: str, kind: str) -> dict:
    """Today's fitter and this one, timed interleaved (module docstring)."""
    from bench._fit_baseline import BASELINE_COMMIT, baseline_fitter
    from core.fitting import AAMFitter

    old, new = baseline_fitter(model, algorithm=algorithm), AAMFitter(model, algorithm=algorithm)
    r_old = [old.fit(im, s0) for im, s0 in zip(images, starts)]
    r_new = [new.fit(im, s0) for im, s0 in zip(images, starts)]
    t_old, t_new = [], []
    for _ in range(PASSES):
        for im, s0 in zip(images, starts):
            t0 = time.perf_counter()
            old.fit(im, s0)
            t1 = time.perf_counter()
            new.fit(im, s0)
            t_new.append(time.perf_counter() - t1)
            t_old.append(t1 - t0)
    e_old = errors(np.stack([r.landmarks for r in r_old]), truths)
    e_new = errors(np.stack([r.landmarks for r in r_new]), truths)
    m_old, m_new = float(np.median(t_old)), float(np.median(t_new))
    it_old = float(np.mean([r.n_iters for r in r_old]))
    it_new = float(np.mean([r.n_iters for r in r_new]))
    goal = 3.0 if algorithm == "project-out" else 2.5
    fig = {"name": f"fit_real_{algorithm}_{kind}_vs_today", "unit": "ms",
           "median": round(1e3 * m_new, 4), "median_today": round(1e3 * m_old, 4),
           "fits_per_s": round(1 / m_new, 1), "fits_per_s_today": round(1 / m_old, 1),
           "ratio": round(m_old / m_new, 2), "mean_iters": round(it_new, 2),
           "mean_iters_today": round(it_old, 2),
           "ms_per_iter": round(1e3 * m_new / max(it_new, 1e-9), 4),
           "ms_per_iter_today": round(1e3 * m_old / max(it_old, 1e-9), 4),
           "err": e_new, "err_today": e_old,
           "max_landmark_diff_px": float(max(np.abs(a.landmarks - b.landmarks).max()
                                             for a, b in zip(r_old, r_new))),
           "errors_equal_or_lower": bool(e_new["err_all_mean"] <= e_old["err_all_mean"]
                                         and e_new["err_all_p95"] <= e_old["err_all_p95"]),
           "goal": f"ratio >= {goal}, errors equal or lower",
           "goal_met": bool(m_old / m_new >= goal and e_new["err_all_mean"] <= e_old[
               "err_all_mean"] and e_new["err_all_p95"] <= e_old["err_all_p95"]),
           "today": BASELINE_COMMIT[:10], "runs": len(t_new), "load_avg_1min": _load()}
    print(json.dumps(fig), flush=True)
    return fig


def _menpofit(model, training, images, truths, starts_by_kind) -> dict:
    """One run of bench/menpofit_baseline.py on the same data (all algorithms and kinds)."""
    if not BASELINE_PYTHON.exists():
        return {"skipped": f"{BASELINE_PYTHON} not found (make bench creates .venv-menpofit)"}
    t_images, t_shapes = training
    diagonal = float(np.hypot(*np.ptp(model.reference.apply(model.shape.mean_shape), axis=0)))
    with tempfile.TemporaryDirectory(prefix="bench-fit-real-") as tmp:
        data = Path(tmp) / "data.npz"
        np.savez(data, train_images=np.stack(t_images), train_shapes=np.stack(t_shapes),
                 test_images=np.stack(images), test_shapes=np.stack(truths),
                 starts=np.stack([starts_by_kind[k] for k in KINDS]),
                 start_kinds=np.array(KINDS), shape_modes=model.shape.n_modes,
                 appearance_modes=model.appearance.n_modes)
        cmd = [str(BASELINE_PYTHON), str(ROOT / "bench" / "menpofit_baseline.py"), str(data),
               f"{diagonal:.3f}", "--algorithm", ",".join(MENPOFIT_ALGOS),
               "--passes", str(MENPOFIT_PASSES), "--max-iters", "30"]
        run = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
    if run.returncode != 0:
        return {"skipped": run.stderr.strip()[-400:]}
    out = json.loads(run.stdout.strip().splitlines()[-1])
    out["diagonal"] = round(diagonal, 3)
    return out


def main() -> None:
    clips = grid_dir()
    if not clips.is_dir():
        print(json.dumps({"name": "fit_real", "skipped": f"{clips}: GRID s1 clips not found"}))
        return
    try:
        t0 = time.perf_counter()
        path = grid_training_project(80)
        fixture_s = time.perf_counter() - t0
    except FixtureUnavailable as exc:
        print(json.dumps({"name": "fit_real", "skipped": str(exc)}))
        return
    from core.shape import get_scheme, project_training_data
    from core.store import Project

    with Project.open(path) as project:
        model = project.load_model(1)
        t_images, t_shapes, _, _ = project_training_data(project, get_scheme("ibug68"),
                                                         source="s1")
    frames = reference_frames()
    truths = np.stack([f["truth"] for f in frames])
    raw = {"face_box": [face_box_start(model, f["image"]) for f in frames],
           "previous_frame": previous_frame_starts(frames)}
    # frames where a start is missing would change the set per kind: keep frames with both
    keep = [i for i in range(len(frames)) if all(raw[k][i] is not None for k in KINDS)]
    images = [frames[i]["image"] for i in keep]
    truths = truths[keep]
    starts = {k: np.stack([raw[k][i] for i in keep]) for k in KINDS}
    print(json.dumps({
        "name": "fit_real_setup", "frames": len(frames), "frames_used": len(keep),
        "clips": len({f["clip"] for f in frames}),
        "dropped_no_start": {k: [frames[i]["name"] for i in range(len(frames))
                                 if raw[k][i] is None] for k in KINDS},
        "model": "bench.grid_fixture: ibug68-80-frames (80 dlib frames of 80 other clips)",
        "training_frames": len(t_images), "shape_modes": model.shape.n_modes,
        "appearance_modes": model.appearance.n_modes, "n_pixels": model.appearance.n_pixels,
        "fixture_s": round(fixture_s, 2),
        "differences": "workbench: grey appearance = luma of the RGB model's mean and modes, "
                       "re-orthonormalised; menpofit: PCA of the grey training images. "
                       "Workbench levels: reference frame at scales 1 and 0.5, image reduced "
                       "by powers of 2 to the face scale (INTER_AREA), crop around the start; "
                       "menpofit: whole image rescaled to the reference diagonal, scales "
                       "(0.5, 1). Stopping: workbench max vertex move < 0.01 px (0.1 px on "
                       "the coarse level), menpofit norm of the shape change < 1e-5; both "
                       "at most 30 iterations per level/scale. Workbench clips shape "
                       "coefficients to +-3 sd; menpofit does not.",
        "load_avg_1min": _load()}), flush=True)
    for k in KINDS:
        print(json.dumps({"name": f"fit_real_start_{k}", "unit": "px", **errors(starts[k], truths),
                          "frames": len(keep)}), flush=True)
    print(json.dumps({"name": "fit_real_dlib", "unit": "px",
                      **errors(np.stack([frames[i]["dlib"] for i in keep]), truths),
                      "biased": "the reference was corrected by hand from these proposals",
                      "frames": len(keep)}), flush=True)
    from core.fitting import ALGORITHMS

    for a in ALGORITHMS:
        for k in KINDS:
            _versus_today(model, images, starts[k], truths, a, k)
    if "--vs-today-only" in os.sys.argv:
        return
    variants = [(a, a, {}) for a in ALGORITHMS] + [
        (f"{a}-additive", a, {"_update": "additive"}) for a in ("project-out", "simultaneous")]
    ours: dict[tuple[str, str], dict] = {}
    for label, algo, settings in variants:
        for k in KINDS:
            secs, extra, _ = _workbench(model, images, starts[k], truths, algo, **settings)
            ours[label, k] = report(f"fit_real_{label}_{k}", secs, start_kind=k, passes=PASSES,
                                    frames=len(keep), load_avg_1min=_load(), **extra)
    base = _menpofit(model, (t_images, t_shapes), images, truths, starts)
    if "skipped" in base:
        print(json.dumps({"name": "fit_real_menpofit", **base}), flush=True)
        return
    for run in base["runs"]:
        k, algo = run["start_kind"], run["algorithm"]
        wb = ours["project-out", k]
        err = errors(np.asarray(run["final_shapes"]), truths)
        versus = {label: _versus(ours[label, k], run["median_ms"], err) for label, _, _ in variants}
        lower_mean = wb["err_all_mean"] < err["err_all_mean"]
        lower_p95 = wb["err_all_p95"] < err["err_all_p95"]
        speedup = run["median_ms"] / wb["median"]
        print(json.dumps({
            "name": f"fit_real_menpofit_{algo}_{k}", "median": run["median_ms"], "unit": "ms",
            "runs": run["timed_fits"], "algorithm": algo, "start_kind": k,
            "fits_per_s": round(1e3 / run["median_ms"], 1), "best_ms": run["best_ms"],
            "mean_iters": run["mean_iters"], "ms_per_iter": run["ms_per_iter"], **err,
            "n_pixels": base["n_pixels"], "diagonal": base["diagonal"],
            "max_iters_per_scale": 30, "eps": base["eps"], "menpofit": base["menpofit"],
            "build_s": base["build_s"], "workbench": "project-out",
            "workbench_median_ms": wb["median"], "speedup": round(speedup, 1),
            "workbench_err_all_mean": wb["err_all_mean"], "workbench_err_all_p95": wb["err_all_p95"],
            "workbench_lower_mean_error": lower_mean, "workbench_lower_p95_error": lower_p95,
            "workbench_lower_lips_mean_error": wb["err_lips_mean"] < err["err_lips_mean"],
            "goal": ">= 10x and lower mean and p95 error",
            "goal_met": bool(speedup >= 10 and lower_mean and lower_p95),
            "vs_workbench": versus, "load_avg_1min": _load()}), flush=True)


def _versus(wb: dict, menpofit_ms: float, err: dict) -> dict:
    """Speed-up of a workbench figure over a menpofit run and whether its errors are lower."""
    speedup = menpofit_ms / wb["median"]
    lower = wb["err_all_mean"] < err["err_all_mean"] and wb["err_all_p95"] < err["err_all_p95"]
    return {"speedup": round(speedup, 1), "err_all_mean": wb["err_all_mean"],
            "err_all_p95": wb["err_all_p95"], "lower_mean_and_p95": bool(lower),
            "goal_met": bool(speedup >= 10 and lower)}


if __name__ == "__main__":
    main()
