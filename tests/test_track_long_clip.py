"""Tracking one long clip stores its work chunk by chunk (issue 25, point 3): ``workbench
track`` with its default settings on a 450-frame clip (six GRID s1 sentences one after the
other) is SIGKILLed after its first stored chunks; what was stored is kept, the run started
again tracks only the rest, continuing from the last stored fit, and every frame ends tracked
by exactly one track row. (Before, a task was a whole clip of up to 1,500 frames: a kill at 53%
of a 900-frame clip kept nothing of it.)

Clips: sample_data/grid-s1 (GRID corpus, Cooke et al. 2006, CC BY 4.0); the model: the 16
hand-corrected reference frames of 8 of them (sample_data/grid-s1-reference).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from core.media.video import VideoReader, write_video
from core.model import FaceModel
from core.shape import get_scheme, project_training_data, read_pts
from core.store import Project
from core.tracking import TrackSettings, load_track
from core.tracking.tracks import store_chunks
from workbench.cli import main as cli_main

ROOT = Path(__file__).resolve().parents[1]
CLIPS, REF = ROOT / "sample_data" / "grid-s1", ROOT / "sample_data" / "grid-s1-reference"
TRAIN = ["bbal7s", "bbas2p", "bgbbzn", "bwaa1s", "bwbn4p", "bwim6p", "lbid2n", "lbij6n"]
LONG = ["bbaf3s", "bbizzn", "lrarzn", "lgaz8p", "pbio5s", "lgbg1a"]  # 6 x 75 frames


def test_store_chunks_cut_a_task_into_chunks_of_about_125_frames():
    s = TrackSettings()
    assert store_chunks(0, 900, [], s) == [(0, 125), (125, 250), (250, 375), (375, 500),
                                           (500, 625), (625, 750), (750, 900)]
    assert store_chunks(0, 75, [], s) == [(0, 75)]               # a GRID clip: one chunk
    assert store_chunks(0, 100, [], TrackSettings(chunk_frames=25)) == [
        (0, 25), (25, 50), (50, 75), (75, 100)]


@pytest.fixture(scope="module")
def project(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("long") / "project"
    frames = []
    for c in LONG:
        with VideoReader(CLIPS / f"{c}.mpg") as r:
            frames += list(r.iter_frames())
    long_clip = d.parent / "long.mp4"
    write_video(long_clip, frames, 25)
    with Project.create(d) as p:
        for c in TRAIN:
            p.add_video(CLIPS / f"{c}.mpg", c, attributes={"source": "s1", "recording": True})
        p.add_video(long_clip, "long", attributes={"source": "s1", "recording": True})
        p.set_many_landmarks([(c, int(f.stem.split("_f")[1]), read_pts(f)) for c in TRAIN
                              for f in sorted(REF.glob(f"{c}_f*.pts"))], provenance="manual")
        scheme = get_scheme("ibug68")
        images, shapes, names, _ = project_training_data(p, scheme, source="s1")
        p.add_model(FaceModel.train(images, shapes, scheme=scheme, names=names), "ref-16")
    return d


def _rows(d: Path) -> list[tuple[int, int]]:
    with Project.open(d) as p:
        return sorted((t.settings["start"], t.settings["stop"]) for t in p.tracks("long"))


def test_a_kill_mid_clip_keeps_the_stored_chunks_and_the_rerun_resumes(project, capsys):
    n = len(LONG) * 75
    cmd = [sys.executable, "-m", "workbench", "track", str(project), "--media", "long",
           "--workers", "1", "-q"]
    proc = subprocess.Popen(cmd, cwd=ROOT, start_new_session=True, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    t0, rows = time.monotonic(), []
    while not rows and proc.poll() is None and time.monotonic() - t0 < 180:
        time.sleep(0.05)
        rows = _rows(project)
    os.killpg(proc.pid, signal.SIGKILL)
    out = proc.communicate()[0]
    assert "0 media done, 1 chunks to go: 450 frames of 1 media" in out, out
    rows = _rows(project)
    assert rows and rows[0][0] == 0 and rows[-1][1] < n, rows       # killed mid-clip
    assert all(b - a <= 190 for a, b in rows), rows                # stored chunk by chunk
    kept = rows[-1][1]
    with Project.open(project) as p:                                # its fits are kept
        assert p.annotated_frames("long", "predicted").tolist() == list(range(kept))
    rc = cli_main(["track", str(project), "--media", "long", "-q", "--json"])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    assert f"0 media done, 1 chunks to go (1 partly): {n - kept} frames" in cap.err, cap.err
    rows = _rows(project)
    cover = np.zeros(n, int)
    for a, b in rows:
        cover[a:b] += 1
    assert (cover == 1).all(), rows                                 # every frame once
    assert any(a == kept for a, _ in rows)                          # resumed where it stopped
    with Project.open(project) as p:
        a = load_track(p, "long")
        assert np.array_equal(a["frames"], np.arange(n)) and np.isfinite(a["landmarks"]).all()
        first = p.get_landmarks("long", kept, "predicted").points   # continued from kept - 1
        before = p.get_landmarks("long", kept - 1, "predicted").points
    assert np.abs(first - before).mean() < 5.0
