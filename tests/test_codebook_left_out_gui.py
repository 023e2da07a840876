"""Issue 25 point 2 in the window: after a retraining the media list marks the stale tracks,
Build in the Codebook view says which recordings it left out and why (Details... lists them),
Re-track these... opens Track all with the stale ones checked, the line then says they are
tracked since and Build brings them in; the Track view's Worth review entries wrap, whole.

Project: test_track_provenance's ``retrained`` (model 1 tracked three GRID clips, model 2 only
bbaf3s; GRID corpus, Cooke et al. 2006, CC BY 4.0).
"""
from __future__ import annotations

import shutil

import pytest

pytest.importorskip("pytestqt")

from PySide6 import QtCore  # noqa: E402

from test_track_provenance import TRAIN, retrained  # noqa: E402,F401

LEFT = QtCore.Qt.MouseButton.LeftButton


def _item(box, name):
    i = next(i for i in range(box.count()) if box.itemText(i).startswith(name + " "))
    return box.itemText(i), box.itemData(i, QtCore.Qt.ItemDataRole.ToolTipRole)


def test_left_out_line_details_and_retrack(retrained, tmp_path, qtbot, open_window):
    d = tmp_path / "p"
    shutil.copytree(retrained, d)
    win = open_window(d, size=(1300, 850))
    s = win.session
    # the media list marks the stale tracks, their tooltips say what is true
    box = win.views["Annotate"].media_box
    text, tip = _item(box, "bbizzn")
    assert text == "bbizzn (75 frames, stale track)"
    assert tip == "bbizzn: tracked by an older model (id 1); re-track"
    assert _item(box, "lrarzn")[0] == "lrarzn (75 frames held out, stale track)"
    assert _item(box, "bbaf3s") == ("bbaf3s (75 frames)",
                                    "bbaf3s: tracked by the current model (id 2)")
    assert _item(box, "bbal7s")[1] == "bbal7s: not tracked; track it"
    assert win.views["Track"].media_box.itemText(box.findData(s.project.get_media(
        "bbizzn").id)).endswith("stale track)")
    win.show_view("Annotate")
    s.set_media(s.project.get_media("lrarzn"))
    qtbot.wait(50)
    assert box.width() >= box.fontMetrics().horizontalAdvance(box.currentText())  # whole
    # Build: the line says what it left out and why
    s.set_media(s.project.get_media("bbaf3s"))
    win.show_view("Codebook")
    view = win.views["Codebook"]
    with qtbot.waitSignal(view.buildFinished, timeout=120000):
        qtbot.mouseClick(view.build_button, LEFT)
    info = view.info
    assert info.isVisible()
    assert info.left_out_label.text() == (
        f"1 training sentence; 0 held out; {len(TRAIN) + 2} left out (2 stale: tracked by an "
        f"older model, {len(TRAIN)} without alignment)")
    assert info.compare_label.text().startswith("Phonemes compared on all parameters (no "
                                                "speech split")
    win.grab().save(str(tmp_path / "codebook_left_out.png"))
    qtbot.mouseClick(info.details_button, LEFT)
    dlg = info.details
    rows = {dlg.table.item(i, 0).text(): (dlg.table.item(i, 1).text(),
                                          dlg.table.item(i, 2).text())
            for i in range(dlg.table.rowCount())}
    assert rows["bbizzn"] == ("stale", "tracked by an older model (id 1); re-track")
    assert rows["bbal7s"][0] == "no alignment" and len(rows) == len(TRAIN) + 2
    dlg.grab().save(str(tmp_path / "left_out_details.png"))
    dlg.close()
    # Re-track these: Track all with the two stale ones checked; tracked, the line says so
    qtbot.mouseClick(info.retrack_button, LEFT)
    track = view.track_all_dialog
    assert track.isVisible() and track.checked() == ["bbizzn", "lrarzn"]
    with qtbot.waitSignal(track.tracked, timeout=240000):
        qtbot.mouseClick(track.track_button, LEFT)
    h = track.table.horizontalHeader()
    for i in range(track.table.rowCount()):           # the new states whole, one line each
        text = track.table.item(i, 1).text()
        assert h.sectionSize(1) >= h.fontMetrics().horizontalAdvance(text), text
    track.close()
    qtbot.waitUntil(lambda: "2 of them tracked by the current model since: Build again"
                    in info.left_out_label.text(), timeout=10000)
    qtbot.waitUntil(lambda: _item(box, "bbizzn")[0] == "bbizzn (75 frames)", timeout=10000)
    # Build again: they are in
    with qtbot.waitSignal(view.buildFinished, timeout=120000):
        qtbot.mouseClick(view.build_button, LEFT)
    assert info.left_out_label.text() == (
        f"2 training sentences; 1 held out; {len(TRAIN)} left out ({len(TRAIN)} without "
        "alignment)")
    assert not info.retrack_button.isVisible() and info.details_button.isVisible()
    # the Track view's Worth review: wrapped, whole, with tooltips
    win.show_view("Track")
    tv = win.views["Track"]
    s.set_media(s.project.get_media("bbizzn"))
    qtbot.waitUntil(lambda: tv.arrays is not None, timeout=10000)
    lw = tv.suggestions
    assert lw.wordWrap() and lw.count() > 0
    width = lw.viewport().width()
    for i in range(lw.count()):
        it = lw.item(i)
        assert it.toolTip().startswith(f"Frame {it.text().split(':')[0]}: ")
        assert lw.visualItemRect(it).width() <= width
    win.grab().save(str(tmp_path / "track_review.png"))


def test_a_build_that_finds_no_tracked_sentence_says_why_and_offers_retrack(
        retrained, tmp_path, qtbot, open_window):
    """A retraining after which no track is current: Build fails, and the line names what is
    left out (stale, without alignment) with Re-track these (closing Track all is safe)."""
    from core.store import Project

    d = tmp_path / "p"
    shutil.copytree(retrained, d)
    with Project.open(d) as p:
        p.add_model(p.load_model(p.models()[-1]), "third")
    win = open_window(d, size=(1300, 850))
    s = win.session
    assert s.model_row.name == "third"
    s.set_media(s.project.get_media("bbaf3s"))
    win.show_view("Codebook")
    view = win.views["Codebook"]
    with qtbot.waitSignal(view.buildFailed, timeout=120000) as sig:
        qtbot.mouseClick(view.build_button, LEFT)
    assert "no training sentence" in sig.args[0]
    info = view.info
    assert info.isVisible() and info.failed
    assert info.left_out_label.text() == (
        f"Build found no training sentence to use: {len(TRAIN) + 3} recordings left out (3 "
        f"stale: tracked by an older model, {len(TRAIN)} without alignment); re-track them, "
        "then Build")
    assert info.retrack_button.isVisible()
    qtbot.mouseClick(info.retrack_button, LEFT)
    dlg = view.track_all_dialog
    assert dlg.checked() == ["bbaf3s", "bbizzn", "lrarzn"]
    dlg.close()                                  # QDialog.done was shadowed: this crashed
    qtbot.wait(50)
    assert not dlg.isVisible() if not _deleted(dlg) else True


def _deleted(obj) -> bool:
    import shiboken6

    return not shiboken6.isValid(obj)
