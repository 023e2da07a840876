"""Where the time of one fitting iteration and of one tracked frame goes (issue #23), each part
beside its arithmetic lower bound for the model's size, today's code beside this checkout's.

Run from the repository root: ``python -m bench.bench_fit_profile``. Data: the GRID s1 model of
:func:`bench.grid_fixture.grid_training_project` (80 dlib frames of 80 clips, 21 shape / 41
appearance modes, 9,415 reference pixels) on the reference frames of
``sample_data/grid-s1-reference`` (their hand points as the state a part is timed at), and
for the tracked frame clips of ``/work/shared/grid-s1`` (GRID corpus, Cooke et al. 2006, CC BY
4.0) tracked with the default :class:`core.tracking.TrackSettings`. Prints JSON lines:

* ``profile_machine``: this core's measured single-thread rates, from which every bound is
  computed: ``gflops`` (float32 GEMM 384^3, in cache), ``gemv_gbps`` (float32 GEMV over a
  4 MB matrix, the rate a bandwidth-bound product runs at), ``call_us`` (one numpy call on a
  tiny array: the floor of any part made of numpy calls).
* ``profile_iteration_<algorithm>_level<k>``: one iteration at pyramid level k, split into
  the compiled parts of :mod:`core.fitting.kernels`, each called alone: ``positions`` (the
  sampling maps from the shape), ``remap`` (``cv2.remap``'s bilinear samples); project-out:
  ``residual_projection`` (minus the mean appearance, ``R e0``); simultaneous: ``residual``,
  ``appearance`` (one pass over the appearance rows: ``A e0`` and the template),
  ``template_terms`` (the template's gradient times ``e0``, ``SD^T e0`` through the vertices,
  the Hessian and cross terms from the precomputed quadratic forms) and ``solve``; then
  ``composition_update`` (the composed warp's projections onto the basis, one product with
  the precomputed tensor, the similarity and the shape coefficients) and ``checks`` (the new
  shape, its largest vertex move). Each part: ``us`` (median), ``bound_us`` = max(flops /
  gflops, bytes / gemv_gbps) for the part's arithmetic at this model's size, ``x_bound``.
  ``iteration_us``: one whole iteration measured as ``(fit(max_iters=K) - fit(max_iters=0)) /
  K`` with a one-level fitter (``eps=0``, so every fit runs K iterations) at level 0 (the
  issue's setting: one level, 20 iterations), beside today's (``iteration_us_today``) timed
  interleaved; ``ratio`` and ``x_bound`` (goal: within 4x of the bound).
* ``profile_fit``: the per-fit parts outside the iterations (set-up: crop, grey conversion,
  pyramid, start projection; final residual; the RGB appearance parameters ``q``).
* ``profile_tracked_frame``: one tracked frame of a GRID clip, split into ``decode``
  (``VideoReader.frame``, sequential), ``grey`` (for the flow), ``flow`` (forward-backward
  Lucas-Kanade, times ``flow_share``, the share of frames whose velocity start failed a check
  when the clip was tracked; ``flow_every_frame_ms`` the flow itself), ``fit`` (the
  tracker's fit from the velocity start, ``fit_no_worse``; ``fit_from_flow_ms`` from the
  flow's),
  ``checks`` (residual, Mahalanobis, jump), ``q``, ``store_writes`` (one 75-frame chunk's
  ``set_many_landmarks`` + ``add_track``, per frame) and ``inter_process`` (pickling the task
  and its summary, per frame: frames are decoded in the worker, never sent), today's fit
  beside the new one (today's frame: the flow on every frame and its fit from the flow's
  start); decoding on one thread, as tracking workers do. Beside them, not in the
  frame's total (a clean frame searches no face box), one Haar face-box search of a lost frame:
  ``face_box_every_size`` (how today's tracker searched without a last good shape),
  ``face_box_usual_size`` (now: from the talker's usual face width) and
  ``face_box_near_last`` (from the last landmarks).
"""
from __future__ import annotations

import json
import os
import pickle
import shutil
import tempfile
import time

import numpy as np

from bench._fit_baseline import BASELINE_COMMIT, baseline_fitter

K_ITERS = 20


