"""Issue 25 point 10 and issue 21's views, through the window offscreen: File > Open's dialog
chooses icons by name (it never opens project.sqlite's files); the import table's headers and
Track all's are shown whole (cells elide, with tooltips); the Model view shows each mode's share
of speech from the codebook built on its model, and nothing (with why) for another model's; the
Codebook view says which part it compares.

Sample: the shared ``sample_store`` (a synthetic talker); clips of sample_data/grid-s1 (GRID
corpus, Cooke et al. 2006, CC BY 4.0).
"""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pytestqt")

from PySide6 import QtWidgets  # noqa: E402

from core.store import Project  # noqa: E402
from core.synthesis import Codebook  # noqa: E402
from workbench import file_dialogs  # noqa: E402
from workbench.session import Session  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CLIPS = ROOT / "sample_data" / "grid-s1"


def _headers_whole(table):
    h = table.horizontalHeader()
    for j in range(table.columnCount()):
        text = table.horizontalHeaderItem(j).text()
        assert h.sectionSize(j) >= h.fontMetrics().horizontalAdvance(text), text


def test_file_open_uses_the_name_only_dialog(qtbot, tmp_path, monkeypatch):
    from workbench.app import MainWindow

    win = MainWindow()
    qtbot.addWidget(win)
    seen = []

    def fake_exec(dlg):
        seen.append((type(dlg.iconProvider()), dlg.testOption(
            QtWidgets.QFileDialog.Option.DontUseNativeDialog), dlg.fileMode()))
        return 0                                       # Cancel
    monkeypatch.setattr(QtWidgets.QFileDialog, "exec", fake_exec)
    file_menu = next(a.menu() for a in win.menuBar().actions() if a.text() == "&File")
    next(a for a in file_menu.actions() if a.text().startswith("&Open project")).trigger()
    assert seen == [(file_dialogs.NameOnlyIconProvider, True,
                     QtWidgets.QFileDialog.FileMode.Directory)]
    assert win.session.project is None                 # cancelled: nothing opened
    win.close()


def test_import_table_headers_are_whole_and_cells_have_tooltips(qtbot, tmp_path):
    from workbench.recordings_dialog import ImportRecordingsDialog

    rec = tmp_path / "rec"
    rec.mkdir()
    for c in ("bbaf3s", "bbizzn"):
        shutil.copy(CLIPS / f"{c}.mpg", rec)
        shutil.copy(CLIPS / f"{c}.align", rec)
    (rec / "notes.txt").write_text("not a recording")
    (rec / "broken.mpg").write_bytes(b"\x00\x01garbage" * 200)
    with Project.create(tmp_path / "p") as p:
        s = Session()
        s.project = p
        dlg = ImportRecordingsDialog(s)
        qtbot.addWidget(dlg)
        dlg.show()
        qtbot.waitExposed(dlg)
        _headers_whole(dlg.table)                       # before any row
        dlg.add_paths([str(rec)])
        qtbot.waitUntil(lambda: dlg.table.rowCount() == 3 and not dlg.job_bar.busy(),
                        timeout=60000)
        _headers_whole(dlg.table)
        assert dlg.summary.text().endswith("; 1 will not be imported (see What will happen).")
        for i in range(dlg.table.rowCount()):
            for j in range(dlg.table.columnCount()):
                it = dlg.table.item(i, j)
                assert it.toolTip() == it.text()
        assert all(dlg.table.horizontalHeaderItem(j).toolTip()
                   for j in range(dlg.table.columnCount()))
        dlg.grab().save(str(tmp_path / "import.png"))
        with qtbot.waitSignal(dlg.imported, timeout=120000):
            dlg.start_import()
        assert dlg.summary.text().startswith("Imported 2 of 3 recordings")
        assert not dlg.import_button.isEnabled() and dlg.paths == []   # not twice
        dlg.close()


@pytest.fixture
def speech_project(sample_store, tmp_path):
    """A copy of the sample store whose model.npz is stored as a model and whose codebook
    names it (as a talker codebook built on it does)."""
    d = tmp_path / "proj"
    shutil.copytree(sample_store, d, ignore=shutil.ignore_patterns("project.sqlite-*"))
    with Project.open(d) as p:
        row = p.add_model(d / "model.npz", "sample model")
    cb = Codebook.load(d / "codebook.npz")
    assert cb.speech is not None and cb.settings["compare"] == "speech"
    cb.settings.update(model_id=row.id, model_name=row.name,
                       model_file=f"arrays/{row.file_hash}.npz")
    cb.save(d / "codebook.npz")
    return d, row


