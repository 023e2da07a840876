"""Retraining does not silently orphan the other tracks (issue 25, points 2 and 3): every track
names its model; after a second model tracks one clip the others are *stale*, the Track view
says so, the codebook lists what it left out and why (structured, in its settings) and the
command line says "tracked by an older model (id 1); re-track" instead of "tracked landmarks
missing"; Track all... (qtbot clicks) re-tracks the stale ones in worker processes with
progress per clip, and Cancel keeps what was stored.

Clips: sample_data/grid-s1 (GRID corpus, Cooke et al. 2006, CC BY 4.0); models from the hand-
corrected reference frames (sample_data/grid-s1-reference).
"""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from PySide6 import QtCore

from core.model import FaceModel
from core.shape import get_scheme, project_training_data, read_pts
from core.store import Project, find_recordings, import_recordings
from core.store.provenance import left_out_recordings, track_states
from core.synthesis.talker_codebook import build_talker_codebook
from core.tracking import run_batch, track_media
from workbench.cli import main as cli_main

ROOT = Path(__file__).resolve().parents[1]
CLIPS, REF = ROOT / "sample_data" / "grid-s1", ROOT / "sample_data" / "grid-s1-reference"
TRAIN = ["bbal7s", "bbas2p", "bgbbzn", "bwaa1s", "bwbn4p", "bwim6p", "lbid2n", "lbij6n"]
SPEECH = ["bbaf3s", "bbizzn", "lrarzn"]


def _model(p, skip=()):
    scheme = get_scheme("ibug68")
    images, shapes, names, _ = project_training_data(p, scheme, source="s1")
    keep = [i for i, n in enumerate(names) if not any(n.startswith(s) for s in skip)]
    return FaceModel.train([images[i] for i in keep], [shapes[i] for i in keep], scheme=scheme,
                           names=[names[i] for i in keep])


@pytest.fixture(scope="module")
def retrained(tmp_path_factory) -> Path:
    """Model 1 tracked the three clips; model 2 (a retrained one) only bbaf3s."""
    d = tmp_path_factory.mktemp("prov") / "project"
    rec = d.parent / "rec"
    rec.mkdir()
    for c in SPEECH:
        shutil.copy(CLIPS / f"{c}.mpg", rec)
        shutil.copy(CLIPS / f"{c}.align", rec)
    with Project.create(d) as p:
        for c in TRAIN:
            p.add_video(CLIPS / f"{c}.mpg", c, attributes={"source": "s1", "recording": True})
        report = import_recordings(p, find_recordings([rec]), talker="s1", workers=2,
                                   held_out=0.0)
        assert not report.failed
        p.set_media_attributes("lrarzn", split="test")
        p.set_many_landmarks([(c, int(f.stem.split("_f")[1]), read_pts(f)) for c in TRAIN
                              for f in sorted(REF.glob(f"{c}_f*.pts"))], provenance="manual")
        p.add_model(_model(p), "first")
    run_batch(d, media=SPEECH, model="first", workers=1)
    with Project.open(d) as p:
        p.add_model(_model(p, skip=("lbij6n",)), "retrained")
    track_media(d, "bbaf3s", model="retrained")
    return d


def test_tracks_of_the_older_model_are_stale_and_the_codebook_says_why(retrained, capsys):
    with Project.open(retrained) as p:
        first, second = (m.id for m in p.models())
        st = track_states(p, second)
        assert st["bbaf3s"].state == "current"
        assert st["bbizzn"].state == "stale" and st["bbizzn"].others == {first: 75}
        assert st["bbizzn"].describe() == f"tracked by an older model (id {first}); re-track"
        assert st["bbal7s"].state == "untracked"
        assert {t.model_id for t in p.tracks("bbizzn")} == {first}     # tracks name models
        out = {x.name: x for x in left_out_recordings(p, "s1", second)}
        assert out["bbizzn"].reason == "stale" and out["bbizzn"].retrack
        assert out["bbizzn"].message == f"tracked by an older model (id {first}); re-track"
        assert out["bbal7s"].reason == "no alignment" and "bbaf3s" not in out
        cb = build_talker_codebook(p, "s1")
    left = {x["name"]: x for x in cb.settings["left_out"]}
    assert left["bbizzn"]["reason"] == "stale" and left["lrarzn"]["reason"] == "stale"
    assert left["bbal7s"]["reason"] == "no alignment"
    assert cb.sentences == ["bbaf3s"]
    assert cli_main(["codebook", str(retrained), "--talker", "s1"]) == 0
    text = capsys.readouterr().out
    assert f"bbizzn (tracked by an older model (id {first}); re-track)" in text
    assert "landmarks missing" not in text


def test_the_track_view_marks_stale_and_track_all_retracks_them(retrained, tmp_path, qtbot,
                                                                 open_window):
    d = tmp_path / "p"
    shutil.copytree(retrained, d)
    win = open_window(d)
    win.tabs.setCurrentWidget(win.views["Track"])
    view, s = win.views["Track"], win.session
    s.set_media(s.project.get_media("bbizzn"))
    qtbot.waitUntil(lambda: view.summary.text().startswith("Stale: "), timeout=10000)
    assert "tracked by an older model (id 1); re-track" in view.summary.text()
    dlg = view.track_all(["bbizzn", "lrarzn"])
    assert dlg.checked() == ["bbizzn", "lrarzn"]
    qtbot.mouseClick(dlg.stale_button, QtCore.Qt.MouseButton.LeftButton)
    assert set(dlg.checked()) == set(TRAIN) | {"bbizzn", "lrarzn"}    # stale or untracked
    # Cancel: a run over the untracked clips stops, keeping what it stored
    dlg.choose("all")
    with qtbot.waitSignal(dlg.chunk, timeout=180000):
        qtbot.mouseClick(dlg.track_button, QtCore.Qt.MouseButton.LeftButton)
    qtbot.mouseClick(dlg.jobs.cancel_button, QtCore.Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: not dlg.jobs.busy(), timeout=180000)
    assert dlg.summary.text().startswith("Tracking cancelled: every stored chunk is kept")
    states = track_states(s.project, 2)
    assert 1 <= sum(x.state == "current" for x in states.values()) < len(states)
    # the two stale ones, progress per clip
    qtbot.mouseClick(dlg.selected_button, QtCore.Qt.MouseButton.LeftButton)
    assert dlg.checked() == ["bbizzn", "lrarzn"]
    with qtbot.waitSignal(dlg.tracked, timeout=180000) as sig:
        qtbot.mouseClick(dlg.track_button, QtCore.Qt.MouseButton.LeftButton)
    row = {dlg.table.item(i, 0).text(): i for i in range(dlg.table.rowCount())}
    for name in ("bbizzn", "lrarzn"):
        assert dlg.table.item(row[name], 2).text() in ("done",)
        assert dlg.table.item(row[name], 1).text() == "tracked by the current model (id 2)"
    assert sig.args[0]["errors"] == []
    assert track_states(s.project, 2)["bbizzn"].state == "current"
    qtbot.waitUntil(lambda: not view.summary.text().startswith("Stale"), timeout=10000)
