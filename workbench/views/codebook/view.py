"""The Codebook view: inspect the synthesis codebook (paper Sections 3-3.1, Eq. 3-4, Table 1).

``PROJECT/codebook.npz`` is loaded when the session's project opens (the project folder is the
sample folder); **Build** runs :func:`core.codebook.build_codebook` in a background thread with
a progress bar and Cancel and saves the result there atomically. Shown:

* the phoneme similarity matrix ``S`` (Eq. 4) as a heatmap, in ARPAbet order or grouped by
  MPEG-4 viseme class; hovering reads a cell out, clicking selects the pair and overlays the
  two phonemes' mean trajectories ``P^i`` for the chosen parameter;
* Table 1: each phoneme's three most similar phonemes with their scores;
* the selected phoneme's observations (every sub-trajectory, the mean, +-1 sd, each context);
* a sentence's trajectory over its word and phone tiers (one time axis); clicking a phone
  selects it, moves the session to that sentence and the phone's centre frame, and shows a
  strip of its frames.

All values are in the codebook's normalised units (each parameter divided by its sd). The
state lives here; the panels (:mod:`workbench.views.codebook_panels`) only draw and signal.
The view's sentence / phone methods are in :mod:`workbench.views.codebook_navigation` and its
Build / Cancel methods in :mod:`workbench.views.codebook_build` (mixins of :class:`CodebookView`).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from PySide6 import QtCore, QtWidgets

from core.speech import IPA, VISEMES, viseme_of
from workbench.jobs import Job, error_text
from workbench.views.codebook_build import CODEBOOK_FILE, CodebookBuildMixin
from workbench.views.codebook_navigation import MAX_THUMBNAILS, CodebookNavigationMixin
from workbench.views.codebook_panels import (HeatmapPanel, PairPlot, PhonemePanel, RankTable,
                                             SentencePanel)

__all__ = ["CodebookView", "CODEBOOK_FILE", "NO_PROJECT_TEXT", "no_codebook_text",
           "viseme_order", "MAX_THUMBNAILS"]

NO_PROJECT_TEXT = "Open a project (a sample folder) to see its synthesis codebook."
ORDERS = ("arpabet", "viseme")


def no_codebook_text(directory) -> str:
    return (f"No codebook yet in {directory}.\nPress Build to make one (in the background), "
            f"or run  workbench codebook {directory}  and press Reload.")


def viseme_order(phonemes: list[str]) -> tuple[list[int], list[int]]:
    """Indices of ``phonemes`` grouped by viseme class (MPEG-4 order, members in class order)
    and the display positions where a new class starts (after the first)."""
    order, starts = [], []
    groups = {name: [] for name in VISEMES}
    rest = []
    for i, ph in enumerate(phonemes):
        try:
            groups[viseme_of(ph)].append(i)
        except (KeyError, ValueError):
            rest.append(i)
    for name, members in VISEMES.items():
        idx = sorted(groups[name], key=lambda i: members.index(phonemes[i]))
        if idx:
            if order:
                starts.append(len(order))
            order += idx
    if rest:
        if order:
            starts.append(len(order))
        order += rest
    return order, starts


class CodebookView(CodebookNavigationMixin, CodebookBuildMixin, QtWidgets.QWidget):
    """The "Codebook" tab.

    Parameters
    ----------
    session : workbench.session.Session (reads ``project``, ``media``, ``frame``; calls
        ``set_media`` / ``set_frame`` when a phone is clicked; reports on ``status``).
    build : optional callable ``(directory, progress=, cancel=) -> Codebook`` used by Build
        instead of :func:`core.codebook.build_codebook` (tests, other settings).

    Signals
    -------
    codebookChanged(object) : the codebook shown (or None).
    pairSelected(str, str) : a heatmap cell (row phoneme, column phoneme) or a rank was chosen.
    phonemeSelected(str) : the phoneme of the per-phoneme panel.
    observationSelected(int) : row of ``codebook.observations`` highlighted.
    sentenceSelected(str) : the sentence of the sentence panel.
    phoneSelected(str, int) : a phone of the phone tier (sentence id, index in its alignment).
    buildStarted(), buildProgress(float, str), buildFinished(object), buildFailed(str),
    buildCancelled().
    """

    codebookChanged = QtCore.Signal(object)
    pairSelected = QtCore.Signal(str, str)
    phonemeSelected = QtCore.Signal(str)
    observationSelected = QtCore.Signal(int)
    sentenceSelected = QtCore.Signal(str)
    phoneSelected = QtCore.Signal(str, int)
    buildStarted = QtCore.Signal()
    buildProgress = QtCore.Signal(float, str)
    buildFinished = QtCore.Signal(object)
    buildFailed = QtCore.Signal(str)
    buildCancelled = QtCore.Signal()

    def __init__(self, session, parent=None, *, build=None):
        super().__init__(parent)
        self.session = session
        self._build_fn = build
        self.codebook = None
        self.path: Path | None = None
        self.order_mode = "arpabet"
        self.order: list[int] = []            # display position -> codebook.phonemes index
        self.parameter = 0
        self.pair: tuple[str, str] | None = None
        self.phoneme: str | None = None
        self.observation: int | None = None   # row of codebook.observations
        self.obs_rows = np.zeros(0, int)      # observations of self.phoneme, in list order
        self.sentence: str | None = None
        self.phone_index = -1
        self.thread: Job | None = None
        self._build_dir: Path | None = None
        self._t0 = 0.0
        self._build_ui()
        app = QtWidgets.QApplication.instance()
        if app is not None:
            app.aboutToQuit.connect(self.shutdown)
        session.projectChanged.connect(self.load)
        session.mediaChanged.connect(self._media_changed)
        session.frameChanged.connect(self._frame_changed)
        self.load()

    # ------------------------------------------------------------------ layout
    def _build_ui(self) -> None:
        lay = QtWidgets.QVBoxLayout(self)
        bar = QtWidgets.QHBoxLayout()
        self.build_button = QtWidgets.QPushButton("Build")
        self.build_button.setToolTip("Build PROJECT/codebook.npz in the background (Sec. 3-3.1)")
        self.build_button.clicked.connect(lambda: self.start_build())
        self.cancel_button = QtWidgets.QPushButton("Cancel")
        self.cancel_button.setEnabled(False)
        self.cancel_button.clicked.connect(self.cancel_build)
        self.reload_button = QtWidgets.QPushButton("Reload")
        self.reload_button.setToolTip("Read PROJECT/codebook.npz again")
        self.reload_button.clicked.connect(lambda: self.load())
        self.progress_bar = QtWidgets.QProgressBar(minimum=0, maximum=100, value=0)
        self.progress_bar.setMaximumWidth(180)
        self.param_combo = QtWidgets.QComboBox()
        self.param_combo.setToolTip("p1..pk shape, q1..ql appearance parameters (sd units)")
        self.param_combo.currentIndexChanged.connect(self._param_picked)
        self.status_label = QtWidgets.QLabel("")
        self.status_label.setSizePolicy(QtWidgets.QSizePolicy.Policy.Ignored,
                                        QtWidgets.QSizePolicy.Policy.Preferred)
        for w in (self.build_button, self.cancel_button, self.progress_bar, self.reload_button,
                  QtWidgets.QLabel("Parameter"), self.param_combo):
            bar.addWidget(w)
        bar.addWidget(self.status_label, 1)
        lay.addLayout(bar)
        self.message = QtWidgets.QLabel(NO_PROJECT_TEXT, wordWrap=True,
                                        alignment=QtCore.Qt.AlignmentFlag.AlignCenter)
        self.message.setTextInteractionFlags(QtCore.Qt.TextInteractionFlag.TextSelectableByMouse)
        self.message.setStyleSheet("font-size: 14pt; padding: 20px;")
        lay.addWidget(self.message, 1)

        self.content = QtWidgets.QSplitter(QtCore.Qt.Orientation.Vertical)
        top = QtWidgets.QSplitter(QtCore.Qt.Orientation.Horizontal)
        self.heatmap = HeatmapPanel()
        self.pair_plot = PairPlot()
        self.rank_table = RankTable(3)
        for w in (self.heatmap, self.pair_plot, self.rank_table):
            top.addWidget(w)
        top.setSizes([460, 340, 360])
        bottom = QtWidgets.QSplitter(QtCore.Qt.Orientation.Horizontal)
        self.phoneme_panel = PhonemePanel()
        self.sentence_panel = SentencePanel()
        bottom.addWidget(self.phoneme_panel)
        bottom.addWidget(self.sentence_panel)
        bottom.setSizes([480, 680])
        self.content.addWidget(top)
        self.content.addWidget(bottom)
        self.content.setSizes([390, 420])
        lay.addWidget(self.content, 1)
        self.content.setVisible(False)

        self.heatmap.cellClicked.connect(self._cell_clicked)
        self.heatmap.orderChanged.connect(self.set_order)
        self.rank_table.phonemeClicked.connect(self.select_phoneme)
        self.rank_table.pairClicked.connect(self._cell_clicked)
        self.phoneme_panel.observationClicked.connect(
            lambda k: self.select_observation(int(self.obs_rows[k]))
            if 0 <= k < len(self.obs_rows) else None)
        self.sentence_panel.sentenceChosen.connect(self.select_sentence)
        self.sentence_panel.phoneClicked.connect(
            lambda k: self.select_phone(self.sentence, k) if self.sentence else None)

    # ------------------------------------------------------------------ loading
    def codebook_path(self) -> Path | None:
        p = self.session.project
        return None if p is None else Path(p.directory) / CODEBOOK_FILE

    def load(self, path=None) -> bool:
        """Read ``path`` (default ``PROJECT/codebook.npz``) and show it; False (with a message
        in the view and the status bar, the view emptied) if absent or unreadable."""
        from core.synthesis import Codebook

        path = Path(path) if path is not None else self.codebook_path()
        self.build_button.setEnabled(self.thread is None and self.session.project is not None)
        self.reload_button.setEnabled(path is not None)
        if path is None:
            self.set_codebook(None, NO_PROJECT_TEXT)
            return False
        if not path.exists():
            self.set_codebook(None, no_codebook_text(path.parent))
            return False
        try:
            cb = Codebook.load(path)
            self.set_codebook(cb, path=path)
        except Exception as exc:  # a corrupt file is a message, never a traceback
            text = (f"Cannot read the codebook {path}:\n{error_text(exc)}\n\n"
                    "Press Build to make a new one.")
            self.set_codebook(None, text)
            self._say(f"Cannot read {path.name}: {error_text(exc)}")
            return False
        self._say(f"Codebook {path.name}: {len(cb.sentences)} sentences, "
                  f"{len(cb.observations)} observations, {len(cb.phonemes)} phonemes")
        return True

    def set_codebook(self, codebook, message: str = "", path=None) -> None:
        """Show ``codebook`` (a core.codebook.Codebook), or ``message`` when it is None."""
        self.codebook, self.path = codebook, (Path(path) if path is not None else None)
        self.pair, self.phoneme, self.observation, self.sentence = None, None, None, None
        self.phone_index = -1
        self.message.setText(message)
        self.message.setVisible(codebook is None)
        self.content.setVisible(codebook is not None)
        self.param_combo.setEnabled(codebook is not None)
        if codebook is None:
            self.param_combo.blockSignals(True)
            self.param_combo.clear()
            self.param_combo.blockSignals(False)
            self.codebookChanged.emit(None)
            return
        cb = codebook
        self.param_combo.blockSignals(True)
        self.param_combo.clear()
        self.param_combo.addItems(self.parameter_names())
        self.parameter = 0
        self.param_combo.setCurrentIndex(0)
        self.param_combo.blockSignals(False)
        self.rank_table.set_table(cb.table(3))
        self._draw_heatmap()
        first = "P" if "P" in cb.phonemes else cb.phonemes[0]
        near = cb.most_similar(first, 1)
        self.select_pair(first, near[0][0] if near else first)
        self.select_phoneme(first)
        media = self.session.media
        sid = media.name if media is not None and media.name in cb.trajectories else None
        items = [(s, f"{s} ({sp})") for s, sp in zip(cb.sentences, cb.splits)]
        self.sentence_panel.set_sentences(items, sid or cb.sentences[0])
        self.select_sentence(sid or cb.sentences[0])
        self.codebookChanged.emit(cb)

    def parameter_names(self) -> list[str]:
        """'p1'..'pk' (shape) then 'q1'..'ql' (appearance)."""
        if self.codebook is None:
            return []
        k, K = self.codebook.n_shape, len(self.codebook.scale)
        return [f"p{i + 1}" for i in range(k)] + [f"q{i + 1}" for i in range(K - k)]

    # ------------------------------------------------------------------ selection
    def set_parameter(self, which) -> None:
        """The parameter drawn everywhere: an index into :meth:`parameter_names` or a name."""
        names = self.parameter_names()
        idx = names.index(which) if isinstance(which, str) else int(which)
        if not 0 <= idx < len(names):
            raise ValueError(f"no parameter {which!r}; the codebook has {', '.join(names)}")
        if self.param_combo.currentIndex() != idx:
            self.param_combo.setCurrentIndex(idx)   # comes back through _param_picked
            return
        self.parameter = idx
        if self.pair:
            self.select_pair(*self.pair, emit=False)
        if self.phoneme:
            self.select_phoneme(self.phoneme, emit=False)
        if self.sentence:
            self.select_sentence(self.sentence, force=True)

    def _param_picked(self, idx: int) -> None:
        if idx >= 0 and self.codebook is not None:
            self.set_parameter(idx)

    def set_order(self, mode: str) -> None:
        """Heatmap rows and columns in ``"arpabet"`` order or grouped by ``"viseme"`` class."""
        if mode not in ORDERS:
            raise ValueError(f"order must be one of {', '.join(ORDERS)}, got {mode!r}")
        self.order_mode = mode
        combo = self.heatmap.order_combo
        if combo.currentData() != mode:
            combo.blockSignals(True)
            combo.setCurrentIndex(combo.findData(mode))
            combo.blockSignals(False)
        self._draw_heatmap()

    def order_labels(self) -> list[str]:
        """The phonemes as the heatmap shows them, top to bottom (= left to right)."""
        return list(self.heatmap.labels)

    def _draw_heatmap(self) -> None:
        cb = self.codebook
        if cb is None:
            return
        if self.order_mode == "viseme":
            self.order, groups = viseme_order(cb.phonemes)
        else:
            self.order, groups = list(range(len(cb.phonemes))), []
        o = np.asarray(self.order, int)
        self.heatmap.set_matrix(cb.S[np.ix_(o, o)], [cb.phonemes[i] for i in o], groups)
        self.heatmap.set_selection(*(self.pair or (None, None)))

    def _cell_clicked(self, a: str, b: str) -> None:
        self.select_pair(a, b)
        self.select_phoneme(a)

    def select_pair(self, a: str, b: str, emit: bool = True) -> None:
        """Select the phoneme pair (a, b): outline it and overlay both mean trajectories."""
        cb = self.codebook
        i, j = cb.index(a), cb.index(b)
        a, b = cb.phonemes[i], cb.phonemes[j]
        self.pair = (a, b)
        self.heatmap.set_selection(a, b)
        m, N = self.parameter, cb.means.shape[1]
        name = self.parameter_names()[m]
        self.pair_plot.set_pair(np.linspace(0.0, 1.0, N), cb.means[i][:, m], cb.means[j][:, m],
                                (self._ph(a), self._ph(b)), name)
        self.pair_plot.setTitle(f"{a.lower()} - {b.lower()}: S = {cb.S[i, j]:.2f}")
        if emit:
            self.pairSelected.emit(a, b)

    @staticmethod
    def _ph(phone: str) -> str:
        return f"{phone.lower()} /{IPA.get(phone, phone)}/"

    def select_phoneme(self, phone: str, emit: bool = True) -> None:
        """Show every observation of ``phone`` (one curve each), their mean and +-1 sd."""
        cb = self.codebook
        if cb is None:
            return
        name = self.parameter_names()[self.parameter]
        if phone not in cb.phonemes:
            self.phoneme, self.obs_rows, self.observation = phone, np.zeros(0, int), None
            self.phoneme_panel.clear(f"<b>{self._ph(phone)}</b>: no observation in the training "
                                     "sentences (not in S)")
            if emit:
                self.phonemeSelected.emit(phone)
            return
        i, m, o = cb.index(phone), self.parameter, cb.observations
        rows = o.of(phone)
        self.phoneme, self.obs_rows, self.observation = cb.phonemes[i], rows, None
        curves = o.samples[rows][:, :, m]
        ctx = [f"{o.sentence[r]}: {o.left[r, 0].lower()} _ {o.right[r, 0].lower()}"
               f"   ({o.start[r]:.2f}-{o.end[r]:.2f} s)" for r in rows]
        N = cb.means.shape[1]
        self.phoneme_panel.set_observations(
            f"<b>{self._ph(cb.phonemes[i])}</b>: {len(rows)} observations of {name}, "
            f"v = {cb.v[i]:.2f}", np.linspace(0.0, 1.0, N), curves, cb.means[i][:, m],
            curves.std(axis=0) if len(rows) else np.zeros(N), ctx, name)
        if emit:
            self.phonemeSelected.emit(cb.phonemes[i])

    def select_observation(self, row: int) -> None:
        """Highlight observation ``row`` (of ``codebook.observations``) and show its sentence
        with the phone marked (the session is not moved)."""
        cb = self.codebook
        o = cb.observations
        if o.phone[row] != self.phoneme:
            self.select_phoneme(str(o.phone[row]))
        k = int(np.flatnonzero(self.obs_rows == row)[0])
        self.observation = int(row)
        self.phoneme_panel.highlight(k)
        sid, tok = str(o.sentence[row]), int(o.token[row])
        self.select_sentence(sid)
        seg = cb.alignments[sid].phones[tok]
        self.phone_index = tok
        self.sentence_panel.set_selected_phone(tok, seg.start, seg.end)
        self.observationSelected.emit(int(row))

    # ------------------------------------------------------------------ status
    def _say(self, text: str) -> None:
        self.status_label.setText(text)
        self.status_label.setToolTip(text)
        self.session.status.emit(text)

    def fit_view(self) -> None:
        """Re-fit the plots (the main window's screenshot calls it)."""
        if self.codebook is None:
            return
        n = len(self.heatmap.labels)
        self.heatmap.vb.setRange(QtCore.QRectF(0, 0, n, n), padding=0.0)
        for plot in (self.pair_plot, self.phoneme_panel.plot):
            plot.enableAutoRange()
        self.sentence_panel.traj_plot.enableAutoRange(axis="y")
