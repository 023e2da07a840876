"""A real talker end to end (issue #13), on the 30 GRID s1 clips shipped in sample_data (GRID
corpus, Cooke et al. 2006, CC BY 4.0): import (alignments from the .align word times, 10% held
out), the hand-corrected reference frames as the user's annotations, train, track every frame,
the codebook from the tracks, synthesis composited into the talker's own video, evaluation on the
held-out sentences. All through the command line, as a user would."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from core.media import VideoReader, probe
from core.shape import read_pts
from core.store import Project
from core.synthesis import Codebook, synthesis_inputs
from workbench.cli import main as cli_main

ROOT = Path(__file__).resolve().parents[1]
GRID, REF = ROOT / "sample_data" / "grid-s1", ROOT / "sample_data" / "grid-s1-reference"


@pytest.fixture(scope="module")
def grid_project(tmp_path_factory):
    """The 30 clips imported as talker s1, the 40 reference frames as user landmarks (those
    of held-out clips are not used for training), a model, every frame tracked, the codebook."""
    d = tmp_path_factory.mktemp("real")
    rec = d / "s1"
    rec.mkdir()
    for f in GRID.glob("*.mpg"):
        shutil.copy(f, rec)
        shutil.copy(f.with_suffix(".align"), rec)
    p = d / "p"
    assert cli_main(["import", str(p), str(rec), "-q"]) == 0
    with Project.open(p) as store:
        for f in sorted(REF.glob("*_f*.pts")):
            clip, frame = f.stem.rsplit("_f", 1)
            store.set_landmarks(clip, int(frame), read_pts(f))
    assert cli_main(["train", str(p), "--talker", "s1", "-q"]) == 0
    assert cli_main(["track", str(p), "--workers", "2", "-q"]) == 0
    assert cli_main(["codebook", str(p), "-q"]) == 0     # the talker: the one annotated
    return p


def test_the_codebook_comes_from_the_tracks_and_pairs_the_bilabials(grid_project):
    cb = Codebook.load(grid_project / "codebook.npz")
    with Project.open(grid_project) as store:
        held = {m.name for m in store.media() if m.attributes.get("split") == "test"}
        trained = store.models()[-1].metadata["frames"]
    assert len(held) == 3 and len(cb.sentences) == 30
    assert cb.settings["landmarks_source"] == "tracked" and cb.settings["talker"] == "s1"
    assert not held & set(cb.observations.sentence.tolist())
    assert not held & {f.split(":")[0] for f in trained}        # held-out clips never train
    table = {row["phone"]: [c["phone"] for c in row["ranks"]] for row in cb.table(3)}
    # the paper's Table 1: the bilabials are each other's nearest
    assert {"P", "M"} & set(table["B"][:2]) and {"B", "M"} & set(table["P"][:2])


def test_a_held_out_sentence_is_synthesised_into_the_talkers_own_video(grid_project, tmp_path,
                                                                     capsys):
    cb = Codebook.load(grid_project / "codebook.npz")
    sid = next(s for s, sp in zip(cb.sentences, cb.splits) if sp == "test")
    words = " ".join(w.word for w in cb.alignments[sid].words if w.word not in ("sil", "sp"))
    out = tmp_path / "held.mp4"
    capsys.readouterr()
    assert cli_main(["synth", str(grid_project), "--text", words, "-o", str(out),
                     "--backdrop", sid, "--json", "-q"]) == 0
    summary = json.loads(capsys.readouterr().out)
    info = probe(out)
    assert info.has_audio and summary["backdrop"] == sid and info.width == 360
    with VideoReader(out) as r:
        synth = r.frame(10).astype(float)
    with VideoReader(GRID / f"{sid}.mpg") as r:
        orig = r.frame(10).astype(float)
    # head, hair and background are the talker's own frame; the face is synthesised
    assert np.abs(synth[:40] - orig[:40]).mean() < 6.0          # the top rows: background
    inputs = synthesis_inputs(grid_project)
    pose = cb.poses[sid][10]
    from core.synthesis import landmark_track
    lm = landmark_track(inputs.model, np.zeros((1, cb.n_shape)), pose[None])[0]
    x0, y0 = lm.min(axis=0).astype(int) + 8
    x1, y1 = lm.max(axis=0).astype(int) - 8
    assert synth[y0:y1, x0:x1].std() > 10                       # a face there, not black
    black = tmp_path / "black.mp4"
    assert cli_main(["synth", str(grid_project), "--text", words, "-o", str(black),
                     "--on-black", "-q"]) == 0
    with VideoReader(black) as r:
        assert r.frame(10)[:20].max() < 30                      # the face patch on black


def test_eval_on_the_held_out_sentences_against_the_baselines(grid_project, capsys):
    capsys.readouterr()
    assert cli_main(["eval", str(grid_project), "--n", "1", "3", "--json", "-q"]) == 0
    ev = json.loads(capsys.readouterr().out)
    rows = ev["rows"]
    assert ev["settings"]["held_out"] == 3 and set(ev["sentences"]) <= set(
        Codebook.load(grid_project / "codebook.npz").sentences)
    # unit selection beats random lip movement, even from 27 training sentences
    assert rows["N=3"]["rmse"] < rows["random"]["rmse"]
    assert rows["N=3"]["lm"] < rows["random"]["lm"] and rows["N=3"]["r"] > rows["random"]["r"]


def test_random_lip_movement_keeps_the_talkers_skin_still(grid_project):
    """The viewing tests' random condition on a real talker: random_baseline's shape with the
    appearance regressed on it. Random appearance modes made GRID s1's upper face drift in
    colour (a confound in a test of the dynamics); regressed, it drifts less than half as
    much (measured: 6.2 -> 3.0 grey levels on the 390-sentence project)."""
    from core.synthesis import render_frames, synthesis_inputs
    from core.synthesis.evaluation import random_baseline
    from core.synthesis.unit_selection import mean_pose
    from core.viewing import random_lips

    inputs = synthesis_inputs(grid_project)
    cb, model, k = inputs.codebook, inputs.model, inputs.codebook.n_shape
    old, new = random_baseline(cb, 60, 25.0, seed=3), random_lips(cb, 60, 25.0, seed=3)
    assert np.array_equal(old[:, :k], new[:, :k])          # the same lip movement

    def upper_face_drift(x):
        frames = np.stack(list(render_frames(model, x, n_shape=k, pose=mean_pose(cb),
                                             size=inputs.size))).astype(float)
        face = frames.sum(-1) > 30
        rows = np.nonzero(face.any(0).any(1))[0]
        face[:, rows[0] + int(0.45 * (rows[-1] - rows[0])):] = False   # above the nose
        return np.array([f[m].mean(0) for f, m in zip(frames, face)]).std(0).mean()
    assert upper_face_drift(new) < 0.6 * upper_face_drift(old)


def test_a_recordings_face_is_blended_with_what_its_sound_says(grid_project, tmp_path, capsys):
    """Issue 21's search + sound: the acoustic predictor chooses its sound weights on the
    sentences its early stopping held back (the least speech error of the grid, the phones
    alone among the candidates); eval gets the row; synth --audio with the transcript blends,
    --no-sound-blend does not, and the blend is (1 - w) search + w sound in the speech part."""
    from core.synthesis.acoustic import load_audio16k, predict_acoustic, project_acoustic
    from core.synthesis.methods import synthesize
    from core.synthesis.sound_blend import (SILENCE_WEIGHTS, SPEECH_WEIGHTS,
                                            blend_with_sound, frame_in_silence)
    from core.synthesis.unit_selection import _segments

    assert cli_main(["acoustic", str(grid_project), "--epochs", "3", "-q"]) == 0
    cb = Codebook.load(grid_project / "codebook.npz")
    acoustic, why = project_acoustic(grid_project, cb)
    snd = acoustic.info["sound"]
    assert why is None and snd["sentences"] == acoustic.info["validation_sentences"] >= 2
    assert snd["speech"] in SPEECH_WEIGHTS and snd["silence"] in SILENCE_WEIGHTS
    assert snd["mse"] <= snd["mse_phones_only"]

    sid = next(s for s, sp in zip(cb.sentences, cb.splits) if sp == "test")
    segs = _segments(cb.alignments[sid])
    res = synthesize(cb, segs, exclude_sentences=(sid,))
    x16 = load_audio16k(str(GRID / f"{sid}.mpg"))
    sp = cb.speech
    same = blend_with_sound(res, cb, acoustic, x16, rate=16000, weights=(0.0, 0.0))
    np.testing.assert_allclose(same.params, sp.speech_part(res.params), atol=1e-9)
    heard = blend_with_sound(res, cb, acoustic, x16, rate=16000, weights=(1.0, 1.0))
    np.testing.assert_allclose(sp.speech_coords(heard.params),
                               predict_acoustic(acoustic, x16, res.times), atol=1e-6)
    sil = frame_in_silence(segs, res.times)
    assert sil[0] and sil[-1] and not sil[len(sil) // 2]     # GRID: silence around the words

    capsys.readouterr()
    assert cli_main(["eval", str(grid_project), "--n", "3", "--json", "-q"]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert np.isfinite(rows["search + sound"]["r_open"])
    assert rows["search + sound"]["rmse"] != rows["search"]["rmse"]

    from core.media.video import read_audio, write_wav

    words = " ".join(w.word for w in cb.alignments[sid].words if w.word not in ("sil", "sp"))
    wav = tmp_path / f"{sid}.wav"
    write_wav(wav, *read_audio(str(GRID / f"{sid}.mpg")))
    csv = {}
    for flag in ([], ["--no-sound-blend"]):
        out, csv[bool(flag)] = tmp_path / f"s{len(flag)}.mp4", tmp_path / f"s{len(flag)}.csv"
        assert cli_main(["synth", str(grid_project), "--audio", str(wav),
                         "--transcript", words, "-o", str(out), "--on-black",
                         "--csv", str(csv[bool(flag)]), "--json", "-q", *flag]) == 0
        notes = json.loads(capsys.readouterr().out)["notes"]
        assert any("blended with the recording's sound" in n for n in notes) == (not flag)
    blended, phones_only = (np.loadtxt(csv[k], delimiter=",", skiprows=1) for k in (False, True))
    assert blended.shape == phones_only.shape and not np.allclose(blended, phones_only)
