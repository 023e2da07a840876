"""The review loop on real video: the carphone clip, a model from its five hand-annotated frames.

* The tracker follows the tilted, open-mouthed head (frames 85-118) because failed project-out
  fits are retried with the simultaneous algorithm; without the retry most of them fail.
* One reviewer's correction (frame 110, ``sample_data/carphone/review``) promoted to training,
  a retrained model and a re-track bring the lips of frames 104 and 113 (held out, placed by
  hand) closer.
"""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from core.sample import build_sample
from core.shape import read_landmarks
from core.store import Project
from core.tracking import (CHECKS, FAILED, RETRIED, TrackSettings, learn_thresholds, load_track,
                           track_media)
from workbench.cli import main as cli_main

REVIEW = Path(__file__).resolve().parents[1] / "sample_data" / "carphone" / "review"
LIPS = slice(48, 68)


@pytest.fixture(scope="module")
def carphone(tmp_path_factory):
    """A project of the one-sentence sample with the carphone clip, a five-frame model of it,
    and the clip tracked with that model."""
    root = tmp_path_factory.mktemp("review") / "project"
    build_sample(root, seed=0, limit=1, n_annotated=3, workers=1)
    assert cli_main(["train", str(root), "--talker", "carphone", "--name", "five", "-q"]) == 0
    track_media(root, "carphone", model="five")
    return root


def _lip_error(landmarks, truth) -> float:
    return float(np.linalg.norm(landmarks[LIPS] - truth[LIPS], axis=1).mean())


def test_the_retry_follows_the_tilted_head_that_project_out_loses(carphone):
    with Project.open(carphone) as p:
        a = load_track(p, "carphone", model="five")
        tilted = (a["frames"] >= 85) & (a["frames"] < 119)
        assert not (a["flags"][tilted] & FAILED).any()
        assert (a["flags"][tilted] & RETRIED).any()            # the retry was needed ...
        assert ((a["flags"] & (CHECKS | FAILED)) != 0).sum() <= 3
        # project-out alone follows it too now: it failed on 27 of the 120 frames while the
        # fitter's per-vertex Jacobians were a plain mean over the triangles (a sliver's
        # affine threw the jaw off); weighted by the triangles' areas, it no longer does
        row = p.models()[-1]
        model = p.load_model(row)
        plain = TrackSettings(retry_algorithm=None)
        thr = learn_thresholds(model, p, settings=plain)
    d = carphone.parent / "plain"
    shutil.copytree(carphone, d)
    s = track_media(d, "carphone", model="five", settings=plain, thresholds=thr)
    assert s.flagged["failed"] <= 3


def test_one_promoted_correction_improves_the_frames_near_it(carphone):
    truth = {i: read_landmarks(REVIEW / f"frame_{i:04d}_lips.ljson") for i in (104, 113)}
    for t in truth.values():
        assert np.isfinite(t[LIPS]).all() and np.isnan(t[:48]).all()

    def errors(a):
        return {i: _lip_error(a["landmarks"][a["frames"] == i][0], t) for i, t in truth.items()}

    with Project.open(carphone) as p:
        before = errors(load_track(p, "carphone", model="five"))
        # the reviewer's correction of frame 110, stored as user landmarks (promoted)
        p.set_landmarks("carphone", 110, read_landmarks(REVIEW / "frame_0110.pts"),
                        provenance="corrected")
    assert cli_main(["train", str(carphone), "--talker", "carphone", "--name", "six", "-q"]) == 0
    with Project.open(carphone) as p:
        model = p.load_model(p.models()[-1])
        assert model.metadata["n_frames"] == 6 and "carphone:110" in model.metadata["frames"]
    track_media(carphone, "carphone", model="six")
    with Project.open(carphone) as p:
        a = load_track(p, "carphone", model="six")
        after = errors(a)
        # the correction itself is kept as it was given
        k = int(np.flatnonzero(a["frames"] == 110)[0])
        assert a["annotated"][k]
        np.testing.assert_allclose(a["landmarks"][k], read_landmarks(REVIEW / "frame_0110.pts"),
                                   atol=1e-4)
    # ~2.5 px and ~1.2 px before (the five frames have no open mouth), ~1.3 and ~0.65 after
    assert before[113] > 2.0 and after[113] < 0.65 * before[113]
    assert after[104] < 0.75 * before[104]
