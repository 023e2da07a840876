"""What a codebook holds and leaves out, for the Codebook view (issue 25 point 2, issue 21).

Two lines under the control bar:

* its sentences, the held-out ones and the recordings it left out with why
  (``codebook.settings["left_out"]``, :func:`core.store.provenance.left_out_recordings` at
  build time), e.g. "351 training sentences; 39 held out; 2 left out (2 stale: tracked by an
  older model)", with **Details...** (a dialog listing each with its reason and message) and
  **Re-track these** (Track all... with the stale, untracked and partly tracked ones checked);
  when some of those are tracked by the current model since the build, the line says so and
  asks for Build;
* which part the phonemes are compared on: the speech part (``codebook.speech``: "10 of 62
  directions") or all parameters (a codebook built before the speech split: rebuild).

:func:`left_out_text` and :func:`compare_text` are plain functions (tested without a window).
"""
from __future__ import annotations

from PySide6 import QtCore, QtWidgets

__all__ = ["CodebookInfo", "LeftOutDialog", "left_out_text", "compare_text", "REASON_TEXT"]

#: a reason, as the summary line words it (count first)
REASON_TEXT = {"stale": "stale: tracked by an older model", "untracked": "not tracked",
               "partial": "partly tracked", "unfitted": "with frames the tracker could not fit",
               "no alignment": "without alignment"}


def left_out_entries(codebook) -> list[dict]:
    """The codebook's ``settings["left_out"]`` (dicts: name, reason, message, model_ids,
    retrack), [] if it has none."""
    return [dict(x) for x in (codebook.settings.get("left_out") or []) if isinstance(x, dict)]


def left_out_text(codebook, tracked_since: int = 0) -> str:
    """"N training sentences; H held out; K left out (reasons)" for ``codebook``;
    ``tracked_since``: how many of the re-trackable left-out ones the current model has
    tracked since it was built."""
    n_train, n_test = codebook.splits.count("train"), codebook.splits.count("test")
    parts = [f"{n_train} training sentence{'s' * (n_train != 1)}", f"{n_test} held out"]
    if "left_out" not in codebook.settings:
        src = codebook.settings.get("landmarks_source", "")
        parts.append("from the sample's own landmarks" if "truth" in str(src)
                     else "no list of left-out recordings (built before it was kept)")
        return "; ".join(parts)
    out = [x for x in left_out_entries(codebook) if x.get("reason") != "held out"]
    if not out:
        parts.append("no recording left out")
        return "; ".join(parts)
    counts: dict[str, int] = {}
    for x in out:
        counts[x["reason"]] = counts.get(x["reason"], 0) + 1
    order = list(REASON_TEXT)                 # what re-tracking brings in first
    why = ", ".join(f"{counts[r]} {REASON_TEXT.get(r, r)}" for r in sorted(
        counts, key=lambda r: order.index(r) if r in order else len(order)))
    text = "; ".join(parts) + f"; {len(out)} left out ({why})"
    if tracked_since:
        text += (f"; {tracked_since} of them tracked by the current model since: Build again "
                 "to bring them in")
    return text


def compare_text(codebook) -> str:
    """Which part of the parameters the phoneme similarities compare."""
    sp = codebook.speech
    K = len(codebook.scale)
    if sp is not None and codebook.settings.get("compare") == "speech":
        return (f"Phonemes compared on the speech part: {sp.n_speech} of {K} directions "
                f"(the phone context predicts at least {100 * sp.threshold:.0f}% of their "
                "variance; head pose, blinks and lighting left out)")
    if "compare" not in codebook.settings:
        return ("Phonemes compared on all parameters (codebook built before the speech "
                "split: rebuild to compare the speech part only)")
    return ("Phonemes compared on all parameters (no speech split: it needs at least two "
            "training sentences)")


class LeftOutDialog(QtWidgets.QDialog):
    """Every recording the codebook left out (and the held-out ones), with why."""

    COLUMNS = ("Recording", "Reason", "What is true")

    def __init__(self, entries: list[dict], summary: str, parent=None):
        super().__init__(parent)
        self.setWindowTitle("Recordings the codebook left out")
        self.resize(760, 420)
        lay = QtWidgets.QVBoxLayout(self)
        head = QtWidgets.QLabel(summary, wordWrap=True)
        lay.addWidget(head)
        order = sorted(entries, key=lambda x: (x.get("reason") == "held out", x["name"]))
        self.table = QtWidgets.QTableWidget(len(order), len(self.COLUMNS))
        self.table.setHorizontalHeaderLabels(self.COLUMNS)
        self.table.setEditTriggers(QtWidgets.QAbstractItemView.EditTrigger.NoEditTriggers)
        self.table.verticalHeader().setVisible(False)
        for i, x in enumerate(order):
            for j, text in enumerate((x["name"], x.get("reason", ""), x.get("message", ""))):
                it = QtWidgets.QTableWidgetItem(text)
                it.setToolTip(text)
                self.table.setItem(i, j, it)
        self.table.resizeColumnsToContents()
        self.table.horizontalHeader().setStretchLastSection(True)
        lay.addWidget(self.table, 1)
        buttons = QtWidgets.QDialogButtonBox(QtWidgets.QDialogButtonBox.StandardButton.Close)
        buttons.rejected.connect(self.reject)
        lay.addWidget(buttons)


