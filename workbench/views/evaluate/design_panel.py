"""The Design part of the Evaluate view (:class:`DesignPanel`): the stored viewing tests
(:class:`TestList`), the form defining a new one (:class:`DesignForm`: name, design, held-out
sentences, conditions, audio, face, replays, break every K, seed) with Create, and Render
stimuli with a progress bar and Cancel. The panel emits what the user asks for;
:class:`workbench.views.evaluate.view.EvaluateView` does the work.
"""
from __future__ import annotations

from PySide6 import QtCore, QtWidgets

from core.viewing.design import AUDIO, DESIGN_CONDITIONS, EXTRA_CONDITIONS, FACES, TestDesign
from workbench.jobs import JobBar

__all__ = ["TestList", "DesignForm", "DesignPanel"]

_CHECKED, _UNCHECKED = QtCore.Qt.CheckState.Checked, QtCore.Qt.CheckState.Unchecked
_DESIGN_LABELS = {"naturalness": "naturalness (Section 5.2: random, N = 1, 3, 5, original)",
                  "dscqs": "paired DSCQS (Section 5.1: unsmoothed vs smoothed)"}
_AUDIO_LABELS = {"original": "the sentence's own recording", "festival": "Festival's voice"}
_FACE_LABELS = {"black": "the face on black", "video": "in the talker's video"}
_CONDITION_TIPS = {"search": "unit selection over the whole sentence (the default synthesiser)",
                   "learned": "the learned sliding-window predictor (needs the project's "
                              "predictor: Train predictor in the Synthesis view)"}


class TestList(QtWidgets.QTableWidget):
    """The stored tests: name, design, version, stimuli rendered, viewers, ratings.

    Signal ``testSelected(str)``."""

    testSelected = QtCore.Signal(str)
    HEADERS = ["Name", "Design", "Version", "Rendered", "Viewers", "Ratings"]

    def __init__(self, parent=None):
        super().__init__(0, len(self.HEADERS), parent)
        self.setHorizontalHeaderLabels(self.HEADERS)
        self.verticalHeader().setVisible(False)
        self.setEditTriggers(QtWidgets.QAbstractItemView.EditTrigger.NoEditTriggers)
        self.setSelectionBehavior(QtWidgets.QAbstractItemView.SelectionBehavior.SelectRows)
        self.setSelectionMode(QtWidgets.QAbstractItemView.SelectionMode.SingleSelection)
        self.horizontalHeader().setStretchLastSection(True)
        self.itemSelectionChanged.connect(self._selected)

    def set_rows(self, rows: list[tuple], select: str | None = None) -> None:
        """``rows``: (name, design, version, n_rendered, n_stimuli, n_viewers, n_ratings)."""
        keep = select or self.selected()
        self.blockSignals(True)
        self.setRowCount(len(rows))
        for i, (name, design, version, done, total, viewers, ratings) in enumerate(rows):
            cells = [name, design, str(version), f"{done} of {total}", str(viewers), str(ratings)]
            for j, text in enumerate(cells):
                self.setItem(i, j, QtWidgets.QTableWidgetItem(text))
        self.resizeColumnsToContents()
        self.blockSignals(False)
        names = [r[0] for r in rows]
        if keep in names:
            self.selectRow(names.index(keep))
        elif rows:
            self.selectRow(0)

    def selected(self) -> str:
        rows = self.selectionModel().selectedRows() if self.selectionModel() else []
        return self.item(rows[0].row(), 0).text() if rows else ""

    def _selected(self) -> None:
        name = self.selected()
        if name:
            self.testSelected.emit(name)