def _med(fn, n: int = 300, warmup: int = 10) -> float:
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def machine() -> dict:
    from core.fitting.blas import single_threaded_blas
    with single_threaded_blas():
        a = np.random.default_rng(0).random((384, 384), dtype=np.float32)
        gemm = _med(lambda: a @ a, 30, 3)
        big = np.random.default_rng(1).random((64, 16384), dtype=np.float32)
        v = np.ones(16384, np.float32)
        gemv = _med(lambda: big @ v, 200)
        tiny = np.ones(4)
        call = _med(lambda: np.add(tiny, tiny), 2000)
    return {"gflops": 2 * 384 ** 3 / gemm / 1e9, "gemv_gbps": big.nbytes / gemv / 1e9,
            "call_us": call * 1e6}


def _bound_us(mach: dict, flops: float, nbytes: float) -> float:
    return 1e6 * max(flops / (mach["gflops"] * 1e9), nbytes / (mach["gemv_gbps"] * 1e9))


def _part(mach, us, flops, nbytes) -> dict:
    b = _bound_us(mach, flops, nbytes)
    return {"us": round(us, 2), "bound_us": round(b, 3), "x_bound": round(us / b, 1),
            "flops": int(flops), "bytes": int(nbytes)}


def _load() -> float:
    return round(os.getloadavg()[0], 2)


def iteration_parts(mach, fitter, k: int, img, S) -> dict:
    """Time each part of one iteration of ``fitter`` at level ``k`` (level image ``img``, level
    shape ``S``): the compiled parts of :mod:`core.fitting.loops`' iterations
    (:mod:`core.fitting.kernels`) called one by one."""
    from core.fitting import kernels as K

    lev = fitter.levels[k]
    sm = lev.sampler
    n_pix, nq, m, n = lev.n_pixels, lev.n_params, lev.n_appearance, lev.n_points
    kk, runs = lev.n_shape, sm.n_runs
    S = np.ascontiguousarray(S, dtype=np.float64)
    maps = sm.maps(S)
    rem = sm.remap(img, maps)
    out = {}
    out["positions"] = _part(mach, 1e6 * _med(
        lambda: K.positions(sm.vi, sm.wt, S, sm.starts, sm.k, maps)),
        4 * n_pix + 24 * runs, 12 * n_pix + 72 * runs)
    out["remap"] = _part(mach, 1e6 * _med(lambda: sm.remap(img, maps)), 9 * n_pix,
                         28 * n_pix)
    po = fitter.algorithm == "project-out"
    dc = np.empty(nq)
    e0 = np.empty(n_pix, np.float32)
    if po:
        out["residual_projection"] = _part(mach, 1e6 * _med(
            lambda: K._residual_dot(rem, lev.A0, lev.R, e0, dc)),
            2 * lev.R.size + n_pix, 4 * lev.R.size + 12 * n_pix)
        E = np.stack([e0] * 8)
        extra = {"deferred_residual_us_per_iteration": round(1e6 * _med(
            lambda: E @ lev.A.T, 100) / 8, 2)}
    else:
        extra = {}
        e0, ee = K._residual(rem, lev.A0)
        out["residual"] = _part(mach, 1e6 * _med(lambda: K._residual(rem, lev.A0)),
                                3 * n_pix, 12 * n_pix)
        lam = (lev.A @ e0).astype(np.float64)
        out["appearance"] = _part(mach, 1e6 * _med(
            lambda: K._appearance_pass(e0, lev.A, lam, True)), 4 * lev.A.size,
            4 * lev.A.size + 8 * n_pix)
        lb, T = K._appearance_pass(e0, lev.A, lam, True)
        ij = np.ascontiguousarray(lev._ij_flat, dtype=np.int64)
        ab = np.ascontiguousarray(lev._ab_full, dtype=np.int64)
        G0f = lev.G0.reshape(-1)

        def terms():
            return K.template_terms(e0, T, G0f, lev.grad_nb, lev.grad_coef, sm.starts, sm.vi,
                                    lev.warp.bary, lev.Q, lam, lev.K2, ij, ab, lev.L)
        sd, H, Cm = terms()
        sz = lev.K2.size + lev.L.size
        out["template_terms"] = _part(mach, 1e6 * _med(terms),
                                      20 * n_pix + 2 * sz + 2 * lev.Q.size,
                                      68 * n_pix + 4 * sz + 8 * lev.Q.size)
        out["solve"] = _part(mach, 1e6 * _med(
            lambda: np.linalg.solve(H - Cm.T @ Cm, sd - Cm.T @ lam)),
            2 * m * nq * nq + nq ** 3 / 1.5, 8 * (nq * nq + m * nq))
        dc = np.linalg.solve(H - Cm.T @ Cm, sd - Cm.T @ lam)
    caug = np.r_[1.0, np.zeros(kk)]
    B = 2 * nq * nq
    out["composition_update"] = _part(mach, 1e6 * _med(
        lambda: K._compose(caug.copy(), lev.TTB, dc, lev.sim2, lev.sim_Gu, lev.shape_Gu, nq)),
        2 * lev.TTB.size + 2 * B + 2 * lev.sim2.size + 10 * kk + 100,
        8 * (lev.TTB.size + lev.sim2.size))
    S_next = np.empty_like(S)
    out["checks"] = _part(mach, 1e6 * _med(
        lambda: K._next_vertices(lev.s0_Qs, caug, 1 + 0j, 0j, S, S_next)),
        2 * lev.s0_Qs.size + 6 * n, 8 * lev.s0_Qs.size)
    total = sum(p["us"] for p in out.values())
    bound = sum(p["bound_us"] for p in out.values())
    return {"parts": out, **extra, "sum_of_parts_us": round(total, 1),
            "bound_us": round(bound, 2),
            "n_pixels": n_pix, "n_params": nq, "n_appearance": m, "n_shape": kk}


