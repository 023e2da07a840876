"""Benchmark core.media.video: H.264 + AAC writing and exact random access in a long video.

Run from the repository root: ``python -m bench.bench_video``. Prints JSON lines:

* ``encode_256``: ms per frame to write 256x256 RGB frames with a 16 kHz mono audio track
  (``write_video``, libx264 ``veryfast``, crf 18; goal ~1 ms per frame);
* ``open_long``: ms to open a :class:`VideoReader` on the long video (demuxes the packets once
  to build the frame -> pts table);
* ``random_seek_long``: median ms for ``VideoReader.frame(i)`` at a random ``i`` in a
  34,000-frame 256x256 25 fps H.264 video with ``keyframe_interval=25`` (goal <= 50 ms);
* ``sequential_decode``: ms per frame for ``iter_frames`` over the same video, measured in the
  same run (the baseline); ``random_seek_long`` carries ``ratio_vs_sequential``.

The long video is built once (~1 minute) and cached in ``$TMPDIR/tfw_bench_cache`` under a
name made of its parameters, so later runs reuse it.
"""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

from bench._harness import report, time_call
from core.media import VideoReader, write_video

LONG_N, LONG_SIZE, LONG_FPS, LONG_GOP = 34_000, 256, 25, 25
CACHE = Path(tempfile.gettempdir()) / "tfw_bench_cache"


def synthetic_frames(n: int, size: int, seed: int = 0):
    """``n`` (size, size, 3) uint8 frames: a smooth textured scene panning slowly, a bright
    block that moves with the frame index, and a little noise (so the encoder has work)."""
    rng = np.random.default_rng(seed)
    big = 2 * size
    yy, xx = np.mgrid[:big, :big].astype(np.float32) / big
    scene = np.stack([128 + 100 * np.sin(6.3 * xx + 2 * yy), 128 + 90 * np.cos(5 * yy * xx * 3),
                      128 + 80 * np.sin(9 * (xx - yy))], axis=-1)
    scene = np.clip(scene + rng.normal(0, 6, scene.shape), 0, 255).astype(np.uint8)
    for i in range(n):
        ox = int((size / 2) * (1 + np.sin(i / 40.0)))
        oy = int((size / 2) * (1 + np.cos(i / 53.0)))
        f = scene[oy:oy + size, ox:ox + size].copy()
        bx, by = (i * 7) % (size - 32), (i * 3) % (size - 32)
        f[by:by + 32, bx:bx + 32] = 255
        yield f


def long_video() -> Path:
    """The cached 34,000-frame benchmark video (built on first use, atomically)."""
    CACHE.mkdir(parents=True, exist_ok=True)
    path = CACHE / f"long_{LONG_N}f_{LONG_SIZE}px_{LONG_FPS}fps_g{LONG_GOP}_v1.mp4"
    if not path.exists():
        t0 = time.perf_counter()
        write_video(path, synthetic_frames(LONG_N, LONG_SIZE), LONG_FPS,
                    keyframe_interval=LONG_GOP, n_frames=LONG_N)
        print(f"# built {path} in {time.perf_counter() - t0:.1f} s", flush=True)
    return path


def main() -> None:
    rng = np.random.default_rng(1)
    tmp = Path(tempfile.mkdtemp(prefix="tfw_bench_video_"))

    # --- encode 256x256 with audio ----------------------------------------------------------
    n_enc, rate = 250, 16000
    frames = list(synthetic_frames(n_enc, 256, seed=2))
    t = np.arange(int(n_enc / 25 * rate)) / rate
    tone = (0.4 * np.sin(2 * np.pi * 220 * t)).astype(np.float32)
    out = tmp / "enc.mp4"
    secs = time_call(lambda: write_video(out, frames, 25, audio=tone, audio_rate=rate),
                     runs=7, warmup=1)
    report("encode_256", [s / n_enc for s in secs], n_frames=n_enc, size="256x256",
           audio="16 kHz mono AAC", preset="veryfast", crf=18, file_kb=out.stat().st_size // 1024)

    # --- random access in a long video -----------------------------------------------------
    path = long_video()
    opens = []
    for _ in range(3):
        t0 = time.perf_counter()
        VideoReader(path).close()
        opens.append(time.perf_counter() - t0)
    report("open_long", opens, n_frames=LONG_N)

    with VideoReader(path) as reader:
        n = len(reader)
        assert n == LONG_N, (n, LONG_N)
        idx = iter(rng.integers(0, n, 10_000).tolist())
        seeks = time_call(lambda: reader.frame(next(idx)), runs=300, warmup=5)

        n_seq = 1000
        start = int(rng.integers(0, n - n_seq))
        reader.frame(start)  # position the decoder; the timed part is purely sequential

        def sequential():
            for _ in reader.iter_frames(start + 1, start + 1 + n_seq):
                pass

        seq = [s / n_seq for s in time_call(sequential, runs=3, warmup=0)]
    seq_ms = float(np.median(seq)) * 1e3
    report("random_seek_long", seeks, n_frames=LONG_N, size=f"{LONG_SIZE}x{LONG_SIZE}",
           keyframe_interval=LONG_GOP, goal_ms=50,
           p95_ms=round(float(np.percentile(seeks, 95)) * 1e3, 3),
           ratio_vs_sequential=round(float(np.median(seeks)) * 1e3 / seq_ms, 2))
    report("sequential_decode", seq, n_frames=n_seq, size=f"{LONG_SIZE}x{LONG_SIZE}")

    for f in tmp.iterdir():
        f.unlink()
    os.rmdir(tmp)


if __name__ == "__main__":
    main()
