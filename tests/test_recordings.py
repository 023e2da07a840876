"""Recordings in: ``workbench import`` of real GRID clips (GRID corpus, speaker s1, CC BY 4.0)
with their ``.align`` word times, a TextGrid and a plain transcript; non-video refused by name
while the others go on; media renamed and removed with what goes with them."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from core.speech import SILENCE, Alignment, read_grid_align, write_textgrid
from core.store import Project, find_recordings, import_recordings
from workbench.cli import main as cli_main

GRID = Path(__file__).resolve().parents[1] / "sample_data" / "grid-s1"  # 30 of ../shared
CLIPS = ("bbaf3s", "lgaz8p", "pbio5s")   # "bin blue at f three soon", ...



@pytest.fixture
def folder(tmp_path):
    d = tmp_path / "recordings"
    d.mkdir()
    for c in CLIPS:
        shutil.copy(GRID / f"{c}.mpg", d)
        shutil.copy(GRID / f"{c}.align", d)     # CRLF line ends, as distributed
    return d


def test_grid_align_is_read_with_its_crlf_and_pauses():
    assert b"\r\n" in (GRID / "bbaf3s.align").read_bytes()
    words, end = read_grid_align(GRID / "bbaf3s.align")
    assert [w.word for w in words] == ["bin", "blue", "at", "f", "three", "soon"]
    assert words[0].start == pytest.approx(17750 / 25000) and end == pytest.approx(74500 / 25000)


def test_import_grid_clips_with_their_word_alignments(tmp_path, folder):
    recs = find_recordings([folder])
    assert [r.name for r in recs] == sorted(CLIPS) and {r.kind for r in recs} == {"words"}
    with Project.create(tmp_path / "p") as p:
        report = import_recordings(p, recs, talker="s1", workers=2)
        assert not report.failed and sum(r.aligned for r in report.results) == 3
        m = p.get_media("bbaf3s")
        assert (m.n_frames, m.width, m.height, m.attributes["source"]) == (75, 360, 288, "s1")
        al = p.get_alignment("bbaf3s")
        words, end = read_grid_align(folder / "bbaf3s.align")
        # the corpus's word spans are kept exactly; the phones tile them
        assert [(w.word, w.start, w.end) for w in al.words] == \
               [(w.word, w.start, w.end) for w in words]
        assert al.phones[0].start == 0 and al.phones[-1].end == pytest.approx(end)
        for w in al.words:
            inside = [s.phone for s in al.phones if s.start >= w.start - 1e-9
                      and s.end <= w.end + 1e-9]
            if w.word == "f":
                assert inside == ["EH", "F"]        # the letter's name, not a guess
            if w.word == "blue":
                assert inside == ["B", "L", "UW"]
        # the phone boundaries come from the audio, not an even split of each word
        soon = [s for s in al.phones if s.start >= words[-1].start - 1e-9 and
                s.end <= words[-1].end + 1e-9]
        d = np.array([s.duration for s in soon])
        assert len(d) == 3 and d.max() - d.min() > 0.03
        assert p.alignment_source("bbaf3s") == "bbaf3s.align"
        assert p.read_frame("bbaf3s", 0).shape == (288, 360, 3)


def test_textgrid_transcript_and_junk_side_by_side(tmp_path, folder):
    words, end = read_grid_align(folder / "lgaz8p.align")
    (folder / "lgaz8p.align").unlink()
    # a TextGrid: phones taken as they are
    from core.speech import Segment
    tg = Alignment((Segment(0.0, words[0].start, SILENCE), Segment(words[0].start, end, "AA")),
                   ())
    write_textgrid(folder / "lgaz8p.TextGrid", tg)
    # a plain transcript: aligned by pocketsphinx
    (folder / "pbio5s.align").unlink()
    text = " ".join(w.word for w in read_grid_align(GRID / "pbio5s.align")[0])
    (folder / "pbio5s.txt").write_text(text + "\n")
    junk = folder / "notes.mp4"
    junk.write_text("not a video, a note\n" * 50)
    recs = {r.name: r for r in find_recordings([folder])}
    assert recs["lgaz8p"].kind == "phones" and recs["pbio5s"].kind == "transcript"
    assert "pocketsphinx" in recs["pbio5s"].plan
    with Project.create(tmp_path / "p") as p:
        report = import_recordings(p, list(recs.values()), workers=1)
        by = {r.name: r for r in report.results}
        assert by["notes"].error == "notes.mp4: not a video file PyAV/FFmpeg can read: invalid data" and not by["notes"].added
        assert by["lgaz8p"].aligned and p.get_alignment("lgaz8p").phones[1].phone == "AA"
        al = p.get_alignment("pbio5s")
        assert by["pbio5s"].aligned and [w.word for w in al.words] == text.split()
        assert {m.name for m in p.media()} == {"bbaf3s", "lgaz8p", "pbio5s"}


def test_cli_import_dry_run_media_rename_and_remove(tmp_path, folder, capsys):
    assert cli_main(["import", str(tmp_path / "p"), str(folder), "--dry-run"]) == 0
    assert "phones aligned within the word times" in capsys.readouterr().out
    assert not (tmp_path / "p").exists()
    assert cli_main(["import", str(tmp_path / "p"), str(folder / "bbaf3s.mpg"), "-q",
                     "--talker", "s1"]) == 0
    assert "imported 1 of 1 recordings (1 with phone alignments)" in capsys.readouterr().out
    assert cli_main(["media", str(tmp_path / "p"), "--rename", "bbaf3s", "first"]) == 0
    with Project.open(tmp_path / "p") as p:
        p.set_landmarks("first", 3, np.zeros((68, 2)), provenance="manual", scheme="ibug68")
    assert cli_main(["media", str(tmp_path / "p"), "--remove", "first"]) == 2  # asks first
    err = capsys.readouterr().err
    assert "1 user landmark sets" in err and "1 alignment" in err and "--yes" in err
    assert cli_main(["media", str(tmp_path / "p"), "--remove", "first", "--yes"]) == 0
    with Project.open(tmp_path / "p") as p:
        assert p.media() == []
