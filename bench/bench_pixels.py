"""Pixel fidelity of the face composited into the talker's video (issue 22).

``python -m bench.bench_pixels [--project DIR] [--codebook FILE] [--sentences N] [--sample]
[--figures DIR]`` prints one JSON line per (data, condition, renderer):

* ``resynthesis``: each held-out sentence from its own tracked parameters, composited into its
  own frames, against the real frames;
* ``synthesis``: each held-out sentence synthesised from its phone times (unit selection, the
  sentence-level search; the sentence is not in the codebook), its non-speech part the
  recording's own (:meth:`core.synthesis.composite.Backdrop.own_motion`), composited into its
  own recording, against the real frames;

renderers ``whole-face`` (the paper's face, 3 px feather), ``mouth-model`` (the speech region,
model pixels) and ``mouth`` (the speech region, recorded mouth samples).

Measures (frames averaged; mouth box = the lip landmarks' box + 4 px, face box = all
landmarks' box, both from the real frame's track):

* ``mouth_sharpness_ratio``: variance of the Laplacian of the grey mouth box, composite / real;
* ``mouth_ssim``, ``face_ssim``, ``mouth_psnr``, ``face_psnr`` against the real frame;
* ``seam_step``: mean gradient magnitude of the composite on the blend's edge band (weight
  between 0.05 and 0.95) over the recording's own there (1 = no seam added; whole-face: the
  face mask's feathered edge, mouth: the region's);
* ``flicker``: mean absolute frame-to-frame change in the face box outside the mouth box,
  composite over the real video's (1 = as steady as the recording);
* ``mouth_flicker``: the same in the mouth box (1 = the mouth changes from frame to frame as
  much as the recorded one; far above 1 would be texture popping between samples);
* ``outside_identical``: share of the pixels outside the replaced region (blend weight 0)
  equal to the recording's byte for byte;
* ``ms_per_frame``: rendering and compositing one frame, wall clock (median over sentences;
  the recorded frames already decoded, the samples chosen and read; OpenCV on one thread);
  ``samples_ms_per_frame`` (``mouth`` only): choosing the recorded mouth samples (a Viterbi
  over the training frames) and reading their frames, per output frame;
  ``cpu_ms_per_frame`` the same in CPU time (less sensitive to other processes' load).

Default data: GRID s1 (``--project``, read only, default :func:`bench.bench_speech.grid_project`,
built as the README's "A real talker end to end" does; GRID corpus, Cooke et al. 2006, CC BY
4.0) with its codebook (or ``--codebook``); ``--sample``: the synthetic sample talker
(its 10 held-out sentences, bench.bench_synth's project).
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import cv2
import numpy as np
from skimage.metrics import structural_similarity

from core.media.video import VideoReader
from core.synthesis.codebook import Codebook
from core.synthesis.composite import Backdrop, feather_alpha
from core.synthesis.evaluation import landmark_track
from core.synthesis.mouth_region import speech_region
from core.synthesis.mouth_render import RegionCompositor
from core.synthesis.mouth_samples import mouth_samples
from core.synthesis.render import render_frames
from core.synthesis.sources import sentence_video, synthesis_inputs

RENDERERS = ("whole-face", "mouth-model", "mouth")


def grey(img):
    return cv2.cvtColor(np.ascontiguousarray(img), cv2.COLOR_RGB2GRAY).astype(np.float32)


def box(pts, pad, shape):
    lo = np.floor(pts.min(0)).astype(int) - pad
    hi = np.ceil(pts.max(0)).astype(int) + pad + 1
    return max(lo[1], 0), min(hi[1], shape[0]), max(lo[0], 0), min(hi[0], shape[1])


def psnr(a, b):
    mse = float(((a - b) ** 2).mean())
    return 99.0 if mse == 0 else 10 * np.log10(255.0 ** 2 / mse)


def grad(g):
    return np.hypot(cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3), cv2.Sobel(g, cv2.CV_32F, 0, 1,
                                                                        ksize=3)) / 8.0


def measure(out, real, backdrop, alphas, L):
    """The measures of one sentence: ``out``, ``real``, ``backdrop`` (n, H, W, 3) uint8,
    ``alphas`` (n, H, W) the blend weights, ``L`` (n, 68, 2) the real frames' landmarks."""
    n, H, W = out.shape[:3]
    r = {k: [] for k in ("sharp_out", "sharp_real", "mouth_ssim", "face_ssim", "mouth_psnr",
                         "face_psnr", "seam", "seam_ref", "flick_out", "flick_real", "mflick_out", "mflick_real",
                         "same", "outside")}
    for i in range(n):
        go, gr, gb = grey(out[i]), grey(real[i]), grey(backdrop[i])
        my0, my1, mx0, mx1 = box(L[i, 48:68], 4, (H, W))
        fy0, fy1, fx0, fx1 = box(L[i], 0, (H, W))
        mo, mr = go[my0:my1, mx0:mx1], gr[my0:my1, mx0:mx1]
        r["sharp_out"].append(cv2.Laplacian(mo, cv2.CV_32F).var())
        r["sharp_real"].append(cv2.Laplacian(mr, cv2.CV_32F).var())
        r["mouth_ssim"].append(structural_similarity(mo, mr, data_range=255))
        r["face_ssim"].append(structural_similarity(go[fy0:fy1, fx0:fx1], gr[fy0:fy1, fx0:fx1],
                                                    data_range=255))
        r["mouth_psnr"].append(psnr(mo, mr))
        r["face_psnr"].append(psnr(go[fy0:fy1, fx0:fx1], gr[fy0:fy1, fx0:fx1]))
        a = alphas[i]
        band = (a > 0.05) & (a < 0.95)
        if band.any():
            r["seam"].append(grad(go)[band].mean())
            r["seam_ref"].append(grad(gb)[band].mean())
        out0 = a == 0
        r["same"].append(int((out[i][out0] == backdrop[i][out0]).all(1).sum()))
        r["outside"].append(int(out0.sum()))
        if i:
            fm = np.zeros((H, W), bool)
            fm[fy0:fy1, fx0:fx1] = True
            fm[my0:my1, mx0:mx1] = False
            r["flick_out"].append(np.abs(go - grey(out[i - 1]))[fm].mean())
            r["flick_real"].append(np.abs(gr - grey(real[i - 1]))[fm].mean())
            po, pr = grey(out[i - 1]), grey(real[i - 1])
            r["mflick_out"].append(np.abs(mo - po[my0:my1, mx0:mx1]).mean())
            r["mflick_real"].append(np.abs(mr - pr[my0:my1, mx0:mx1]).mean())
    return r