def iteration_time(model, algorithm: str, images, starts, **kw) -> dict:
    """Per-iteration time at level 0 of a one-level fitter that always runs K iterations, new
    and today's interleaved."""
    from core.fitting import AAMFitter
    new = AAMFitter(model, algorithm=algorithm, n_levels=1, eps=0.0, **kw)
    old = baseline_fitter(model, algorithm=algorithm, n_levels=1, eps=0.0, **kw)
    per = {"new": [], "today": []}
    for _ in range(3):
        for im, s0 in zip(images, starts):
            for key, f in (("today", old), ("new", new)):
                t0 = time.perf_counter()
                f.fit(im, s0, max_iters=0)
                t1 = time.perf_counter()
                r = f.fit(im, s0, max_iters=K_ITERS)
                t2 = time.perf_counter()
                if r.n_iters == K_ITERS:
                    per[key].append(((t2 - t1) - (t1 - t0)) / K_ITERS)
    return {k: float(np.median(v)) for k, v in per.items()}


def main() -> None:
    from bench.bench_fit_real import face_box_start, reference_frames
    from bench.grid_fixture import FixtureUnavailable, grid_dir, grid_training_project
    from core.fitting import AAMFitter
    from core.fitting.blas import single_threaded_blas
    from core.fitting.fitter import _features
    from core.store import Project

    if not grid_dir().is_dir():
        print(json.dumps({"name": "profile", "skipped": "GRID s1 clips not found"}))
        return
    try:
        path = grid_training_project(80)
    except FixtureUnavailable as exc:
        print(json.dumps({"name": "profile", "skipped": str(exc)}))
        return
    with Project.open(path) as project:
        model = project.load_model(1)
    mach = machine()
    print(json.dumps({"name": "profile_machine", **{k: round(v, 3) for k, v in mach.items()},
                      "load_avg_1min": _load()}), flush=True)
    frames = reference_frames()[:20]
    images = [f["image"] for f in frames]
    starts = [face_box_start(model, im) for im in images]
    keep = [i for i, s in enumerate(starts) if s is not None][:10]
    images, starts = [images[i] for i in keep], [starts[i] for i in keep]
    truth = frames[keep[0]]["truth"]
    crop = (slice(0, images[0].shape[0]), slice(0, images[0].shape[1]))
    for algorithm in ("project-out", "simultaneous"):
        f = AAMFitter(model, algorithm=algorithm)
        with single_threaded_blas():
            it = iteration_time(model, algorithm, images, starts)
            for k in range(f.n_levels):
                z = 2.0 ** k
                img = _features(images[0][crop], True)
                for _ in range(k):
                    h2, w2 = img.shape[0] // 2, img.shape[1] // 2
                    import cv2
                    img = cv2.resize(np.ascontiguousarray(img[:2 * h2, :2 * w2]), (w2, h2),
                                     interpolation=cv2.INTER_AREA)
                S = (truth + 0.5) / z - 0.5
                parts = iteration_parts(mach, f, k, img, S)
                fig = {"name": f"profile_iteration_{algorithm}_level{k}", "unit": "us",
                       "algorithm": algorithm, "level": k, **parts}
                if k == 0:
                    us, us_old = 1e6 * it["new"], 1e6 * it["today"]
                    fig.update(iteration_us=round(us, 1), iteration_us_today=round(us_old, 1),
                               ratio=round(us_old / us, 2),
                               x_bound=round(us / parts["bound_us"], 2),
                               x_bound_today=round(us_old / parts["bound_us"], 2),
                               goal="iteration within 4x of the bound",
                               goal_met=bool(us <= 4 * parts["bound_us"]),
                               measured_as=f"(fit(max_iters={K_ITERS}) - fit(max_iters=0)) / "
                                           f"{K_ITERS}, one level, eps=0",
                               today=BASELINE_COMMIT[:10])
                fig["load_avg_1min"] = _load()
                print(json.dumps(fig), flush=True)
    # --- per fit, outside the iterations ----------------------------------------------------
    f = AAMFitter(model)
    old = baseline_fitter(model)
    im, s0 = images[0], frames[keep[0]]["truth"]
    r = f.fit(im, s0)
    lev = f.levels[0]
    fit0 = _med(lambda: f.fit(im, s0, max_iters=0), 200)
    fit0_old = _med(lambda: old.fit(im, s0, max_iters=0), 200)
    img = _features(im, True)
    fin = _med(lambda: f._final_error(lev, img, r.landmarks), 300)
    qq = _med(lambda: f._appearance_q(im, r.landmarks), 200)
    comp = f._app_components
    print(json.dumps({
        "name": "profile_fit", "unit": "us",
        "fit_0_iterations_us": round(1e6 * fit0, 1), "fit_0_iterations_us_today": round(
            1e6 * fit0_old, 1),
        "final_residual_us": round(1e6 * fin, 1),
        "final_residual_bound_us": round(_bound_us(mach, 2 * lev.A.size, 4 * lev.A.size), 2),
        "q_us": round(1e6 * qq, 1),
        "q_bound_us": round(_bound_us(mach, 2 * comp.size, 4 * comp.size), 2),
        "note": "fit(max_iters=0) = crop, grey conversion, pyramid, start projection at both "
                "levels, final residual; q is computed on first access of FitResult.q now "
                "(today: in every fit)", "load_avg_1min": _load()}), flush=True)
    tracked_frame(mach, model)


