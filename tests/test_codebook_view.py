"""The Codebook view: real mouse clicks through qtbot on a sample project's codebook, offscreen."""
import shutil

import numpy as np
import pytest

pytest.importorskip("pytestqt")

from PySide6 import QtCore, QtGui  # noqa: E402

from core.speech import festival_available  # noqa: E402
from core.store import Project  # noqa: E402
from core.synthesis import Codebook, build_codebook  # noqa: E402
from workbench.session import Session  # noqa: E402
from workbench.views.codebook import CodebookView  # noqa: E402
from workbench.views.codebook.builder import CODEBOOK_FILE  # noqa: E402
from workbench.views.codebook.phoneme_panel import PHONE_ROLE, SORT_ROLE  # noqa: E402
from workbench.views.codebook.view import NO_PROJECT_TEXT  # noqa: E402

LEFT = QtCore.Qt.MouseButton.LeftButton
pytestmark = pytest.mark.skipif(not festival_available(), reason="Festival is not installed")


# ----------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def dirs(tmp_path_factory):
    """A 6-sentence sample folder with its codebook.npz, and a copy without it (``bare``)."""
    from core.sample import build_sample

    root = tmp_path_factory.mktemp("cbview")
    proj = root / "proj"
    build_sample(proj, seed=0, limit=6, n_annotated=10, workers=2)
    build_codebook(proj).save(proj / CODEBOOK_FILE)    # also trains and saves model.npz
    bare = root / "bare"
    shutil.copytree(proj, bare, ignore=shutil.ignore_patterns(CODEBOOK_FILE, "project.sqlite*"))
    return {"proj": proj, "bare": bare}


@pytest.fixture(scope="module")
def cb(dirs):
    return Codebook.load(dirs["proj"] / CODEBOOK_FILE)


@pytest.fixture
def make_view(qtbot):
    made = []

    def make(directory=None, **kw):
        session = Session()
        view = CodebookView(session, **kw)
        qtbot.addWidget(view)
        view.resize(1200, 800)
        view.show()
        qtbot.waitExposed(view)
        if directory is not None:
            session.open_project(Project.create_from_sample(directory))
        qtbot.wait(30)
        made.append((view, session))
        return view, session

    yield make
    for view, session in made:
        view.shutdown()
        if session.project is not None:
            session.project.close()


@pytest.fixture
def view(make_view, dirs):
    return make_view(dirs["proj"])[0]


def _copy(src, dst):
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("project.sqlite*"))
    return dst


def _cell_pos(view, row: str, col: str) -> QtCore.QPoint:
    """Viewport position of the centre of heatmap cell (row phoneme, column phoneme): the
    ImageItem's pixel (col + 0.5, row + 0.5) to view coordinates (its rect), the ViewBox's
    mapping to the scene (brought up to date first), the GraphicsView's to its viewport."""
    hm = view.heatmap
    r, c = hm.labels.index(row), hm.labels.index(col)
    item = hm.image.mapRectToParent(QtCore.QRectF(c, r, 1, 1)).center()   # view coordinates
    return hm.glw.mapFromScene(hm.vb.mapViewToScene(item))


def _click(qtbot, widget, pos):
    qtbot.mouseMove(widget, pos)
    qtbot.mouseClick(widget, LEFT, pos=pos)


def _tier_pos(view, k: int) -> QtCore.QPoint:
    sp = view.sentence_panel
    a, b = sp.phone_tier._starts[k], sp.phone_tier._ends[k]
    scene = sp.phone_plot.getViewBox().mapViewToScene(QtCore.QPointF(0.5 * (a + b), 0.5))
    return sp.glw.mapFromScene(scene)


def _pixels(widget) -> np.ndarray:
    img = widget.grab().toImage().convertToFormat(QtGui.QImage.Format.Format_RGB888)
    w, h, bpl = img.width(), img.height(), img.bytesPerLine()
    return np.frombuffer(img.constBits(), np.uint8, h * bpl).reshape(h, bpl)[:, :3 * w] \
        .reshape(h, w, 3).copy()


