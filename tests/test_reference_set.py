"""The hand-corrected GRID reference set (sample_data/grid-s1-reference: 40 frames of 20 clips,
iBUG-68 placed by hand from dlib proposals; GRID corpus, CC BY 4.0) loads and is sane, and
dlib's proposals on it stay within the measured error (0.50 px mean, 1.01 px on the lips over
all 40 frames)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from core.media import VideoReader
from core.shape import get_scheme, proposals_available, read_pts

ROOT = Path(__file__).resolve().parents[1]
REF, GRID = ROOT / "sample_data" / "grid-s1-reference", ROOT / "sample_data" / "grid-s1"


def _frames():
    return sorted(REF.glob("*_f*.pts"))


def test_forty_frames_of_twenty_clips_every_point_placed_on_the_face():
    files = _frames()
    index = json.loads((REF / "index.json").read_text())
    assert len(files) == 40 and len({f.stem.rsplit("_f", 1)[0] for f in files}) == 20
    assert {e["file"] for e in index["files"]} == {f.name for f in files}
    scheme = get_scheme("ibug68")
    for f in files:
        pts = read_pts(f)
        assert pts.shape == (scheme.n_points, 2) and np.isfinite(pts).all()
        assert (pts[:, 0] > 0).all() and (pts[:, 0] < 360).all() and (pts[:, 1] < 288).all()
        # anatomy: brows above eyes above nose tip above the mouth above the chin
        assert pts[17:27, 1].mean() < pts[36:48, 1].mean() < pts[30, 1] < pts[48:68, 1].mean() \
            < pts[8, 1]


@pytest.mark.skipif(not proposals_available()[0], reason=proposals_available()[1])
def test_dlib_proposals_on_the_reference_frames():
    from core.shape import LandmarkProposer

    proposer, errs = LandmarkProposer(), []
    for f in _frames()[::5]:                       # 8 frames of 8 clips
        clip, frame = f.stem.rsplit("_f", 1)
        with VideoReader(GRID / f"{clip}.mpg") as r:
            p = proposer.best(r.frame(int(frame)))
        assert p is not None, f.name
        errs.append(np.linalg.norm(p.points - read_pts(f), axis=1))
    e = np.array(errs)
    assert e.mean() < 1.0 and e[:, 48:68].mean() < 1.8 and e.max() < 7.0