class DesignForm(QtWidgets.QWidget):
    """The definition of a new test. :meth:`design` makes the :class:`TestDesign`
    (:class:`core.viewing.DesignError` if it cannot be made).

    Signals: ``createClicked()``, ``pickClicked(int count, int seed)`` (check ``count``
    held-out sentences drawn with the seed)."""

    createClicked = QtCore.Signal()
    pickClicked = QtCore.Signal(int, int)

    def __init__(self, parent=None):
        super().__init__(parent)
        form = QtWidgets.QFormLayout(self)
        self.name_edit = QtWidgets.QLineEdit()
        self.name_edit.setPlaceholderText("e.g. naturalness-1")
        form.addRow("Name", self.name_edit)
        self.design_combo = QtWidgets.QComboBox()
        for d in ("naturalness", "dscqs"):
            self.design_combo.addItem(_DESIGN_LABELS[d], d)
        self.design_combo.currentIndexChanged.connect(lambda _i: self._fill_conditions())
        form.addRow("Design", self.design_combo)
        self.sentence_list = QtWidgets.QListWidget()
        self.sentence_list.setMinimumHeight(110)
        pick = QtWidgets.QHBoxLayout()
        self.all_button = QtWidgets.QPushButton("All")
        self.all_button.clicked.connect(lambda: self.check_sentences(None))
        self.count_spin = QtWidgets.QSpinBox()
        self.count_spin.setRange(1, 999)
        self.pick_button = QtWidgets.QPushButton("Pick at random")
        self.pick_button.setToolTip("Check this many held-out sentences, drawn with the seed")
        self.pick_button.clicked.connect(
            lambda: self.pickClicked.emit(self.count_spin.value(), self.seed_spin.value()))
        pick.addWidget(self.all_button)
        pick.addWidget(self.count_spin)
        pick.addWidget(self.pick_button)
        pick.addStretch(1)
        box = QtWidgets.QVBoxLayout()
        box.addWidget(self.sentence_list)
        box.addLayout(pick)
        form.addRow("Held-out sentences", box)
        self.condition_list = QtWidgets.QListWidget()
        self.condition_list.setFlow(QtWidgets.QListView.Flow.LeftToRight)
        self.condition_list.setFixedHeight(34)
        form.addRow("Conditions", self.condition_list)
        self.audio_combo = QtWidgets.QComboBox()
        for a in AUDIO:
            self.audio_combo.addItem(_AUDIO_LABELS.get(a, a), a)
        form.addRow("Audio", self.audio_combo)
        self.face_combo = QtWidgets.QComboBox()
        for f in FACES:
            self.face_combo.addItem(_FACE_LABELS.get(f, f), f)
        form.addRow("Face", self.face_combo)
        self.replays_spin = QtWidgets.QSpinBox()
        self.replays_spin.setRange(0, 10)
        self.replays_spin.setValue(1)
        form.addRow("Replays allowed", self.replays_spin)
        self.break_spin = QtWidgets.QSpinBox()
        self.break_spin.setRange(0, 1000)
        self.break_spin.setValue(10)
        self.break_spin.setSpecialValueText("no breaks")
        form.addRow("Break every (trials)", self.break_spin)
        self.seed_spin = QtWidgets.QSpinBox()
        self.seed_spin.setRange(0, 2**31 - 1)
        form.addRow("Seed", self.seed_spin)
        row = QtWidgets.QHBoxLayout()
        self.create_button = QtWidgets.QPushButton("Create test")
        self.create_button.clicked.connect(self.createClicked)
        self.replace_check = QtWidgets.QCheckBox("replace a test of this name (if unrated)")
        row.addWidget(self.create_button)
        row.addWidget(self.replace_check)
        row.addStretch(1)
        form.addRow(row)
        self._fill_conditions()

    # ------------------------------------------------------------------ contents
    def set_sentences(self, sentences: list[tuple[str, str]]) -> None:
        """The codebook's held-out sentences as (ID, text), all checked."""
        self.sentence_list.clear()
        for sid, text in sentences:
            it = QtWidgets.QListWidgetItem(f"{sid}  {text}".strip())
            it.setData(QtCore.Qt.ItemDataRole.UserRole, sid)
            it.setFlags(it.flags() | QtCore.Qt.ItemFlag.ItemIsUserCheckable)
            it.setCheckState(_CHECKED)
            self.sentence_list.addItem(it)
        self.count_spin.setRange(1, max(len(sentences), 1))
        self.count_spin.setValue(max(len(sentences), 1))

    def check_sentences(self, ids) -> None:
        """Check exactly ``ids`` (None: all)."""
        for i in range(self.sentence_list.count()):
            it = self.sentence_list.item(i)
            on = ids is None or it.data(QtCore.Qt.ItemDataRole.UserRole) in ids
            it.setCheckState(_CHECKED if on else _UNCHECKED)

    def sentences(self) -> list[str]:
        return [self.sentence_list.item(i).data(QtCore.Qt.ItemDataRole.UserRole)
                for i in range(self.sentence_list.count())
                if self.sentence_list.item(i).checkState() == _CHECKED]

    def _fill_conditions(self) -> None:
        """The design's conditions, checked; a naturalness test may add the sentence-level
        search and the learned predictor (unchecked: the paper's test has neither)."""
        d = self.design_combo.currentData()
        self.condition_list.clear()
        extra = EXTRA_CONDITIONS if d == "naturalness" else ()
        for c in DESIGN_CONDITIONS[d] + extra:
            it = QtWidgets.QListWidgetItem(c)
            flags = it.flags()
            if d == "dscqs":   # a pair: both, always
                flags &= ~QtCore.Qt.ItemFlag.ItemIsUserCheckable
            else:
                flags |= QtCore.Qt.ItemFlag.ItemIsUserCheckable
            it.setFlags(flags)
            it.setCheckState(_UNCHECKED if c in extra else _CHECKED)
            if c in _CONDITION_TIPS:
                it.setToolTip(_CONDITION_TIPS[c])
            self.condition_list.addItem(it)

    def conditions(self) -> list[str]:
        return [self.condition_list.item(i).text() for i in range(self.condition_list.count())
                if self.condition_list.item(i).checkState() == _CHECKED]

    def set_values(self, *, name=None, design=None, sentences=None, conditions=None, audio=None,
                   face=None, replays=None, break_every=None, seed=None) -> None:
        """Fill the form (scripts, tests)."""
        if name is not None:
            self.name_edit.setText(name)
        if design is not None:
            self.design_combo.setCurrentIndex(self.design_combo.findData(design))
        if sentences is not None:
            self.check_sentences(sentences)
        if conditions is not None:
            for i in range(self.condition_list.count()):
                it = self.condition_list.item(i)
                it.setCheckState(_CHECKED if it.text() in conditions else _UNCHECKED)
        for combo, v in ((self.audio_combo, audio), (self.face_combo, face)):
            if v is not None:
                combo.setCurrentIndex(combo.findData(v))
        for spin, v in ((self.replays_spin, replays), (self.break_spin, break_every),
                        (self.seed_spin, seed)):
            if v is not None:
                spin.setValue(int(v))

    def name(self) -> str:
        return self.name_edit.text().strip()

    def design(self) -> TestDesign:
        """The :class:`TestDesign` of the form (DesignError when it cannot be made)."""
        return TestDesign(self.design_combo.currentData(), self.sentences(),
                          conditions=self.conditions(), audio=self.audio_combo.currentData(),
                          face=self.face_combo.currentData(), replays=self.replays_spin.value(),
                          break_every=self.break_spin.value(), seed=self.seed_spin.value())