# ----------------------------------------------------------------------------- heatmap
@pytest.mark.parametrize("order", ["arpabet", "viseme"])
def test_clicking_a_heatmap_cell_selects_the_pair_and_overlays_their_means(qtbot, view, cb,
                                                                           order):
    view.heatmap.order_combo.setCurrentIndex(view.heatmap.order_combo.findData(order))
    q1 = view.parameter_names().index("q1")
    view.param_combo.setCurrentIndex(q1)
    assert view.parameter == q1 == cb.n_shape
    qtbot.wait(20)
    assert view.pair != ("M", "P")
    pos = _cell_pos(view, "M", "P")
    vp = view.heatmap.glw.viewport()
    qtbot.mouseMove(vp, pos)
    qtbot.wait(20)
    # (a phoneme with few observations says so after the score: test_codebook_few.py)
    assert view.heatmap.hover_label.text().startswith(f"m - p: {cb.similarity('M', 'P'):.2f}")
    with qtbot.waitSignal(view.pairSelected, timeout=2000) as sig:
        qtbot.mouseClick(vp, LEFT, pos=pos)
    assert sig.args == ["M", "P"]
    assert view.pair == ("M", "P")
    m, p = cb.index("M"), cb.index("P")
    (xa, ya), (xb, yb) = (c.getData() for c in view.pair_plot.curves)
    np.testing.assert_allclose(xa, np.linspace(0, 1, cb.means.shape[1]))
    np.testing.assert_array_equal(ya, cb.means[m][:, q1])
    np.testing.assert_array_equal(yb, cb.means[p][:, q1])
    assert not np.array_equal(ya, yb)
    # the row phoneme's observations fill the per-phoneme panel
    assert view.phoneme == "M"
    # a neighbouring cell is another pair: the mapping is exact, not approximate
    other = view.heatmap.labels[(view.heatmap.labels.index("P") + 1) % len(cb.phonemes)]
    with qtbot.waitSignal(view.pairSelected, timeout=2000) as sig:
        qtbot.mouseClick(vp, LEFT, pos=_cell_pos(view, "M", other))
    assert sig.args == ["M", other]


def test_viseme_order_groups_p_b_m_and_permutes_s(qtbot, view, cb):
    labels = view.order_labels()
    assert labels == cb.phonemes                          # ARPAbet order: not adjacent
    assert max(labels.index(x) for x in "PBM") - min(labels.index(x) for x in "PBM") > 2
    combo = view.heatmap.order_combo
    combo.setCurrentIndex(combo.findData("viseme"))
    labels = view.order_labels()
    assert sorted(labels) == sorted(cb.phonemes)
    pos = sorted(labels.index(x) for x in "PBM")
    assert pos == list(range(pos[0], pos[0] + 3))
    assert abs(labels.index("F") - labels.index("V")) == 1
    o = [cb.index(x) for x in labels]
    np.testing.assert_array_equal(view.heatmap.image.image, cb.S[np.ix_(o, o)])
    assert len(view.heatmap.separators.getData()[0]) > 0   # thin lines between classes
    for rows, cols in (("left", "bottom"), ("right", "top")):
        row_ticks = view.heatmap.plot.getAxis(rows)._tickLevels[0]
        assert row_ticks == view.heatmap.plot.getAxis(cols)._tickLevels[0]
    ticks = sorted(view.heatmap.plot.getAxis("left")._tickLevels[0]
                   + view.heatmap.plot.getAxis("right")._tickLevels[0])
    assert [t.rstrip("*") for _, t in ticks] == [x.lower() for x in labels]  # * few observed
    assert [v for v, _ in ticks] == [k + 0.5 for k in range(len(labels))]


