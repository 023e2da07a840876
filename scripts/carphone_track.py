"""Figures of the carphone review loop (README): track, correct one frame, retrain, re-track.

Run from the repository root: ``python scripts/carphone_track.py [OUT_DIR]`` (default
``docs``). Builds a one-sentence sample project with the carphone clip in a temporary folder,
trains a model on the clip's five hand-annotated frames (``workbench train --talker
carphone``), tracks the clip, then promotes the reviewer's correction of frame 110
(``sample_data/carphone/review/frame_0110.pts``) to the training set, retrains and re-tracks.
Writes ``carphone_track.png`` (the first track) and ``carphone_review.png`` (frames 104-116 before
and after the correction) and prints JSON: flags of both tracks, the lip error at frames 104
and 113 against their hand-placed lips (``frame_0104_lips.ljson``, ``frame_0113_lips.ljson``),
and tracking speed.
"""
from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from core.media import VideoReader  # noqa: E402
from core.sample import build_sample  # noqa: E402
from core.shape import get_scheme  # noqa: E402
from core.shape import read_landmarks  # noqa: E402
from core.store import Project  # noqa: E402
from core.tracking import CHECKS, FAILED, load_track, track_media  # noqa: E402
from workbench.cli import main as cli_main  # noqa: E402

REVIEW = ROOT / "sample_data" / "carphone" / "review"
CLOSED = ("eye_right", "eye_left", "outer_lip", "inner_lip")
FONT = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf"


def _tile(frame: np.ndarray, pts: np.ndarray | None, label: str, scale: int = 3,
          colour=(80, 220, 255)) -> Image.Image:
    im = Image.fromarray(frame).resize((frame.shape[1] * scale, frame.shape[0] * scale),
                                       Image.LANCZOS)
    d = ImageDraw.Draw(im)
    if pts is not None:
        P = (np.asarray(pts) + 0.5) * scale - 0.5
        for name, idx in get_scheme("ibug68").groups.items():
            line = [tuple(P[i]) for i in idx] + ([tuple(P[idx[0]])] if name in CLOSED else [])
            d.line(line, fill=colour, width=2)
        for x, y in P:
            d.ellipse((x - 2.5, y - 2.5, x + 2.5, y + 2.5), fill=(255, 200, 0))
    try:
        font = ImageFont.truetype(FONT, 18)
    except OSError:
        font = ImageFont.load_default()
    d.text((8, 6), label, fill=(255, 255, 255), font=font, stroke_width=2, stroke_fill=(0, 0, 0))
    return im


def _grid(tiles: list[Image.Image], cols: int) -> Image.Image:
    w, h = tiles[0].size
    rows = -(-len(tiles) // cols)
    out = Image.new("RGB", (w * cols, h * rows), (20, 20, 20))
    for k, t in enumerate(tiles):
        out.paste(t, ((k % cols) * w, (k // cols) * h))
    return out


def _summary(arrays) -> dict:
    flags = arrays["flags"].astype(int)
    return {"frames": int(len(flags)), "flagged_for_review": int(((flags & (CHECKS | FAILED)) != 0).sum()),
            "failed": int(((flags & FAILED) != 0).sum()), "retried": int(((flags & 32) != 0).sum())}


def main(out_dir: str = "docs") -> None:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    truth = {i: read_landmarks(REVIEW / f"frame_{i:04d}_lips.ljson") for i in (104, 113)}
    correction = read_landmarks(REVIEW / "frame_0110.pts")
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "project"
        build_sample(root, seed=0, limit=1, n_annotated=3, workers=1)
        cli_main(["train", str(root), "--talker", "carphone", "--name", "five", "-q"])
        s5 = track_media(root, "carphone", model="five")
        with Project.open(root) as p:
            a5 = load_track(p, "carphone", model="five")
            p.set_landmarks("carphone", 110, correction, provenance="corrected")
            video = p.directory / p.get_media("carphone").path
        cli_main(["train", str(root), "--talker", "carphone", "--name", "six", "-q"])
        s6 = track_media(root, "carphone", model="six")
        with Project.open(root) as p:
            a6 = load_track(p, "carphone", model="six")
        with VideoReader(video) as r:
            frames = {i: r.frame(i) for i in range(len(r))}
    lips = slice(48, 68)

    def lip_err(a):
        out = {}
        for i, t in truth.items():
            k = int(np.flatnonzero(a["frames"] == i)[0])
            out[str(i)] = round(float(np.linalg.norm(a["landmarks"][k][lips] - t[lips],
                                                     axis=1).mean()), 3)
        return out

    picks = (10, 30, 50, 70, 90, 110)
    _grid([_tile(frames[i], a5["landmarks"][i], f"frame {i}") for i in picks], 3).save(
        out / "carphone_track.png")
    review = (104, 110, 113, 116)
    tiles = [_tile(frames[i], a5["landmarks"][i], f"{i}: 5 annotated") for i in review]
    tiles += [_tile(frames[i], a6["landmarks"][i], f"{i}: + corrected 110", colour=(120, 255, 120))
              for i in review]
    _grid(tiles, 4).save(out / "carphone_review.png")
    print(json.dumps({"five_frames": dict(_summary(a5), fps=round(s5.fps, 1),
                                          lip_error_px=lip_err(a5)),
                      "after_correction": dict(_summary(a6), fps=round(s6.fps, 1),
                                               lip_error_px=lip_err(a6)),
                      "figures": [str(out / "carphone_track.png"), str(out / "carphone_review.png")]},
                     indent=1))


if __name__ == "__main__":
    main(*sys.argv[1:2])
