"""Automatic landmark proposals (dlib's detector and 68-point predictor) on real GRID frames
(GRID corpus, speaker s1, CC BY 4.0): stored as their own kind until accepted, accepted ones
train, and the workbench says why when dlib is not installed."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from core.shape import proposals_available
from core.store import Project, find_recordings, import_recordings, spanning_frames
from workbench.cli import main as cli_main

GRID = Path(__file__).resolve().parents[1] / "sample_data" / "grid-s1"
needs_dlib = pytest.mark.skipif(not proposals_available()[0], reason=proposals_available()[1])


@pytest.fixture(scope="module")
def project_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("prop") / "p"
    recs = [r for r in find_recordings([GRID]) if r.name in ("bbaf3s", "bbal7s", "lgaz8p")]
    with Project.create(d) as p:
        import_recordings(p, recs, talker="s1", workers=1)
    return d


def test_spanning_frames_visit_every_recording_in_proportion():
    class M:
        def __init__(self, name, n):
            self.name, self.n_frames = name, n
    media = [M("a", 100), M("b", 300), M("c", 100)]
    picks = spanning_frames(media, 10)
    assert [m.name for m, _ in picks].count("b") == 6 and len(picks) == 10
    assert all(0 <= f < m.n_frames for m, f in picks)
    assert spanning_frames(media, 0) == [] and len(spanning_frames(media, 10**6)) == 500


@needs_dlib
def test_proposals_are_detected_then_accepted_and_train(project_dir, capsys):
    assert cli_main(["propose", str(project_dir), "--frames", "4", "-q"]) == 0
    assert "4 frames stored as proposals (detected)" in capsys.readouterr().out
    with Project.open(project_dir) as p:
        rows = list(p.iter_landmarks(kind="detected"))
        assert len(rows) == 4 and not any(len(p.annotated_frames(m.id)) for m in p.media())
        r = rows[0]
        assert r.provenance == "detected" and r.source.startswith("dlib:box=")
        # a face about 100 px wide in a 360x288 frame; the mouth below the eyes, inside the jaw
        pts = r.points
        assert 70 < np.ptp(pts[:17, 0]) < 160 and pts[48:68, 1].min() > pts[36:48, 1].max()
        assert pts[:17, 0].min() < pts[48:68, 0].min() and pts[48:68, 0].max() < pts[:17, 0].max()
        from core.store import accept_proposal
        m = p.get_media(r.media_id)
        assert accept_proposal(p, m, r.frame)
        assert p.get_landmarks(m, r.frame).provenance == "accepted"
        from core.shape import get_scheme, project_training_data
        images, shapes, names, _ = project_training_data(p, get_scheme("ibug68"), source=None)
        assert names == [f"{m.name}:{r.frame}"] and np.array_equal(shapes[0], r.points)
    assert cli_main(["propose", str(project_dir), "--frames", "4", "--accept", "-q"]) == 0
    assert "1 user annotations kept" in capsys.readouterr().out     # the accepted one stays
    assert cli_main(["propose", str(project_dir), "--media", "bbaf3s", "--frame", "1",
                     "--frame", "75", "-q"]) == 0
    with Project.open(project_dir) as p:
        assert {0, 74} <= set(p.annotated_frames("bbaf3s", "detected").tolist())
    assert cli_main(["propose", str(project_dir), "--media", "bbaf3s", "--frame", "76"]) == 2
    assert "no frame 76 (it has frames 1 to 75)" in capsys.readouterr().err


def test_without_dlib_the_command_says_how_to_install(project_dir, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "dlib", None)          # import dlib -> ImportError
    ok, why = proposals_available()
    assert not ok and "dlib" in why and "pip install dlib-bin" in why
    assert cli_main(["propose", str(project_dir)]) == 2
    assert "pip install dlib-bin face-recognition-models" in capsys.readouterr().err


@needs_dlib
def test_proposal_on_a_grid_frame_is_near_hand_placed_points():
    """dlib's proposal on GRID bbaf3s frame 0 against 68 points placed by hand on 8-13x crops
    (tests/data/grid_bbaf3s_f0.pts): measured 2.3 px mean, 1.9 px on the lips, 6.3 px at worst
    (a face ~100 px wide). Bounds with room for dlib versions: 3.5 px mean, 3 px on the lips,
    10 px at worst; a proposal off by a feature (15-25 px) fails."""
    from core.media import VideoReader
    from core.shape import LandmarkProposer, read_pts

    hand = read_pts(Path(__file__).parent / "data" / "grid_bbaf3s_f0.pts")
    with VideoReader(GRID / "bbaf3s.mpg") as r:
        p = LandmarkProposer().best(r.frame(0))
    e = np.linalg.norm(p.points - hand, axis=1)
    assert e.mean() < 3.5 and e[48:68].mean() < 3.0 and e.max() < 10.0
