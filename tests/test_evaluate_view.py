"""The Evaluate view (viewing tests, paper Section 5) through qtbot, offscreen: a whole
naturalness session typed on the keyboard, a stopped session resumed in a new view, nothing of
the condition or the file shown to the viewer, a DSCQS test designed, rendered (with Cancel)
and rated through the widgets, and the results panel against core.viewing.build_report."""
import csv

import numpy as np
import pytest

pytest.importorskip("pytestqt")

from PySide6 import QtCore, QtGui  # noqa: E402

from core.speech import festival_available  # noqa: E402
from core.store import Project  # noqa: E402
from core.viewing import (StimulusSpec, TestDesign, box_stats, build_report,  # noqa: E402
                          create_test, held_out_sentences, presentation_order,
                          render_stimuli, viewer_seed)
from workbench.session import Session  # noqa: E402
from workbench.views.evaluate import EvaluateView  # noqa: E402

Key = QtCore.Qt.Key
LEFT = QtCore.Qt.MouseButton.LeftButton
pytestmark = pytest.mark.skipif(not festival_available(), reason="Festival is not installed")
NAT_CONDITIONS = ("random", "N=1", "N=3", "N=5", "original")
WAIT_MS = 20000


# ----------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def proj(sample_store, tmp_path_factory):
    """A copy of the shared 12-sentence sample store (s051, s052 held out; conftest.py) with
    test ``nat``: naturalness over both held-out sentences, rendered."""
    import shutil

    d = tmp_path_factory.mktemp("evalview") / "proj"
    shutil.copytree(sample_store, d, ignore=shutil.ignore_patterns("viewing"))
    with Project.open(d) as p:                 # the copy starts without others' tests
        for t in p.viewing_tests():
            p.remove_viewing_test(t.name)
    create_test(d, "nat", TestDesign("naturalness", ["s051", "s052"], seed=1, break_every=4))
    render_stimuli(d, "nat")
    return d


@pytest.fixture
def make_view(qtbot):
    made = []

    def make(directory):
        session = Session()
        view = EvaluateView(session, audio=False, speed=25.0)
        qtbot.addWidget(view)
        view.resize(1100, 760)
        view.show()
        qtbot.waitExposed(view)
        session.open_project(Project.open(directory))
        made.append((view, session))
        return view

    yield make
    for view, session in made:
        view.shutdown()
        if session.project is not None:
            session.project.close()


def _order(project, name, viewer):
    """The trials ``viewer`` must see: presentation_order of the stored design and stimuli
    with the viewer's seed."""
    design = TestDesign.from_dict(project.get_viewing_test(name).definition["design"])
    specs = [StimulusSpec(s.stimulus, s.condition, s.sentence) for s in project.stimuli(name)]
    return presentation_order(design, specs, viewer_seed(design.seed, viewer))


def _forbidden(project, name):
    """What the viewer must never read: conditions, stimulus IDs, file and sentence names."""
    stim = project.stimuli(name)
    return (set(NAT_CONDITIONS) | {"unsmoothed", "smoothed"} | {s.stimulus for s in stim}
            | {s.sentence for s in stim} | {".mp4", "viewing/"})


def _start(qtbot, view, viewer, test="nat"):
    panel = view.session_panel
    view.tabs.setCurrentWidget(panel)
    panel.test_combo.setCurrentText(test)
    panel.viewer_edit.clear()
    qtbot.keyClicks(panel.viewer_edit, viewer)
    qtbot.mouseClick(panel.start_button, LEFT)
    return panel


def _wait_input(qtbot, panel):
    qtbot.waitUntil(lambda: panel.state in ("rating", "break", "end"), timeout=WAIT_MS)
    return panel.state