def tracked_frame(mach, model) -> None:
    """The parts of one tracked frame (module docstring)."""
    from bench._fit_baseline import baseline_tracker_module
    from bench.grid_fixture import grid_dir
    from core.media import VideoReader
    from core.store import Project
    from core.tracking import Tracker, TrackSettings
    from core.tracking.tracker import fit_no_worse, velocity_start

    clip = sorted(grid_dir().glob("*.mpg"))[12]
    s = TrackSettings()
    tracker = Tracker(model, s)
    old_fitter = baseline_fitter(model, algorithm=s.algorithm, n_levels=s.n_levels,
                                 max_iters=s.max_iters, eps=s.eps, n_shape=s.n_shape(model))
    old_fnw = baseline_tracker_module().fit_no_worse
    from core.media.video import set_decode_threads
    set_decode_threads(1)                 # as tracking workers decode (core.tracking.batch)
    t_dec = []
    with VideoReader(clip) as r:
        n = len(r)
        for i in range(n):
            t0 = time.perf_counter()
            r.frame(i)
            t_dec.append(time.perf_counter() - t0)
        frames = [r.frame(i) for i in range(n)]
    calls = [0]
    flow = tracker._flow

    def counted(*a):
        calls[0] += 1
        return flow(*a)
    tracker._flow = counted
    res = tracker.track(frames)
    tracker._flow = flow
    flow_share = calls[0] / max(n - 1, 1)     # frames whose velocity start failed a check
    import cv2
    greys = [cv2.cvtColor(f, cv2.COLOR_RGB2GRAY) for f in frames]
    parts = {"decode": float(np.median(t_dec))}
    parts["grey"] = _med(lambda: cv2.cvtColor(frames[5], cv2.COLOR_RGB2GRAY), 200)
    t_flow, t_fit, t_fit_old, t_chk, t_q, t_fit_flow = [], [], [], [], [], []
    for i in range(1, n):
        prev = res.landmarks[i - 1]
        t0 = time.perf_counter()
        begin = tracker._flow(greys[i - 1], greys[i], prev)
        t1 = time.perf_counter()
        fit_no_worse(tracker.fitter, frames[i], begin)          # from the flow's start
        t2 = time.perf_counter()
        vel = velocity_start(prev, None if i < 2 else res.landmarks[i - 2])
        fr = fit_no_worse(tracker.fitter, frames[i], vel)      # from the velocity start
        t3 = time.perf_counter()
        tracker._assess(fr, prev, True)
        t4 = time.perf_counter()
        fr.q
        t5 = time.perf_counter()
        fo = old_fnw(old_fitter, frames[i], begin)             # today's, from the flow's start
        t6 = time.perf_counter()
        t_flow.append(t1 - t0)
        t_fit_flow.append(t2 - t1)
        t_fit.append(t3 - t2)
        t_chk.append(t4 - t3)
        t_q.append(t5 - t4)
        t_fit_old.append(t6 - t5)
        del fo
    parts.update(flow=flow_share * float(np.median(t_flow)), fit=float(np.median(t_fit)),
                 checks=float(np.median(t_chk)), q=float(np.median(t_q)))
    flow_all = float(np.median(t_flow))
    # a lost frame's face box (not part of a clean frame): every size, as today's tracker
    # searched without a last good shape, against the talker's usual size and the last shape
    from core.shape.placement import detect_faces
    from core.tracking.redetect import face_box_starts
    fb = res.landmarks[0]
    boxes = {"face_box_every_size": _med(lambda: detect_faces(frames[30]), 15, 2),
             "face_box_usual_size": _med(lambda: face_box_starts(frames[30], model,
                                                                 size_hint=fb), 15, 2),
             "face_box_near_last": _med(lambda: face_box_starts(frames[30], model,
                                                                near=res.landmarks[29]), 15, 2)}
    # store writes: a fresh project with this clip, one chunk's landmarks and track row
    tmp = tempfile.mkdtemp(prefix="bench-profile-store-")
    try:
        with Project.create(os.path.join(tmp, "p")) as p:
            m = p.add_video(clip, clip.stem)
            row = p.add_model(model, "bench")
            lm = res.landmarks
            t0 = time.perf_counter()
            p.set_many_landmarks(((m.id, int(f), q) for f, q in zip(res.frames, lm)),
                                 provenance="predicted", scheme="ibug68", source="track:bench")
            t1 = time.perf_counter()
            p.add_track(m, res.arrays(), model=row, settings={"bench": True})
            t2 = time.perf_counter()
        parts["store_writes"] = ((t1 - t0) + (t2 - t1)) / n
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    task = ("/some/project", 1, s.to_dict(), tracker.thresholds.to_dict(), clip.stem, 0, n,
            None, None, ({}, res.landmarks[0]))
    summary = {"media": clip.stem, "frames": n, "seconds": 1.0, "flagged": {"x": 1},
               "chunks": [[0, n]], "track_ids": [1]}
    ipc = _med(lambda: pickle.loads(pickle.dumps(task)) and pickle.loads(pickle.dumps(summary)),
               300)
    parts["inter_process"] = ipc / n
    total = sum(parts.values())
    fit_old = float(np.median(t_fit_old))
    # today: the flow on every frame, q inside every fit
    total_old = total - parts["flow"] - parts["fit"] - parts["q"] + flow_all + fit_old
    fig = {"name": "profile_tracked_frame", "unit": "ms", "clip": clip.stem, "frames": n,
           **{f"{k}_ms": round(1e3 * v, 3) for k, v in parts.items()},
           "fit_today_ms": round(1e3 * fit_old, 3),
           "flow_every_frame_ms": round(1e3 * flow_all, 3),
           "flow_share": round(flow_share, 3),
           "fit_from_flow_ms": round(1e3 * float(np.median(t_fit_flow)), 3),
           **{f"{k}_ms": round(1e3 * v, 3) for k, v in boxes.items()},
           "frame_ms": round(1e3 * total, 3), "frame_ms_today": round(1e3 * total_old, 3),
           "ratio": round(total_old / total, 2),
           "ipc_bytes_per_task": len(pickle.dumps(task)) + len(pickle.dumps(summary)),
           "note": "frames are decoded in the worker (core.tracking.tracks._Frames): no frame "
                   "crosses a process boundary; flagged frames add a retry, a re-detection "
                   "and re-initialisation fits (not in this clean clip)",
           "load_avg_1min": _load()}
    print(json.dumps(fig), flush=True)


if __name__ == "__main__":
    main()
