"""The held-out split of a talker's recordings: stored per media, reproducible from its seed,
stable when recordings are added, refused for an unknown talker."""
from __future__ import annotations

import pytest

from core.store import Project, assign_split
from workbench.cli import main as cli_main


def _project(d, names, talker="s1"):
    p = Project.create(d)
    for n in names:
        p.add_media_record(n, kind="video", path=d / f"{n}.mpg", n_frames=75, fps=25.0,
                           width=360, height=288, attributes={"source": talker})
    return p


def test_ten_percent_held_out_reproducibly_and_stably(tmp_path):
    names = [f"c{i:02d}" for i in range(20)]
    with _project(tmp_path / "a", names) as a, _project(tmp_path / "b", names) as b:
        sa, sb = assign_split(a, "s1"), assign_split(b, "s1")
        assert len(sa.test) == 2 and len(sa.train) == 18 and sa.test == sb.test  # same seed
        assert {m.attributes["split"] for m in a.media()} == {"train", "test"}
        assert assign_split(a, "s1", seed=5).test == sa.test         # kept without --reset
        assert assign_split(a, "s1", seed=5, reset=True).test != sa.test
        before = assign_split(b, "s1").test
        for n in ("x1", "x2", "x3", "x4", "x5", "x6", "x7", "x8", "x9", "x10"):
            b.add_media_record(n, kind="video", path=tmp_path / f"{n}.mpg", n_frames=75,
                               attributes={"source": "s1"})
        after = assign_split(b, "s1")
        assert set(before) <= set(after.test) and len(after.test) == 3   # 10% of 30
        assert after.newly_assigned == 10
    with pytest.raises(ValueError, match="no media of talker 'nobody'"):
        with Project.open(tmp_path / "a") as a:
            assign_split(a, "nobody")


def test_cli_split_and_media_listing(tmp_path, capsys):
    _project(tmp_path / "p", [f"c{i}" for i in range(5)]).close()
    assert cli_main(["split", str(tmp_path / "p"), "--talker", "s1", "--held-out", "0.2"]) == 0
    out = capsys.readouterr().out
    assert "talker s1: 4 train, 1 held out (5 newly assigned)" in out
    assert cli_main(["media", str(tmp_path / "p")]) == 0
    listing = capsys.readouterr().out
    assert listing.count(" train ") == 4 and listing.count(" test ") == 1
    assert cli_main(["split", str(tmp_path / "p"), "--talker", "s1", "--held-out", "1.5"]) == 2
    assert "held-out share must be in [0, 1)" in capsys.readouterr().err