def summarise(rows):
    cat = lambda k: np.concatenate([np.asarray(x[k], float) for x in rows])
    return {
        "mouth_sharpness_ratio": round(float(cat("sharp_out").mean() / cat("sharp_real").mean()),
                                       3),
        "mouth_ssim": round(float(cat("mouth_ssim").mean()), 4),
        "face_ssim": round(float(cat("face_ssim").mean()), 4),
        "mouth_psnr": round(float(cat("mouth_psnr").mean()), 2),
        "face_psnr": round(float(cat("face_psnr").mean()), 2),
        "seam_step": round(float(cat("seam").mean() / cat("seam_ref").mean()), 3),
        "flicker": round(float(cat("flick_out").mean() / cat("flick_real").mean()), 3),
        "mouth_flicker": round(float(cat("mflick_out").mean() / cat("mflick_real").mean()), 3),
        "outside_identical": round(float(cat("same").sum() / max(cat("outside").sum(), 1)), 6),
    }


def alpha_track(renderer, model, comp, pts, shape):
    """(n, H, W) the blend weight each renderer used (for the seam and outside measures)."""
    warp = model.appearance.warp
    out = []
    for p in pts:
        if renderer == "whole-face":
            _, mask = warp.from_base(np.zeros(warp.n_pixels, np.float32), p, shape)
            out.append(feather_alpha(mask, 3.0))
        else:
            v, mask = warp.from_base(comp._alpha, p, shape)
            out.append(v * mask)
    return np.stack(out)


