"""Benchmark core.synthesis.unit_selection and core.synthesis.render: synthesis, rendering and
export of a 3 s utterance.

Run from the repository root: ``python -m bench.bench_synth``. Prints JSON lines:

* ``synth_params_3s``: median ms for :func:`core.synthesis.synthesize_parameters` (N = 3, C = 1,
  GCV smoothing) on a 3.0 s utterance (75 frames): the held-out sentence closest to 3 s, its
  phone timings scaled to exactly 3 s. Goal <= 20 ms. Carries ``unsmoothed_ms`` (smoothing off,
  the selection + warping + blending alone), ``n5_ms`` (N = 5) and ``c3_ms`` (C = 3) measured
  in the same run;
* ``render_fps_256``: ms per frame (median) and ``fps``, frames per second, of
  :func:`core.synthesis.render_frames` for those 75 frames at 256x256 on black (goal >= 300),
  with ``composite_fps`` (into the sentence's own video frames, decoded beforehand) and
  ``model_render_fps`` (``FaceModel.render`` frame by frame, the baseline);
* ``export_3s``: median ms for :func:`core.synthesis.render_video` (render + H.264 + AAC, the
  sentence's audio) of the 3 s utterance.

The project is ``$TFW_BENCH_PROJECT``, else ``sample_project/`` when it has ``codebook.npz``
and ``model.npz``, else a full sample project built once (~90 s) in
``$TMPDIR/tfw_bench_cache/sample_seed0_v1``.
"""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

from bench._harness import report, time_call
from core.media import VideoReader, read_audio
from core.model import FaceModel
from core.shape import Similarity
from core.speech import Segment
from core.synthesis import (Codebook, build_codebook, render_frames, render_video,
                            synthesize_parameters)

REPO_ROOT = Path(__file__).resolve().parent.parent
CACHE = Path(tempfile.gettempdir()) / "tfw_bench_cache"


def project() -> Path:
    """The benchmark's sample project (see the module docstring)."""
    env = os.environ.get("TFW_BENCH_PROJECT")
    for d in ([Path(env)] if env else []) + [REPO_ROOT / "sample_project",
                                             CACHE / "sample_seed0_v1"]:
        if (d / "codebook.npz").exists() and (d / "model.npz").exists():
            return d
    from core.sample import build_sample

    d = CACHE / "sample_seed0_v1"
    t0 = time.perf_counter()
    if not (d / "project.json").exists():
        CACHE.mkdir(parents=True, exist_ok=True)
        build_sample(d, seed=0)
    build_codebook(d).save(d / "codebook.npz")
    print(f"# built {d} in {time.perf_counter() - t0:.1f} s", flush=True)
    return d


def three_seconds(cb: Codebook) -> tuple[str, list[Segment]]:
    """The held-out sentence nearest 3 s, its phone times scaled to 3.0 s."""
    tests = [s for s, sp in zip(cb.sentences, cb.splits) if sp == "test"] or cb.sentences
    sid = min(tests, key=lambda s: abs(cb.alignments[s].duration - 3.0))
    al = cb.alignments[sid]
    k = 3.0 / al.duration
    return sid, [Segment(s.start * k, s.end * k, s.phone) for s in al.phones]


def main() -> None:
    d = project()
    cb, model = Codebook.load(d / "codebook.npz"), FaceModel.load(d / "model.npz")
    sid, segs = three_seconds(cb)
    res = synthesize_parameters(cb, segs)
    runs = time_call(lambda: synthesize_parameters(cb, segs), runs=50)
    extra = {name: round(float(np.median(time_call(fn, runs=30))) * 1e3, 3) for name, fn in (
        ("unsmoothed_ms", lambda: synthesize_parameters(cb, segs, smoothing=None)),
        ("n5_ms", lambda: synthesize_parameters(cb, segs, n_best=5)),
        ("c3_ms", lambda: synthesize_parameters(cb, segs, context=3)))}
    report("synth_params_3s", runs, "ms", frames=len(res), phones=len(segs), sentence=sid,
           observations=len(cb.observations), parameters=int(res.params.shape[1]), goal_ms=20,
           project=str(d), **extra)

    n, k = len(res), res.n_shape
    with VideoReader(d / "talker" / f"{sid}.mp4") as reader:
        bg = [reader.frame(min(i, len(reader) - 1)) for i in range(n)]
    frames = lambda **kw: list(render_frames(model, res.params, n_shape=k, pose=res.pose, **kw))
    plain = time_call(lambda: frames(size=(256, 256)), runs=10, warmup=1)
    comp = time_call(lambda: frames(background=bg), runs=10, warmup=1)
    pose = Similarity.from_params(res.pose)
    base = time_call(lambda: [model.render(pose, res.params[i, :k], res.params[i, k:],
                                           out_shape=(256, 256)) for i in range(n)],
                     runs=10, warmup=1)
    fps = lambda t: round(n / float(np.median(t)), 1)
    report("render_fps_256", [t / n for t in plain], "ms", fps=fps(plain),
           composite_fps=fps(comp), model_render_fps=fps(base), frames=n,
           n_pixels=model.appearance.n_pixels, goal_fps=300)

    audio, rate = read_audio(d / "talker" / f"{sid}.mp4")
    audio = audio[:int(3.0 * rate)]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "synth.mp4"
        runs = time_call(lambda: render_video(model, res, out, audio=(audio, rate),
                                              size=(256, 256)), runs=7, warmup=1)
    report("export_3s", runs, "ms", frames=n, audio_rate=rate,
           per_frame_ms=round(float(np.median(runs)) * 1e3 / n, 3))


if __name__ == "__main__":
    main()