# ----------------------------------------------------------------------------- rank table
def test_rank_table_first_row_matches_the_codebook_table_and_sorts(qtbot, view, cb):
    t, table = view.rank_table, cb.table()
    assert t.rowCount() == len(cb.phonemes)
    first = table[0]
    assert t.item(0, 0).data(PHONE_ROLE) == first["phone"]
    assert first["ipa"] in t.item(0, 0).text() and first["phone"] in t.item(0, 0).text()
    for c, rank in enumerate(first["ranks"], start=1):
        assert t.item(0, c).data(PHONE_ROLE) == rank["phone"]
        assert t.item(0, c).text().endswith(f"{rank['score']:.2f}")
        assert t.item(0, c).data(SORT_ROLE) == pytest.approx(rank["score"])
    header = t.horizontalHeader()
    x = header.sectionViewportPosition(1) + header.sectionSize(1) // 2
    qtbot.mouseClick(header.viewport(), LEFT, pos=QtCore.QPoint(x, header.height() // 2))
    scores = [t.item(r, 1).data(SORT_ROLE) for r in range(t.rowCount())]
    assert scores == sorted(scores) or scores == sorted(scores, reverse=True)
    assert scores != [r["ranks"][0]["score"] for r in table]


# ----------------------------------------------------------------------------- one phoneme
def test_phoneme_panel_draws_one_curve_per_observation_and_highlights_a_click(qtbot, view, cb):
    t = view.rank_table
    row = [t.item(r, 0).data(PHONE_ROLE) for r in range(t.rowCount())].index("AH")
    t.scrollToItem(t.item(row, 0))
    with qtbot.waitSignal(view.phonemeSelected, timeout=2000) as sig:
        qtbot.mouseClick(t.viewport(), LEFT, pos=t.visualItemRect(t.item(row, 0)).center())
    assert sig.args == ["AH"]
    rows = cb.observations.of("AH")
    panel = view.phoneme_panel
    assert len(rows) > 3 and len(panel.curves) == len(rows) == panel.list.count()
    for k, r in enumerate(rows):
        np.testing.assert_array_equal(panel.curves[k].getData()[1],
                                      cb.observations.samples[r][:, 0])
    np.testing.assert_array_equal(panel.mean_curve.getData()[1], cb.means[cb.index("AH")][:, 0])
    o = cb.observations
    k = 2
    item = panel.list.item(k)
    assert item.text().startswith(f"{o.sentence[rows[k]]}: {o.left[rows[k], 0].lower()} _ "
                                  f"{o.right[rows[k], 0].lower()}")
    with qtbot.waitSignal(view.observationSelected, timeout=2000) as sig:
        qtbot.mouseClick(panel.list.viewport(), LEFT, pos=panel.list.visualItemRect(item).center())
    assert sig.args == [int(rows[k])]
    assert panel.highlighted == k
    widths = [c.opts["pen"].widthF() for c in panel.curves]
    assert widths[k] > max(widths[:k] + widths[k + 1:])


# ----------------------------------------------------------------------------- sentence
def test_clicking_a_phone_selects_it_and_moves_the_session(qtbot, make_view, dirs, cb):
    view, session = make_view(dirs["proj"])
    assert session.media.name == "s001"
    combo = view.sentence_panel.combo
    combo.setCurrentIndex(combo.findData("s003"))
    assert view.sentence == "s003"
    al = cb.alignments["s003"]
    k = next(i for i in range(len(al.phones) // 2, len(al.phones))
             if al.phones[i].phone != "SIL" and al.phones[i].duration > 0.06)
    seg = al.phones[k]
    np.testing.assert_array_equal(view.sentence_panel.dots.getData()[0],
                                  cb.trajectories["s003"].times)
    with qtbot.waitSignal(view.phoneSelected, timeout=2000) as sig:
        _click(qtbot, view.sentence_panel.glw.viewport(), _tier_pos(view, k))
    assert sig.args == ["s003", k]
    assert view.phoneme == seg.phone and view.phone_index == k
    assert session.media.name == "s003"
    fps = session.media.fps
    assert session.frame == int(round(0.5 * (seg.start + seg.end) * fps))
    frames = view.sentence_panel.thumb_frames
    assert 1 <= len(frames) <= 8 and len(view.sentence_panel.thumbs) == len(frames)
    assert all(seg.start - 1 / fps <= i / fps <= seg.end + 1 / fps for i in frames)
    assert not view.sentence_panel.thumbs[0].pixmap().isNull()
    # the session moving elsewhere moves the sentence panel (other views drive it too)
    session.set_media(session.project.get_media("s004"))
    assert view.sentence == "s004"


# ----------------------------------------------------------------------------- files
def test_no_project_and_no_codebook_say_how_to_build_it(qtbot, make_view, dirs, tmp_path):
    view, _ = make_view(None)
    assert view.message.isVisible() and view.message.text() == NO_PROJECT_TEXT
    assert not view.build_button.isEnabled()
    view, _ = make_view(_copy(dirs["bare"], tmp_path / "p"))
    assert view.codebook is None and view.message.isVisible() and not view.content.isVisible()
    assert "Build" in view.message.text() and "workbench codebook" in view.message.text()
    assert view.build_button.isEnabled()


def test_build_button_builds_in_the_background_and_shows_it(qtbot, make_view, dirs, tmp_path):
    d = _copy(dirs["bare"], tmp_path / "p")
    view, session = make_view(d)
    progress = []
    view.buildProgress.connect(lambda f, m: progress.append(f))
    qtbot.mouseClick(view.build_button, LEFT)
    assert view.is_building() and not view.build_button.isEnabled()
    assert view.cancel_button.isEnabled()
    qtbot.waitUntil(lambda: view.codebook is not None, timeout=120_000)
    qtbot.waitUntil(lambda: not view.is_building(), timeout=10_000)
    assert (d / CODEBOOK_FILE).exists()
    assert not [p for p in d.iterdir() if p.name.endswith(".tmp")]   # written atomically
    np.testing.assert_array_equal(Codebook.load(d / CODEBOOK_FILE).S, view.codebook.S)
    assert len(progress) > 3 and view.progress_bar.value() == 100
    assert view.content.isVisible() and not view.message.isVisible()
    assert view.heatmap.image.image.shape == (len(view.codebook.phonemes),) * 2
    assert view.rank_table.rowCount() == len(view.codebook.phonemes)


def test_cancel_stops_the_build_and_writes_nothing(qtbot, make_view, dirs, tmp_path):
    d = _copy(dirs["bare"], tmp_path / "p")
    view, _ = make_view(d)
    with qtbot.waitSignal(view.buildCancelled, timeout=60_000):
        qtbot.mouseClick(view.build_button, LEFT)
        qtbot.mouseClick(view.cancel_button, LEFT)
    qtbot.waitUntil(lambda: not view.is_building(), timeout=10_000)
    assert view.codebook is None and not (d / CODEBOOK_FILE).exists()
    assert "cancelled" in view.status_label.text()
    assert view.build_button.isEnabled() and not view.cancel_button.isEnabled()


def test_a_failing_build_is_a_message(qtbot, make_view, tmp_path):
    view, session = make_view(None)
    session.open_project(Project.create(tmp_path / "empty"))
    with qtbot.waitSignal(view.buildFailed, timeout=30_000) as sig:
        qtbot.mouseClick(view.build_button, LEFT)
    assert "no talker has annotated frames" in sig.args[0]
    assert "failed" in view.message.text() and view.message.isVisible()
    qtbot.waitUntil(lambda: not view.is_building(), timeout=10_000)


@pytest.mark.parametrize("content", ["garbage", "other npz"])
def test_a_corrupt_codebook_shows_a_clear_message(qtbot, make_view, dirs, tmp_path, content):
    d = _copy(dirs["bare"], tmp_path / "p")
    if content == "garbage":
        (d / CODEBOOK_FILE).write_bytes(b"this is not a zip file" * 10)
    else:
        np.savez(d / CODEBOOK_FILE, S=np.eye(3))
    messages = []
    session = Session()
    session.status.connect(messages.append)
    view = CodebookView(session)
    qtbot.addWidget(view)
    view.show()
    session.open_project(Project.create_from_sample(d))
    try:
        assert view.codebook is None and view.message.isVisible()
        assert "Cannot read the codebook" in view.message.text()
        assert str(d / CODEBOOK_FILE) in view.message.text()
        assert "Build" in view.message.text()
        assert any(CODEBOOK_FILE in m for m in messages)
    finally:
        session.project.close()


# ----------------------------------------------------------------------------- picture
def test_screenshot_is_not_blank(qtbot, view):
    view.select_phone("s002", 6)
    qtbot.wait(50)
    px = _pixels(view)
    assert px.shape[0] > 500 and px.shape[1] > 1000
    assert px.std() > 20
    assert len(np.unique(px.reshape(-1, 3), axis=0)) > 500
    heat = _pixels(view.heatmap.glw)
    assert len(np.unique(heat.reshape(-1, 3), axis=0)) > 100   # the colour map, not a blank box
    assert view.sentence_panel.thumbs
