"""A codebook from an imported talker's *tracked* landmarks (the paper's workflow, on GRID
clips, CC BY 4.0): import, accepted proposals, train, track, split, codebook, all through the
command line; held-out sentences are projected but never observed."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from core.shape import proposals_available, read_pts
from core.store import Project
from core.synthesis import Codebook
from workbench.cli import main as cli_main

GRID = Path(__file__).resolve().parents[1] / "sample_data" / "grid-s1"
CLIPS = ("bbaf3s", "bbal7s", "bwbn4p", "lgaz8p", "pbio5s", "sbba9s")


@pytest.mark.skipif(not proposals_available()[0], reason=proposals_available()[1])
def test_codebook_of_an_imported_talker_from_its_tracks(tmp_path, capsys):
    rec = tmp_path / "s1"
    rec.mkdir()
    for c in CLIPS:
        shutil.copy(GRID / f"{c}.mpg", rec)
        shutil.copy(GRID / f"{c}.align", rec)
    p = str(tmp_path / "p")
    assert cli_main(["import", p, str(rec), "-q"]) == 0              # talker: the folder, s1
    assert cli_main(["propose", p, "--talker", "s1", "--frames", "18", "--accept", "-q"]) == 0
    assert cli_main(["train", p, "--talker", "s1", "-q"]) == 0
    assert cli_main(["track", p, "-q", *sum((["--media", c] for c in CLIPS), [])]) == 0
    assert cli_main(["split", p, "--talker", "s1", "--held-out", "0.2"]) == 0
    capsys.readouterr()
    # before tracking everything, a talker without tracks would be refused; here all are tracked
    assert cli_main(["codebook", p, "--talker", "s1", "--json", "-q"]) == 0
    cb = Codebook.load(Path(p) / "codebook.npz")
    with Project.open(p) as store:
        held = {m.name for m in store.media() if m.attributes.get("split") == "test"}
    assert len(held) == 1 and set(cb.sentences) == set(CLIPS)
    assert cb.settings["landmarks_source"] == "tracked" and cb.settings["talker"] == "s1"
    assert not held & set(cb.observations.sentence.tolist())         # never observed
    train = [sid for sid, sp in zip(cb.sentences, cb.splits) if sp == "train"]
    assert len(train) == 5 and {"B", "P"} <= set(cb.phonemes)
    assert len(cb.observations.phone) == sum(len(cb.alignments[sid].phones) for sid in train)
    # the tracked frames were projected: the parameter trajectories move with the speech
    t = cb.trajectories["bbaf3s"]
    assert np.ptp(t.values[:, 0]) > 0.5 * cb.scale[0]


def test_a_talker_without_tracks_is_refused_naming_why(tmp_path, capsys):
    p = str(tmp_path / "p")
    assert cli_main(["import", p, str(GRID / "bbaf3s.mpg"), "--talker", "s1", "-q"]) == 0
    ref = Path(__file__).resolve().parents[1] / "sample_data" / "grid-s1-reference"
    with Project.open(p) as store:       # two hand-placed frames: a model, but no track
        store.set_landmarks("bbaf3s", 18, read_pts(ref / "bbaf3s_f018.pts"))
        store.set_landmarks("bbaf3s", 35, read_pts(ref / "bbaf3s_f035.pts"))
    assert cli_main(["train", p, "--talker", "s1", "-q"]) == 0
    capsys.readouterr()
    assert cli_main(["codebook", p, "--talker", "s1"]) == 2
    err = capsys.readouterr().err
    assert "no training sentence" in err and "bbaf3s (not tracked; track it)" in err