def _type_rating(qtbot, slider, value):
    """Move the slider from the middle (25) to ``value`` with Page Up/Down and the arrows,
    then press Enter."""
    d = int(value) - slider.slider.value()
    for _ in range(abs(d) // 10):
        qtbot.keyClick(slider.slider, Key.Key_PageUp if d > 0 else Key.Key_PageDown)
    for _ in range(abs(d) % 10):
        qtbot.keyClick(slider.slider, Key.Key_Right if d > 0 else Key.Key_Left)
    assert slider.value() == value
    qtbot.keyClick(slider.slider, Key.Key_Return)


def _rate_trials(qtbot, view, n, script, seen, texts=None, breaks=None):
    """Rate ``n`` trials of the running naturalness session by keyboard; ``script(k)`` gives
    the k-th rating; records (stimulus, rating) in ``seen``."""
    panel = view.session_panel
    for _ in range(n):
        state = _wait_input(qtbot, panel)
        if state == "break":
            if breaks is not None:
                breaks.append(panel.trial.index)
            assert panel.break_label.text() == "Take a break"
            qtbot.mouseClick(panel.continue_button, LEFT)
            state = _wait_input(qtbot, panel)
        assert state == "rating"
        if texts is not None:
            texts.extend(panel.texts())
        (slider,) = panel.sliders
        value, stimulus = script(len(seen)), panel.trial.stimuli[0].stimulus
        _type_rating(qtbot, slider, value)
        assert slider.locked
        seen.append((stimulus, float(value)))


# ----------------------------------------------------------------------------- sessions
def test_whole_naturalness_session_by_keyboard_in_the_store_in_each_viewers_order(
        qtbot, make_view, proj):
    view = make_view(proj)
    p = view.project
    forbidden = _forbidden(p, "nat")
    orders = {}
    for viewer, script in (("ann", lambda k: 6 + 4 * k), ("bob", lambda k: 44 - 3 * k)):
        panel = _start(qtbot, view, viewer)
        assert panel.state == "playing" and not view.tabs.tabBar().isVisible()
        assert "Welcome back" not in panel.resume_note.text()
        seen, texts, breaks = [], [], []
        _rate_trials(qtbot, view, 10, script, seen, texts, breaks)
        qtbot.waitUntil(lambda: panel.state == "end", timeout=WAIT_MS)
        assert panel.end_label.text() == "Thank you"
        assert not view.tabs.tabBar().isVisible()     # until the next viewer's start page
        assert breaks == [4, 8]                       # break_every=4, 10 trials
        expected = [t[0] for t in _order(p, "nat", viewer)]
        assert [s for s, _ in seen] == expected       # the order shown is the viewer's
        stored = p.ratings("nat", viewer)             # in the order they were given
        assert [(r.stimulus, r.rating) for r in stored] == seen
        assert {r.source for r in stored} == {"session"}
        assert p.get_session("nat", viewer).seed == viewer_seed(1, viewer)
        hits = sorted({f for t in texts for f in forbidden if f in t})
        assert hits == [], f"the session shows {hits}"
        orders[viewer] = expected
        qtbot.mouseClick(panel.done_button, LEFT)
        assert panel.state == "start" and view.tabs.tabBar().isVisible()
    assert orders["ann"] != orders["bob"]
    assert sorted(orders["ann"]) == sorted(orders["bob"]) == [s.stimulus for s in
                                                               p.stimuli("nat")]
    # every rating of both viewers is in the store, and the results panel sees them
    view.tabs.setCurrentWidget(view.results_panel)
    assert view.report is not None and len(view.report.ratings) == 20


def test_enter_alone_needs_confirming_and_replay_is_counted(qtbot, make_view, proj):
    view = make_view(proj)
    panel = _start(qtbot, view, "   ")                # no ID: a message, no session
    assert panel.state == "start" and "enter a viewer ID" in view.message.text()
    panel = _start(qtbot, view, "dee")
    assert not view.message.isVisible()
    assert _wait_input(qtbot, panel) == "rating"
    assert panel.replay_button.isEnabled() and panel.replays_label.text() == "1 replay left"
    qtbot.mouseClick(panel.replay_button, LEFT)
    assert panel.state == "playing" and not panel.rating_box.isEnabled()
    assert _wait_input(qtbot, panel) == "rating"
    assert not panel.replay_button.isEnabled() and panel.replays_label.text() == "0 replays left"
    (slider,) = panel.sliders
    first = panel.trial.stimuli[0].stimulus
    # the player played the stimulus to its last frame, decoded from the mp4: the face's
    # pixels are on the screen, on black
    from core.media import VideoReader
    with VideoReader(panel.trial.files[0]) as reader:
        n = len(reader)
        last = reader.frame(n - 1).astype(float)
    assert panel.player.frame == n - 1
    img = panel.player.pixmap().toImage()
    grey = np.array([[QtGui.qGray(img.pixel(x, y)) for x in range(0, img.width(), 8)]
                     for y in range(0, img.height(), 8)])
    want = (11 * last[..., 0] + 16 * last[..., 1] + 5 * last[..., 2]) / 32   # Qt's qGray
    assert img.width() > 200 and grey.mean() == pytest.approx(want.mean(), abs=4)
    assert grey.std() > 10                              # a picture, not a flat fill
    qtbot.keyClick(slider.slider, Key.Key_Return)     # not moved: Enter asks to confirm
    assert not slider.locked and view.project.ratings("nat", "dee") == []
    qtbot.keyClick(slider.slider, Key.Key_Enter)      # confirmed: the middle
    (r,) = view.project.ratings("nat", "dee")
    assert (r.stimulus, r.rating, r.replays) == (first, 25.0, 1)
    qtbot.keyClick(slider.slider, Key.Key_Return)     # the old slider is locked: no second
    assert len(view.project.ratings("nat", "dee")) == 1


def test_session_stopped_half_way_resumes_at_the_next_unrated_stimulus(qtbot, make_view, proj):
    view = make_view(proj)
    _start(qtbot, view, "cy")
    seen = []
    _rate_trials(qtbot, view, 3, lambda k: 30 + k, seen)
    panel = view.session_panel
    qtbot.waitUntil(lambda: panel.state == "playing", timeout=WAIT_MS)   # trial 4 playing
    view.shutdown()
    view.close()                                      # the viewer walks away mid-stimulus
    order = [t[0] for t in _order(view.project, "nat", "cy")]
    assert [s for s, _ in seen] == order[:3]

    view2 = make_view(proj)
    panel2 = _start(qtbot, view2, "cy")
    assert "Welcome back, cy" in panel2.resume_note.text()
    assert "3 of 10" in panel2.resume_note.text()
    assert panel2.trial.index == 3 and panel2.trial.stimuli[0].stimulus == order[3]
    assert panel2.header.text().startswith("Sequence 4 of 10")
    _rate_trials(qtbot, view2, 1, lambda k: 41, seen)
    stored = view2.project.ratings("nat", "cy")
    assert [r.stimulus for r in stored] == order[:4]
    assert [r.rating for r in stored] == [30.0, 31.0, 32.0, 41.0]
    # trial 5 (index 4) is a break point: the break screen comes before it
    assert _wait_input(qtbot, panel2) == "break"


# ----------------------------------------------------------------------------- design
def test_design_render_with_cancel_and_a_dscqs_session(qtbot, make_view, proj):
    view = make_view(proj)
    form = view.form
    assert view.tabs.currentWidget() is view.design_panel
    held = [form.sentence_list.item(i).data(QtCore.Qt.ItemDataRole.UserRole)
            for i in range(form.sentence_list.count())]
    assert held == ["s051", "s052"]
    form.count_spin.setValue(1)                        # Pick at random: held_out_sentences
    form.seed_spin.setValue(3)
    qtbot.mouseClick(form.pick_button, LEFT)
    assert form.sentences() == held_out_sentences(view.codebook, 1, 3) and \
        len(form.sentences()) == 1
    qtbot.mouseClick(form.all_button, LEFT)
    assert form.sentences() == held
    # errors are messages on the band, not tracebacks
    form.set_values(name="nat")
    qtbot.mouseClick(form.create_button, LEFT)
    assert "already exists" in view.message.text() and view.message.isVisible()
    form.set_values(name="pair", design="dscqs", sentences=[])
    qtbot.mouseClick(form.create_button, LEFT)
    assert "no sentences" in view.message.text()
    form.set_values(sentences=["s052"], replays=0, break_every=0, seed=7)
    assert form.conditions() == ["unsmoothed", "smoothed"]
    qtbot.mouseClick(form.create_button, LEFT)
    assert not view.message.isVisible()
    t = view.project.get_viewing_test("pair")
    assert t.design == "dscqs" and t.definition["design"]["sentences"] == ["s052"]
    assert view.design_panel.test_list.selected() == "pair"

    # Render, Cancel at once, then Render again: it finishes (resuming what was kept)
    with qtbot.waitSignal(view.renderCancelled, timeout=WAIT_MS):
        job = view.render()
        assert job is not None and view.design_panel.job_bar.cancel_button.isEnabled()
        qtbot.mouseClick(view.design_panel.job_bar.cancel_button, LEFT)
    qtbot.waitUntil(lambda: not view.busy(), timeout=WAIT_MS)
    assert "Rendering stopped" in view.message.text()
    with qtbot.waitSignal(view.renderFinished, timeout=60000) as sig:
        qtbot.mouseClick(view.design_panel.render_button, LEFT)
    name, res = sig.args
    assert name == "pair" and res["rendered"] + res["kept"] == 2
    qtbot.waitUntil(lambda: not view.busy(), timeout=WAIT_MS)
    rows = {view.design_panel.test_list.item(i, 0).text():
            view.design_panel.test_list.item(i, 3).text()
            for i in range(view.design_panel.test_list.rowCount())}
    assert rows["pair"] == "2 of 2"
    assert view.design_panel.job_bar.bar.value() == 1000

    # full screen: the Session panel alone in a window of its own, then back in its tab
    panel = view.session_panel
    view.tabs.setCurrentWidget(panel)
    qtbot.mouseClick(panel.fullscreen_button, LEFT)
    assert panel.window() is view.full_screen_window and panel.window().isFullScreen()
    assert panel.isVisible() and panel.start_button.isVisible()
    assert view.tabs.indexOf(panel) == -1
    qtbot.waitActive(view.full_screen_window)
    qtbot.keyClick(panel.viewer_edit, Key.Key_Escape)
    assert view.full_screen_window is None and view.tabs.indexOf(panel) == 1
    assert panel.window() is view.window() and not panel.fullscreen_button.isChecked()

    # the DSCQS trial: A then B, two sliders, both ratings stored
    panel = _start(qtbot, view, "eve", test="pair")
    labels = []
    panel.player.started.connect(lambda: labels.append(panel.header.text()))
    labels.append(panel.header.text())
    assert _wait_input(qtbot, panel) == "rating"
    assert labels == ["Sequence 1 of 1  -  A", "Sequence 1 of 1  -  B"]
    assert [w.caption.text() for w in panel.sliders] == ["A", "B"]
    assert not panel.replay_button.isEnabled()        # replays=0
    hits = sorted({f for t in panel.texts() for f in _forbidden(view.project, "pair")
                   if f in t})
    assert hits == []
    a, b = panel.trial.stimuli
    _type_rating(qtbot, panel.sliders[0], 18)            # A's rating is committed at once
    assert panel.state == "rating" and panel.sliders[0].locked and not panel.sliders[1].locked
    assert [(r.stimulus, r.rating) for r in view.project.ratings("pair", "eve")] == \
        [(a.stimulus, 18.0)]
    _type_rating(qtbot, panel.sliders[1], 37)
    qtbot.waitUntil(lambda: panel.state == "end", timeout=WAIT_MS)
    got = {r.stimulus: r.rating for r in view.project.ratings("pair", "eve")}
    assert got == {a.stimulus: 18.0, b.stimulus: 37.0}
    assert _order(view.project, "pair", "eve") == [[a.stimulus, b.stimulus]]


def test_a_naturalness_test_may_add_the_search_and_the_learned_predictor(qtbot, make_view,
                                                                          proj):
    view = make_view(proj)
    form = view.form
    form.set_values(design="naturalness")
    items = {form.condition_list.item(i).text(): form.condition_list.item(i)
             for i in range(form.condition_list.count())}
    assert list(items) == list(NAT_CONDITIONS) + ["search", "learned"]
    assert form.conditions() == list(NAT_CONDITIONS)      # the paper's test by default
    assert "predictor" in items["learned"].toolTip()
    for c in ("random", "N=1", "N=5"):
        items[c].setCheckState(QtCore.Qt.CheckState.Unchecked)
    items["search"].setCheckState(QtCore.Qt.CheckState.Checked)
    form.set_values(name="searched", sentences=["s052"], seed=2)
    assert form.conditions() == ["N=3", "original", "search"]
    qtbot.mouseClick(form.create_button, LEFT)
    assert not view.message.isVisible(), view.message.text()
    with qtbot.waitSignal(view.renderFinished, timeout=60000) as sig:
        qtbot.mouseClick(view.design_panel.render_button, LEFT)
    assert sig.args[0] == "searched" and sig.args[1]["rendered"] == 3
    qtbot.waitUntil(lambda: not view.busy(), timeout=WAIT_MS)
    stims = view.project.stimuli("searched")
    assert sorted(s.condition for s in stims) == ["N=3", "original", "search"]

    # the learned condition without a trained predictor: the render says what to do
    assert not (proj / "predictor.npz").exists()
    form.set_values(name="net", sentences=["s052"], conditions=["N=3", "learned"])
    qtbot.mouseClick(form.create_button, LEFT)
    with qtbot.waitSignal(view.renderFailed, timeout=60000) as sig:
        qtbot.mouseClick(view.design_panel.render_button, LEFT)
    assert "workbench predictor" in sig.args[0]
    assert "Rendering failed" in view.message.text() and view.message.isVisible()


# ----------------------------------------------------------------------------- results
def test_results_panel_tables_and_plot_equal_build_report(qtbot, make_view, proj, tmp_path):
    with Project.open(proj) as p:                     # known ratings of three viewers
        if "res" not in [t.name for t in p.viewing_tests()]:
            create_test(proj, "res", TestDesign("naturalness", ["s051", "s052"], seed=1))
            rng = np.random.default_rng(5)
            mean = dict(zip(NAT_CONDITIONS, (8, 30, 33, 31, 38)))
            for viewer in ("v-a", "v-b", "v-c"):
                for s in p.stimuli("res"):
                    p.add_rating("res", viewer, s.stimulus,
                                 float(np.clip(round(rng.normal(mean[s.condition], 5)), 1, 50)))
        truth = build_report(p, "res")
    view = make_view(proj)
    rp = view.results_panel
    view.tabs.setCurrentWidget(rp)
    rp.test_combo.setCurrentText("res")
    qtbot.waitUntil(lambda: view.report is not None and view.report.name == "res")
    titles = [t for t, _, _ in rp.tables]
    assert titles[0].startswith("Table 3") and len(rp.tables) == len(truth.tables) == 3
    for (title, table, foot), ct in zip(rp.tables, truth.tables):
        assert foot.text().startswith(f"H = {ct.result.H:.2f} (df {ct.result.df})")
        for i, c in enumerate(ct.result.conditions):
            assert table.item(i, 0).text() == c.condition
            assert table.item(i, 2).text() == f"{c.median:.1f}"
            assert table.item(i, 4).text() == f"{c.z:.2f}"
    assert rp.dunn_table.rowCount() == 10             # 5 conditions: 10 pairs
    groups = truth.groups()
    assert rp.plot.names == list(NAT_CONDITIONS) and len(rp.plot.boxes) == 5
    for name, box in zip(rp.plot.names, rp.plot.boxes):
        assert box == box_stats(groups[name]) and box.n == 6
        assert box.median == pytest.approx(np.median(groups[name]))

    # exports: the raw ratings CSV reads back; the HTML holds the tables and the plot
    out = view.export_csv(tmp_path / "res.csv")
    with open(out, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 30 and {(r["viewer"], r["stimulus"], float(r["rating"])) for r in rows} \
        == {(r.viewer, r.stimulus, r.rating) for r in truth.ratings}
    html = view.export_html(tmp_path / "res.html").read_text()
    assert "Table 3" in html and "<svg" in html and f"{truth.tables[0].result.H:.2f}" in html

    # import into a second, unrated test of the same plan: the same tables; a bad file is a
    # message naming it, and nothing is imported
    with Project.open(proj) as p:
        if "res2" not in [t.name for t in p.viewing_tests()]:
            create_test(proj, "res2", TestDesign("naturalness", ["s051", "s052"], seed=1))
    view.load()
    view.tabs.setCurrentWidget(rp)
    rp.test_combo.setCurrentText("res2")
    bad = tmp_path / "bad.csv"
    bad.write_text("viewer,stimulus,condition,sentence,rating\nx,v99,random,s051,20\n")
    assert view.import_ratings(bad) == 0 and "bad.csv" in view.message.text()
    assert view.import_ratings(out) == 30
    assert view.report.name == "res2"
    assert view.report.tables[0].result.H == pytest.approx(truth.tables[0].result.H)
    assert rp.tables[0][2].text().startswith(f"H = {truth.tables[0].result.H:.2f}")


def test_the_main_window_shows_only_the_session_while_a_viewer_rates(qtbot, open_window, proj):
    """In the main window, a running session disables every other view's tab and the menus
    (a viewer cannot wander into the Codebook or Synthesis views); stopping frees them."""
    win = open_window(proj, size=(1200, 800))
    view = win.views["Evaluate"]
    win.tabs.setCurrentWidget(view)
    panel = _start(qtbot, view, "win")
    qtbot.waitUntil(lambda: panel.state in ("playing", "rating"), timeout=WAIT_MS)
    enabled = {win.tabs.tabText(i): win.tabs.isTabEnabled(i) for i in range(win.tabs.count())}
    assert enabled.pop("Evaluate") and not any(enabled.values())
    assert not win.menuBar().isEnabled()
    qtbot.mouseClick(panel.stop_button, LEFT)
    assert all(win.tabs.isTabEnabled(i) for i in range(win.tabs.count()))
    assert win.menuBar().isEnabled()