class CodebookInfo(QtWidgets.QWidget):
    """The two lines (left out, compared part) and the Details... / Re-track these buttons.

    Signals: ``retrackRequested(list)`` (the names to re-track)."""

    retrackRequested = QtCore.Signal(list)

    def __init__(self, parent=None):
        super().__init__(parent)
        self.codebook = None
        self.entries: list[dict] = []
        lay = QtWidgets.QGridLayout(self)
        lay.setContentsMargins(4, 0, 4, 0)
        self.left_out_label = QtWidgets.QLabel("", wordWrap=True)
        self.left_out_label.setTextInteractionFlags(
            QtCore.Qt.TextInteractionFlag.TextSelectableByMouse)
        self.compare_label = QtWidgets.QLabel("", wordWrap=True)
        self.compare_label.setToolTip(
            "The speech part: the directions of the parameter space whose variance the phone "
            "context (13 frames of phone labels) predicts; head turn, nod, blinks and lighting "
            "are the rest, and do not enter the phoneme similarities, Table 1 or unit "
            "selection's comparisons")
        self.details_button = QtWidgets.QPushButton("Details...")
        self.details_button.setToolTip("Every recording the codebook left out, with why")
        self.retrack_button = QtWidgets.QPushButton("Re-track these...")
        self.retrack_button.setToolTip("Track all... with the stale, untracked and partly "
                                       "tracked recordings checked; then Build again")
        self.details_button.clicked.connect(self.show_details)
        self.retrack_button.clicked.connect(
            lambda: self.retrackRequested.emit(self.retrack_names()))
        lay.addWidget(self.left_out_label, 0, 0)
        lay.addWidget(self.details_button, 0, 1)
        lay.addWidget(self.retrack_button, 0, 2)
        lay.addWidget(self.compare_label, 1, 0, 1, 3)
        lay.setColumnStretch(0, 1)
        self.set_codebook(None)

    failed = False         # the line is about a failed Build (set_failed), not the codebook

    def set_codebook(self, codebook, tracked_since: int = 0) -> None:
        self.codebook, self.failed = codebook, False
        self.setVisible(codebook is not None)
        if codebook is None:
            self.entries = []
            return
        self.entries = left_out_entries(codebook)
        self.left_out_label.setText(left_out_text(codebook, tracked_since))
        self.compare_label.setText(compare_text(codebook))
        self.details_button.setVisible(bool(self.entries))
        self.retrack_button.setVisible(bool(self.retrack_names()))

    def set_failed(self, entries: list[dict]) -> None:
        """A Build failed for want of tracked sentences: what the project leaves out now
        (``left_out_recordings`` of the latest model, as dicts), with Re-track these."""
        out = [x for x in entries if x.get("reason") != "held out"]
        self.failed = True
        self.entries = list(entries)
        if not out:
            self.left_out_label.setText("Every recording is now tracked by the current model: "
                                        "press Build")
            self.details_button.setVisible(bool(entries))
            self.retrack_button.setVisible(False)
            self.setVisible(True)
            return
        counts: dict[str, int] = {}
        for x in out:
            counts[x["reason"]] = counts.get(x["reason"], 0) + 1
        order = list(REASON_TEXT)
        why = ", ".join(f"{counts[r]} {REASON_TEXT.get(r, r)}" for r in sorted(
            counts, key=lambda r: order.index(r) if r in order else len(order)))
        self.left_out_label.setText(f"Build found no training sentence to use: {len(out)} "
                                    f"recordings left out ({why})"
                                    + ("; re-track them, then Build" if self.retrack_names()
                                       else ""))
        cb = self.codebook
        built_on = None if cb is None else cb.settings.get("model_id")
        self.compare_label.setText("" if cb is None else "The codebook shown is the one built "
                                   "before" + (f" (on model id {built_on})." if built_on
                                               is not None else "."))
        self.details_button.setVisible(True)
        self.retrack_button.setVisible(bool(self.retrack_names()))
        self.setVisible(True)

    def retrack_names(self) -> list[str]:
        """The left-out recordings re-tracking would bring in (stale, untracked, partly)."""
        return [x["name"] for x in self.entries if x.get("retrack")]

    def show_details(self) -> LeftOutDialog:
        dlg = LeftOutDialog(self.entries, self.left_out_label.text(), self)
        dlg.setAttribute(QtCore.Qt.WidgetAttribute.WA_DeleteOnClose)
        dlg.open()
        self.details = dlg
        return dlg