class DesignPanel(QtWidgets.QWidget):
    """The test list, the form, and the render row (Render stimuli, progress bar, Cancel).

    Signals: ``renderClicked(str test)``, ``testSelected(str)``, and the form's
    ``createClicked()`` / ``pickClicked(int, int)``."""

    renderClicked = QtCore.Signal(str)
    testSelected = QtCore.Signal(str)

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QHBoxLayout(self)
        left = QtWidgets.QVBoxLayout()
        head = QtWidgets.QHBoxLayout()
        cap = QtWidgets.QLabel("Stored viewing tests")
        cap.setStyleSheet("font-weight: bold;")
        head.addWidget(cap)
        head.addStretch(1)
        left.addLayout(head)
        self.test_list = TestList()
        left.addWidget(self.test_list, 1)
        self.detail = QtWidgets.QLabel("")
        self.detail.setWordWrap(True)
        self.detail.setTextInteractionFlags(QtCore.Qt.TextInteractionFlag.TextSelectableByMouse)
        left.addWidget(self.detail)
        rrow = QtWidgets.QHBoxLayout()
        self.render_button = QtWidgets.QPushButton("Render stimuli")
        self.render_button.setToolTip("Render the selected test's stimuli (mp4 with sound) into "
                                      "the project, in the background; resumes where it stopped")
        self.render_button.clicked.connect(lambda: self.renderClicked.emit(
            self.test_list.selected()))
        self.job_bar = JobBar()
        rrow.addWidget(self.render_button)
        rrow.addWidget(self.job_bar, 1)
        left.addLayout(rrow)
        lay.addLayout(left, 1)
        right = QtWidgets.QVBoxLayout()
        cap2 = QtWidgets.QLabel("New test")
        cap2.setStyleSheet("font-weight: bold;")
        right.addWidget(cap2)
        self.form = DesignForm()
        right.addWidget(self.form)
        right.addStretch(1)
        lay.addLayout(right, 1)
        self.test_list.testSelected.connect(self.testSelected)
        self.createClicked, self.pickClicked = self.form.createClicked, self.form.pickClicked
        self.render_button.setEnabled(False)
