"""Import tells the truth (issue 25, point 7), through ``workbench import`` and File > Import
recordings: a recording whose alignment fails is not imported (or, asked, imported without
speech and said so), the counts agree with what happened, an alignment longer than its video
(a truncated .mpg) is refused with both lengths, FFmpeg's errors are put in words, a garbage
.align (NUL bytes) and a binary transcript fail clearly.

Real files: copies of sample_data/grid-s1 clips (GRID corpus, Cooke et al. 2006, CC BY 4.0),
one cut to its first 60 KB (11 frames, 0.34 s of sound; its .align runs to 2.98 s), a text file
named fake.mp4, an .align of NUL bytes.
"""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from PySide6 import QtCore

from core.store import Project
from workbench.cli import main as cli_main

GRID = Path(__file__).resolve().parents[1] / "sample_data" / "grid-s1"


@pytest.fixture
def bad_folder(tmp_path) -> Path:
    d = tmp_path / "rec"
    d.mkdir()
    shutil.copy(GRID / "bbas2p.mpg", d / "good.mpg")
    shutil.copy(GRID / "bbas2p.align", d / "good.align")
    (d / "fake.mp4").write_text("this is a text file, not a video\n" * 20)
    shutil.copy(GRID / "bbal7s.mpg", d / "nul.mpg")
    (d / "nul.align").write_bytes(b"\0" * 300)
    (d / "trunc.mpg").write_bytes((GRID / "bbaf3s.mpg").read_bytes()[:60000])
    shutil.copy(GRID / "bbaf3s.align", d / "trunc.align")
    shutil.copy(GRID / "bgbbzn.mpg", d / "bintxt.mpg")
    (d / "bintxt.txt").write_bytes(b"bin blue\0\0\0 at")
    return d


def _lines(text: str) -> dict[str, str]:
    out = {}
    for line in text.splitlines():
        if ": " in line and line.startswith("  "):
            what, name, why = line.strip().split(": ", 2)
            out[name] = f"{what}: {why}"
    return out


def test_cli_refuses_what_fails_and_counts_agree(tmp_path, bad_folder, capsys):
    d = tmp_path / "p"
    rc = cli_main(["import", str(d), str(bad_folder), "--talker", "s1", "--workers", "1", "-q"])
    out = capsys.readouterr().out
    assert rc == 1
    assert "imported 1 of 5 recordings (1 with phone alignments); 4 not imported" in out
    got = _lines(out)
    assert got["fake"] == ("not imported: fake.mp4: not a video file PyAV/FFmpeg can read: "
                           "invalid data"), out
    assert "Errno" not in out
    assert got["nul"].startswith("not imported: ") and "binary data (NUL byte)" in got["nul"]
    assert got["trunc"] == ("not imported: trunc.align runs to 2.98 s but trunc.mpg is 0.44 s "
                            "long (11 frames at 25 fps): is the video truncated?"), out
    assert "binary data (NUL bytes), not a text transcript" in got["bintxt"]
    with Project.open(d) as p:
        assert [m.name for m in p.media()] == ["good"]
        assert p.get_alignment("good") is not None


def test_cli_without_speech_imports_them_and_says_so(tmp_path, bad_folder, capsys):
    d = tmp_path / "p"
    rc = cli_main(["import", str(d), str(bad_folder), "--talker", "s1", "--workers", "1", "-q",
                   "--without-speech"])
    out = capsys.readouterr().out
    assert rc == 1                                     # fake.mp4 is still not imported
    assert ("imported 4 of 5 recordings (1 with phone alignments, 3 without speech); 1 not "
            "imported") in out
    got = _lines(out)
    assert got["trunc"].startswith("without speech: trunc.align runs to 2.98 s")
    assert got["fake"].startswith("not imported: fake.mp4")
    with Project.open(d) as p:
        assert sorted(m.name for m in p.media()) == ["bintxt", "good", "nul", "trunc"]
        assert [m.name for m in p.media() if p.get_alignment(m.id) is not None] == ["good"]


def test_import_dialog_lists_refusals_first_and_reports_what_happened(qtbot, tmp_path,
                                                                      bad_folder, open_window):
    Project.create(tmp_path / "p").close()
    win = open_window(tmp_path / "p")
    dlg = win.import_recordings()
    dlg.talker.setText("s1")
    dlg.add_paths([bad_folder])
    qtbot.waitUntil(lambda: dlg.table.rowCount() == 5, timeout=30000)
    plan = {dlg.table.item(i, 0).text(): dlg.table.item(i, 4).text() for i in range(5)}
    assert plan["fake"] == "refused: not a video file PyAV/FFmpeg can read: invalid data"
    assert plan["trunc"].startswith("not imported: trunc.align runs to 2.98 s but trunc.mpg "
                                    "is 0.44 s long")
    assert plan["nul"].startswith("not imported: ") and "NUL" in plan["nul"]
    dlg.without_speech.setChecked(True)                 # the plan follows the choice
    plan = {dlg.table.item(i, 0).text(): dlg.table.item(i, 4).text() for i in range(5)}
    assert plan["nul"].startswith("imported without speech: ")
    dlg.without_speech.setChecked(False)
    with qtbot.waitSignal(dlg.imported, timeout=90000) as sig:
        qtbot.mouseClick(dlg.import_button, QtCore.Qt.MouseButton.LeftButton)
    report = sig.args[0]
    added, failed = sum(r.added for r in report.results), len(report.failed)
    assert (added, failed) == (1, 4) and added + failed == len(report.results)
    text = dlg.summary.text()
    assert text.startswith("Imported 1 of 5 recordings (1 with phone alignments); "
                           "4 not imported")
    assert text.count("Not imported: ") == 4 and "Without speech" not in text
    assert [m.name for m in win.session.project.media()] == ["good"]
