"""core.store.check / ``workbench check``: damage is found and named, orphans are pruned."""
from __future__ import annotations

import json
import os
import shutil
import sqlite3
import time

import numpy as np
import pytest

from core.sample import carphone_path
from core.store import Project, check_project
from workbench.cli import main as cli_main


@pytest.fixture
def project(tmp_path):
    d = tmp_path / "p"
    with Project.create(d) as p:
        video = d / "clip.mp4"
        shutil.copyfile(carphone_path(), video)
        p.add_video(video, name="clip")
        p.add_track("clip", {"frames": np.arange(3), "landmarks": np.zeros((3, 68, 2))})
        p.add_codebook("cb", {"x": np.ones(4)})
    return d


def _age(path, seconds):
    t = time.time() - seconds
    os.utime(path, (t, t))


def test_a_sound_project_is_ok(project):
    with Project.open(project) as p:
        r = check_project(p)
    assert r.ok and r.referenced == 2 and r.verified
    assert not (r.sqlite or r.missing or r.corrupt or r.media_missing or r.orphans)


def test_damage_is_found_and_named(project):
    with Project.open(project) as p:
        track, cb = p.tracks()[0], p.codebooks()[0]
        f = p._array_file(track.arrays_hash)
        raw = bytearray(f.read_bytes())
        raw[len(raw) // 2] ^= 0xFF                       # a flipped byte in the track arrays
        f.write_bytes(bytes(raw))
        p._array_file(cb.arrays_hash).unlink()           # the codebook's file is gone
    (project / "clip.mp4").unlink()                     # and the video
    with Project.open(project) as p:
        r = check_project(p)
        quick = check_project(p, verify=False)
    assert not r.ok
    assert [m["what"] for m in r.missing] == ["codebook 'cb'"]
    assert len(r.corrupt) == 1 and r.corrupt[0]["what"].startswith("track ")
    assert r.corrupt[0]["file"] == f"arrays/{track.arrays_hash}.npz"
    assert [m["media"] for m in r.media_missing] == ["clip"]
    assert quick.corrupt == [] and len(quick.missing) == 1   # --quick reads no file


def test_prune_deletes_old_orphans_only(project):
    with Project.open(project) as p:
        old = p._array_file(p.put_arrays(a=np.arange(5)))
        new = p._array_file(p.put_arrays(b=np.arange(6)))
        leftover = p.arrays_dir / "tmpabc123.npz"          # an interrupted atomic write
        leftover.write_bytes(b"partial")
        _age(old, 7200)
        _age(leftover, 7200)
        r = check_project(p)
        assert r.ok and {o["file"] for o in r.orphans} == {
            f"arrays/{x.name}" for x in (old, new, leftover)}
        assert old.exists()                              # reporting changes nothing
        r = check_project(p, prune=True)
        assert sorted(r.pruned) == sorted(f"arrays/{x.name}" for x in (old, leftover))
        assert not old.exists() and not leftover.exists() and new.exists()
        # what rows refer to is never pruned, however old
        for h in (p.tracks()[0].arrays_hash, p.codebooks()[0].arrays_hash):
            _age(p._array_file(h), 10 ** 6)
        check_project(p, prune=True, min_age_s=0)
        assert all(p._array_file(h).exists()
                   for h in (p.tracks()[0].arrays_hash, p.codebooks()[0].arrays_hash))
        assert check_project(p).ok


def test_a_dangling_row_is_a_database_problem(project):
    with sqlite3.connect(project / "project.sqlite") as c:
        c.execute("PRAGMA foreign_keys = OFF")
        c.execute("UPDATE tracks SET media_id = 999")
    with Project.open(project) as p:
        r = check_project(p)
    assert not r.ok and any("tracks row" in s and "media" in s for s in r.sqlite)


def test_cli_exit_status_and_json(project, capsys):
    assert cli_main(["check", str(project), "-q"]) == 0
    assert "ok" in capsys.readouterr().out
    (project / "clip.mp4").unlink()
    assert cli_main(["check", str(project), "-q", "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["ok"] is False and out["media_missing"][0]["media"] == "clip"
    assert cli_main(["check", str(project / "nope"), "-q"]) == 2
    assert "not a project folder" in capsys.readouterr().err