def run(directory, cb, model, sentences, *, condition, figures=None, tag="grid"):
    from core.synthesis.methods import synthesize

    region = speech_region(model, cb)
    comp = RegionCompositor(model, region)
    acc = {r: [] for r in RENDERERS}
    ms = {r: [] for r in RENDERERS}
    cpu = {r: [] for r in RENDERERS}
    picture, pick = None, []
    for sid in sentences:
        path = sentence_video(directory, sid)
        with VideoReader(path) as rd:
            frames = np.stack(list(rd.iter_frames(0, len(rd))))
        own = np.asarray(cb.trajectories[sid].values, float)
        P = np.asarray(cb.poses[sid], float)
        n = min(len(own), len(P), len(frames))
        own, P, frames = own[:n], P[:n], frames[:n]
        if condition == "resynthesis":
            x = own
        else:
            res = synthesize(cb, list(cb.alignments[sid].phones), fps=float(
                cb.settings.get("fps", 25.0)), exclude_sentences=(sid,))
            bd = Backdrop(sid, path, frames, P, own)
            m = min(len(res.params), n)
            x = np.asarray(res.params[:m], float)
            x = bd.own_motion(cb, x)
            own, P, frames, n = own[:m], P[:m], frames[:m], m
        if not np.isfinite(x).all() or not np.isfinite(P).all():
            continue
        L = landmark_track(model, own[:, :cb.n_shape], P)             # the real frames'
        Ls = landmark_track(model, x[:, :cb.n_shape], P)              # the rendered ones
        t0 = time.perf_counter()
        smp = mouth_samples(directory, cb, model, x, exclude=(sid,))
        pick.append((time.perf_counter() - t0) / n * 1e3)
        outs = {}
        for r in RENDERERS:
            t0, c0 = time.perf_counter(), time.process_time()
            outs[r] = np.stack(list(render_frames(
                model, x, n_shape=cb.n_shape, pose=P, background=list(frames), feather=3.0,
                renderer=r, region=region, samples=smp)))
            ms[r].append((time.perf_counter() - t0) / n * 1e3)
            cpu[r].append((time.process_time() - c0) / n * 1e3)
            al = alpha_track(r, model, comp, Ls, frames.shape[1:3])
            acc[r].append(measure(outs[r], frames, frames, al, L))
        if figures is not None and picture is None:
            i = int(np.argmax(L[:, 66, 1] - L[:, 62, 1]))           # mouth widest open
            picture = (sid, i, frames[i], [outs[r][i] for r in RENDERERS], L[i])
    for r in RENDERERS:
        line = {"data": tag, "condition": condition, "renderer": r, "sentences": len(acc[r]),
                "frames": int(sum(len(x["sharp_out"]) for x in acc[r]))}
        line.update(summarise(acc[r]))
        line["ms_per_frame"] = round(float(np.median(ms[r])), 2)
        line["cpu_ms_per_frame"] = round(float(np.median(cpu[r])), 2)
        line["region_share_of_face"] = round(region.fraction, 3)
        if r == "mouth":
            line["samples_ms_per_frame"] = round(float(np.median(pick)), 2)
        print(json.dumps(line), flush=True)
    if figures is not None and picture is not None:
        save_picture(Path(figures) / f"{tag}_{condition}.png", picture)
        save_region(Path(figures) / f"{tag}_region.png", model, region)


def save_region(path, model, region):
    """The model's mean face, the speech score and the blend weight (reference frame, 3x)."""
    mean = model.appearance.instance_image()
    a = region.alpha(3.0)[..., None]
    S = np.repeat(np.clip(region.score, 0, 1)[..., None], 3, 2)
    tiles = [mean, S, mean * a + 0.25 * mean * (1 - a)]
    img = (np.clip(np.concatenate(tiles, 1), 0, 1) * 255).astype(np.uint8)
    img = cv2.resize(img, None, fx=3, fy=3, interpolation=cv2.INTER_NEAREST)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))


def save_picture(path, picture):
    sid, i, real, outs, L = picture
    y0, y1, x0, x1 = box(L, 10, real.shape[:2])
    tiles = [real] + [outs[0], outs[2]]          # real, whole-face (today's), mouth (new)
    row = np.concatenate([t[y0:y1, x0:x1] for t in tiles], 1)
    my0, my1, mx0, mx1 = box(L[48:68], 6, real.shape[:2])
    zoom = np.concatenate([t[my0:my1, mx0:mx1] for t in tiles], 1)
    s = row.shape[1] / zoom.shape[1]
    zoom = cv2.resize(zoom, (row.shape[1], int(round(zoom.shape[0] * s))),
                      interpolation=cv2.INTER_NEAREST)
    img = cv2.resize(np.concatenate([row, zoom], 0), None, fx=2, fy=2,
                     interpolation=cv2.INTER_NEAREST)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    print(f"# {path}: {sid} frame {i}: real | whole-face | mouth", flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--project", default=None,
                    help="a tracked GRID s1 project (default: bench_speech's, built if missing)")
    ap.add_argument("--codebook", default=None, help="default: the project's codebook.npz")
    ap.add_argument("--sentences", type=int, default=39)
    ap.add_argument("--sample", action="store_true", help="the synthetic sample talker")
    ap.add_argument("--figures", default=None)
    ap.add_argument("--conditions", default="resynthesis,synthesis")
    a = ap.parse_args(argv)
    cv2.setNumThreads(1)
    if a.sample:
        from bench.bench_synth import project

        d = project()
        from core.model.face_model import FaceModel

        cb, model, tag = Codebook.load(d / "codebook.npz"), FaceModel.load(d / "model.npz"), \
            "sample"
    else:
        from bench.bench_speech import grid_project

        d = grid_project(Path(a.project) if a.project else None)
        model = synthesis_inputs(d).model
        cb = Codebook.load(a.codebook) if a.codebook else synthesis_inputs(d).codebook
        tag = "grid-s1"
    tests = [s for s, sp in zip(cb.sentences, cb.splits) if sp == "test"][:a.sentences]
    for c in a.conditions.split(","):
        run(d, cb, model, tests, condition=c, figures=a.figures, tag=tag)


if __name__ == "__main__":
    main()
