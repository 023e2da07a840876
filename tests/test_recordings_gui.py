"""File > Import recordings... and Remove / Rename media, through real widgets (qtbot), on
real GRID clips (GRID corpus, speaker s1, CC BY 4.0)."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from PySide6 import QtCore

from core.store import Project

GRID = Path(__file__).resolve().parents[1] / "sample_data" / "grid-s1"  # 30 of ../shared


def test_import_dialog_lists_plans_imports_and_media_can_go(qtbot, tmp_path, open_window):
    folder = tmp_path / "rec"
    folder.mkdir()
    for c in ("bbaf3s", "bbal7s"):
        shutil.copy(GRID / f"{c}.mpg", folder)
        shutil.copy(GRID / f"{c}.align", folder)
    (folder / "readme.mpg").write_text("a note that is not a video\n" * 40)
    Project.create(tmp_path / "p").close()
    win = open_window(tmp_path / "p")
    dlg = win.import_recordings()
    assert dlg.rescan() is None and not dlg.import_button.isEnabled()  # nothing chosen yet
    dlg.talker.setText("s1")
    dlg.add_paths([folder])
    qtbot.waitUntil(lambda: dlg.table.rowCount() == 3, timeout=20000)
    rows = {dlg.table.item(i, 0).text(): [dlg.table.item(i, j).text() for j in range(5)]
            for i in range(3)}
    assert rows["bbaf3s"][2].startswith("mp2 44100")              # its audio
    assert "aligned within the word times of bbaf3s.align" in rows["bbaf3s"][4]
    assert rows["readme"][4].startswith("refused: not a video file PyAV/FFmpeg can read") and rows["readme"][2] == "-"
    assert dlg.import_button.isEnabled()
    with qtbot.waitSignal(dlg.imported, timeout=60000) as sig:
        qtbot.mouseClick(dlg.import_button, QtCore.Qt.MouseButton.LeftButton)
    report = sig.args[0]
    assert sum(r.added for r in report.results) == 2 and len(report.failed) == 1
    assert "Not imported: readme" in dlg.summary.text()
    s = win.session
    assert [m.name for m in s.project.media()] == ["bbaf3s", "bbal7s"]
    assert {m.attributes["source"] for m in s.project.media()} == {"s1"}
    assert s.media.name == "bbaf3s" and s.project.get_alignment("bbaf3s") is not None
    # rename, then remove with what goes with it
    win.rename_media("first")
    assert s.media.name == "first" and s.project.get_alignment("first") is not None
    s.project.set_landmarks("first", 0, np.zeros((68, 2)), provenance="manual")
    assert s.project.media_dependents("first")["user landmark sets"] == 1
    assert win.remove_media(confirm=False)
    assert [m.name for m in s.project.media()] == ["bbal7s"] and s.media.name == "bbal7s"