def test_model_view_shows_each_modes_share_of_speech(qtbot, open_window, speech_project):
    d, row = speech_project
    win = open_window(d, size=(1300, 850))
    win.show_view("Model")
    view = win.views["Model"]
    assert win.session.model_row.id == row.id
    cb = Codebook.load(d / "codebook.npz")
    share = cb.speech.mode_share()
    k = cb.n_shape
    # the modes the tracked frames hardly vary along (the tracker fits fewer): no share
    unused = cb.speech.mode_variance() < 0.01
    assert unused.any() and not unused[:3].any()
    want = ["speech -" if u else f"speech {100 * x:.0f}%" for x, u in zip(share, unused)]
    want_shape, want_app = want[:k], want[k:]
    assert view.shape_column.speech_texts() == want_shape
    assert view.app_column.speech_texts() == want_app
    tip = view.shape_column.speech[0].toolTip()
    assert "phone context predicts" in tip and "head turn, nod, blinks and lighting" in tip
    assert f"{cb.speech.n_speech} of {len(cb.scale)} directions" in view.speech_note.text()
    assert f"{int(unused.sum())} modes hardly vary in the tracked frames" in \
        view.speech_note.text()
    j = int(np.flatnonzero(unused)[0])
    column, i = (view.shape_column, j) if j < k else (view.app_column, j - k)
    assert "hardly vary along this mode" in column.speech[i].toolTip()
    label = view.shape_column.speech[0]
    assert label.width() >= label.fontMetrics().horizontalAdvance(label.text())
    view.grab().save(str(d.parent / "model_speech.png"))
    # the codebook rebuilt on another model: no shares, and the note says why
    cb.settings.update(model_id=row.id + 5, model_name="another")
    cb.save(d / "codebook.npz")
    win.session.poll_changes()
    qtbot.waitUntil(lambda: not any(view.shape_column.speech_texts()), timeout=5000)
    assert "built on another (id" in view.speech_note.text()
    # the Codebook view says which part it compares
    win.show_view("Codebook")
    cbv = win.views["Codebook"]
    qtbot.waitUntil(lambda: cbv.codebook is not None
                    and cbv.codebook.settings.get("model_name") == "another", timeout=5000)
    assert cbv.info.compare_label.text().startswith(
        f"Phonemes compared on the speech part: {cb.speech.n_speech} of {len(cb.scale)} "
        "directions")
    assert "head pose, blinks and lighting left out" in cbv.info.compare_label.text()
    assert cbv.info.isVisible()
    # a sample codebook from its truth: no left-out list, and it says so
    assert "from the sample's own landmarks" in cbv.info.left_out_label.text()
    assert not cbv.info.details_button.isVisible() and not cbv.info.retrack_button.isVisible()
    cbv.grab().save(str(d.parent / "codebook_info.png"))


def test_compare_text_of_a_codebook_from_before_the_speech_split(sample_store):
    from workbench.views.codebook.left_out import compare_text, left_out_text

    cb = Codebook.load(sample_store / "codebook.npz")
    cb.speech = None
    del cb.settings["compare"]
    assert compare_text(cb) == ("Phonemes compared on all parameters (codebook built before "
                                "the speech split: rebuild to compare the speech part only)")
    cb.settings["compare"] = "all"
    assert "needs at least two training sentences" in compare_text(cb)
    cb.settings["left_out"] = [
        {"name": "a", "reason": "stale", "message": "tracked by an older model (id 1); "
         "re-track", "model_ids": [1], "retrack": True},
        {"name": "b", "reason": "held out", "message": "held out", "model_ids": [],
         "retrack": False},
        {"name": "c", "reason": "no alignment", "message": "no alignment", "model_ids": [],
         "retrack": False}]
    n, h = cb.splits.count("train"), cb.splits.count("test")
    assert left_out_text(cb) == (f"{n} training sentences; {h} held out; 2 left out (1 stale: "
                                 "tracked by an older model, 1 without alignment)")
    assert left_out_text(cb, 1).endswith("; 1 of them tracked by the current model since: "
                                         "Build again to bring them in")
    assert np.isfinite(cb.scale).all()
