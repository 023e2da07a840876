"""The Codebook view: inspect the synthesis codebook (paper Sections 3-3.1, Eq. 3-4, Table 1).

``PROJECT/codebook.npz`` is loaded when the session's project opens (the project folder is the
sample folder); **Build** runs :func:`core.synthesis.build_codebook` in a background thread with
a progress bar and Cancel and saves the result there atomically. Shown:

* the phoneme similarity matrix ``S`` (Eq. 4) as a heatmap, in ARPAbet order or grouped by
  MPEG-4 viseme class; hovering reads a cell out, clicking selects the pair and overlays the
  two phonemes' mean trajectories ``P^i`` for the chosen parameter;
* Table 1: each phoneme's three most similar phonemes with their scores;
* the selected phoneme's observations (every sub-trajectory, the mean, +-1 sd, each context);
* a sentence's trajectory over its word and phone tiers (one time axis); clicking a phone
  selects it, moves the session to that sentence and the phone's centre frame, and shows a
  strip of its frames.

All values are in the codebook's normalised units (each parameter divided by its sd).
:class:`CodebookView` holds the state (codebook, parameter, order, the pair, phoneme,
observation, sentence and phone selected) and wires parts that own their widgets and emit
signals: the :class:`~.controls.ControlBar`, the :class:`~.heatmap.HeatmapPanel` and
:class:`~.heatmap.PairPlot`, the :class:`~.phoneme_panel.RankTable` and
:class:`~.phoneme_panel.PhonemePanel`, the :class:`~.sentence_panel.SentencePanel`, and the
:class:`~.builder.CodebookBuilder` that runs Build; :mod:`workbench.views.codebook.navigation`
does the sums of sentence and phone navigation.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from PySide6 import QtCore, QtWidgets

from core.speech import IPA
from workbench.jobs import error_text
from workbench.views.codebook.builder import CODEBOOK_FILE, CodebookBuilder
from workbench.views.codebook.controls import ControlBar
from workbench.views.codebook.heatmap import HeatmapPanel, PairPlot, viseme_order
from workbench.views.codebook.left_out import CodebookInfo
from workbench.views.codebook.navigation import (phone_frames, read_thumbnails, sentence_text,
                                                 sentence_tiers)
from workbench.views.codebook.phoneme_panel import PhonemePanel, RankTable
from workbench.views.codebook.sentence_panel import SentencePanel

__all__ = ["CodebookView", "NO_PROJECT_TEXT", "no_codebook_text"]

NO_PROJECT_TEXT = "Open a project (a sample folder) to see its synthesis codebook."
ORDERS = ("arpabet", "viseme")


def no_codebook_text(directory) -> str:
    return (f"No codebook yet in {directory}.\nPress Build to make one (in the background), "
            f"or run  workbench codebook {directory}: the view shows it when it is built.")


def _stamp(path: Path) -> tuple | None:
    try:
        st = Path(path).stat()
    except OSError:
        return None
    return (st.st_mtime_ns, st.st_size, st.st_ino)


class CodebookView(QtWidgets.QWidget):
    """The "Codebook" tab.

    Parameters
    ----------
    session : workbench.session.Session (reads ``project``, ``media``, ``frame``; calls
        ``set_media`` / ``set_frame`` when a phone is clicked; reports on ``status``).
    build : optional callable ``(directory, progress=, cancel=) -> Codebook`` used by Build
        instead of :func:`core.synthesis.build_codebook` (tests, other settings).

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
        self.builder = CodebookBuilder(self, build)
        self._build_ui()
        app = QtWidgets.QApplication.instance()
        if app is not None:
            app.aboutToQuit.connect(self.shutdown)
        session.projectChanged.connect(self.load)
        session.dataChanged.connect(self._data_changed)
        session.mediaChanged.connect(self._media_changed)
        session.frameChanged.connect(self._frame_changed)
        self.load()

    # ------------------------------------------------------------------ layout
    def _build_ui(self) -> None:
        """Create the panels, lay them out, wire their signals to the view's slots."""
        self.controls = ControlBar()
        self.heatmap = HeatmapPanel()
        self.pair_plot = PairPlot()
        self.rank_table = RankTable(3)
        self.phoneme_panel = PhonemePanel()
        self.sentence_panel = SentencePanel()
        # the control bar's widgets, under the view's names
        c = self.controls
        self.build_button, self.cancel_button = c.build_button, c.cancel_button
        self.progress_bar = c.progress_bar
        self.param_combo, self.status_label = c.param_combo, c.status_label

        lay = QtWidgets.QVBoxLayout(self)
        lay.addWidget(self.controls)
        self.info = CodebookInfo()            # what it left out and why; the part compared
        self.info.retrackRequested.connect(self.retrack)
        lay.addWidget(self.info)
        self.message = QtWidgets.QLabel(NO_PROJECT_TEXT, wordWrap=True,
                                        alignment=QtCore.Qt.AlignmentFlag.AlignCenter)
        self.message.setTextInteractionFlags(QtCore.Qt.TextInteractionFlag.TextSelectableByMouse)
        self.message.setStyleSheet("font-size: 14pt; padding: 20px;")
        lay.addWidget(self.message, 1)
        self.content = QtWidgets.QSplitter(QtCore.Qt.Orientation.Vertical)
        top = QtWidgets.QSplitter(QtCore.Qt.Orientation.Horizontal)
        for w in (self.heatmap, self.pair_plot, self.rank_table):
            top.addWidget(w)
        top.setSizes([460, 340, 360])
        bottom = QtWidgets.QSplitter(QtCore.Qt.Orientation.Horizontal)
        bottom.addWidget(self.phoneme_panel)
        bottom.addWidget(self.sentence_panel)
        bottom.setSizes([480, 680])
        self.content.addWidget(top)
        self.content.addWidget(bottom)
        self.content.setSizes([390, 420])
        lay.addWidget(self.content, 1)
        self.content.setVisible(False)

        c.buildClicked.connect(lambda: self.start_build())
        c.cancelClicked.connect(self.cancel_build)
        c.parameterPicked.connect(self._param_picked)
        self.builder.progress.connect(self.controls.set_progress)
        self.builder.progress.connect(self.buildProgress)
        self.builder.built.connect(self._on_built)
        self.builder.failed.connect(self._on_failed)
        self.builder.cancelled.connect(self._on_cancelled)
        self.builder.finished.connect(
            lambda: self.controls.set_building(False, self.session.project is not None))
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
        self.build_button.setEnabled(not self.is_building() and self.session.project is not None)
        if path is None:
            self.set_codebook(None, NO_PROJECT_TEXT)
            return False
        if not path.exists():
            self.set_codebook(None, no_codebook_text(path.parent))
            return False
        try:
            stamp = _stamp(path)
            cb = Codebook.load(path)
            self.set_codebook(cb, path=path)
            self._shown_stamp = stamp
        except Exception as exc:  # a corrupt file is a message, never a traceback
            text = (f"Cannot read the codebook {path}:\n{error_text(exc)}\n\n"
                    "Press Build to make a new one.")
            self.set_codebook(None, text)
            self._say(f"Cannot read {path.name}: {error_text(exc)}")
            return False
        self._say(f"Codebook {path.name}: {len(cb.sentences)} sentences, "
                  f"{len(cb.observations)} observations, {len(cb.phonemes)} phonemes")
        return True

    _shown_stamp = None

    def _data_changed(self, kinds) -> None:
        """A codebook built elsewhere (``workbench codebook``, another window) is shown; the
        one this view just built and shows is not read again."""
        path = self.codebook_path()
        if "codebook" in kinds and path is not None and not self.is_building() \
                and _stamp(path) != self._shown_stamp:
            self.load()
        elif set(kinds) & {"tracks", "model"} and self.info.failed:
            self._show_left_out_now()
        elif set(kinds) & {"tracks", "model"} and self.codebook is not None:
            self.info.set_codebook(self.codebook, self.tracked_since())

    def tracked_since(self) -> int:
        """How many of the recordings the shown codebook left out for want of a current track
        (stale, untracked, partly tracked) the current model has tracked since."""
        names = self.info.retrack_names()
        p = self.session.project
        if not names or p is None:
            return 0
        row = self.session.model_row
        models = [row] if row is not None else p.models()
        if not models:
            return 0
        from core.store.provenance import track_states

        try:
            known = {m.name for m in p.media()}
            states = track_states(p, models[-1].id, [n for n in names if n in known])
        except Exception:                    # a closed or damaged store: claim nothing
            return 0
        return sum(st.state == "current" for st in states.values())

    def _retracked(self) -> None:
        self.session.poll_changes()
        if self.info.failed:
            self._show_left_out_now()
        elif self.codebook is not None:
            self.info.set_codebook(self.codebook, self.tracked_since())

    def retrack(self, names=None):
        """Track all... with ``names`` (default the left-out ones re-tracking brings in)
        checked; when it finishes the line counts them as tracked since."""
        from workbench.views.track.track_all import TrackAllDialog

        if self.session.project is None:
            return None
        names = self.info.retrack_names() if names is None else list(names)
        dlg = TrackAllDialog(self.session, names, parent=self)
        dlg.tracked.connect(lambda _s: self._retracked())
        dlg.setAttribute(QtCore.Qt.WidgetAttribute.WA_DeleteOnClose)
        self.track_all_dialog = dlg
        dlg.open()
        return dlg

    def set_codebook(self, codebook, message: str = "", path=None) -> None:
        """Show ``codebook`` (a core.synthesis.Codebook), or ``message`` when it is None."""
        self.codebook, self.path = codebook, (Path(path) if path is not None else None)
        self._shown_stamp = _stamp(self.path) if self.path is not None else None
        self.pair, self.phoneme, self.observation, self.sentence = None, None, None, None
        self.phone_index = -1
        self.message.setText(message)
        self.message.setVisible(codebook is None)
        self.content.setVisible(codebook is not None)
        self.info.set_codebook(codebook)
        if codebook is not None:
            self.info.set_codebook(codebook, self.tracked_since())
        self.controls.set_parameters(self.parameter_names())
        if codebook is None:
            self.codebookChanged.emit(None)
            return
        cb = codebook
        self.parameter = 0
        self.rank_table.set_table(cb.table(3), self.observation_counts())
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

    def observation_counts(self) -> dict[str, int]:
        """Training observations per phoneme of the shown codebook."""
        cb = self.codebook
        return {} if cb is None else {p: len(cb.observations.of(p)) for p in cb.phonemes}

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
        self.heatmap.set_matrix(cb.S[np.ix_(o, o)], [cb.phonemes[i] for i in o], groups,
                                self.observation_counts())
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

    # ------------------------------------------------------------------ sentence, phone
    def select_sentence(self, sid: str, force: bool = False) -> None:
        """Show sentence ``sid``'s trajectory and its word and phone tiers."""
        cb = self.codebook
        if cb is None or sid not in cb.trajectories or (sid == self.sentence and not force):
            return
        changed = sid != self.sentence
        self.sentence, m = sid, self.parameter
        tr = cb.trajectory(sid, normalised=True)
        t = np.linspace(tr.start, tr.end, max(10 * len(tr), 200))
        self.sentence_panel.set_trajectory(t, tr(t)[:, m], tr.times, tr.values[:, m],
                                           self.parameter_names()[m])
        if changed:
            self.phone_index = -1
            self.sentence_panel.set_tiers(*sentence_tiers(cb.alignments[sid]))
            self.sentence_panel.set_selected_phone(-1)
            split = cb.splits[cb.sentences.index(sid)]
            self.sentence_panel.show_sentence(
                sid, f"({split}) " + sentence_text(self.session.project, cb, sid))
            self._frame_changed(self.session.frame)
            self.sentenceSelected.emit(sid)

    def select_phone(self, sid: str, k: int, move_session: bool = True) -> None:
        """Select phone ``k`` of sentence ``sid``: its phoneme's panel, the session at that
        sentence's media and the phone's centre frame, and a strip of its frames."""
        self.select_sentence(sid)
        seg = self.codebook.alignments[sid].phones[k]
        self.phone_index = k
        self.sentence_panel.set_selected_phone(k, seg.start, seg.end)
        self.select_phoneme(seg.phone)
        self.phoneSelected.emit(sid, k)
        if move_session:
            self._go_to_phone(sid, seg)

    def _go_to_phone(self, sid: str, seg) -> None:
        """The session at phone ``seg``'s centre frame of sentence ``sid``; its frames shown."""
        project = self.session.project
        if project is None:
            return self._say("Open the project to see this phone's frames")
        try:
            media = project.get_media(sid)
        except Exception as exc:
            self.sentence_panel.set_thumbnails(f"No frames: {error_text(exc)}", [])
            return self._say(f"Sentence {sid} is not a media of the project")
        fps = float(media.fps or self.codebook.settings.get("fps", 25.0))
        centre, frames = phone_frames(seg, fps, media.n_frames)
        if self.session.media is None or self.session.media.id != media.id:
            self.session.set_media(media)
        self.session.set_frame(centre)
        thumbs, error = read_thumbnails(project, media, frames)
        if error:
            self._say(f"Cannot read the frames of {sid}: {error}")
        self.sentence_panel.set_thumbnails(
            f"{self._ph(seg.phone)} in {sid}, {seg.start:.2f}-{seg.end:.2f} s: frames "
            f"{', '.join(str(i + 1) for i, _ in thumbs)} (centre {centre + 1})", thumbs)

    def _media_changed(self, media) -> None:
        cb = self.codebook
        if cb is not None and media is not None and media.name in cb.trajectories:
            self.select_sentence(media.name)

    def _frame_changed(self, frame: int) -> None:
        m = self.session.media
        if self.codebook is None or m is None or m.name != self.sentence:
            self.sentence_panel.set_cursor(None)
            return
        fps = float(m.fps or self.codebook.settings.get("fps", 25.0))
        self.sentence_panel.set_cursor(frame / fps)

    # ------------------------------------------------------------------ build
    def start_build(self) -> bool:
        """Build ``PROJECT/codebook.npz`` in the background; False (with a message) if it
        cannot start. The view shows the new codebook when done."""
        if self.is_building():
            return False
        project = self.session.project
        if project is None:
            self._say("Open a project first: the codebook is built from its sample folder")
            return False
        talker = self.build_talker()
        self.builder.start(project.directory, talker)
        self.controls.set_building(True, True)
        self.controls.set_progress(0.0)
        self._say(f"Building the codebook of {talker or self.builder.directory.name}"
                  + (" from its tracked recordings..." if talker else "..."))
        self.buildStarted.emit()
        return True

    def build_talker(self) -> str | None:
        """The talker whose codebook Build makes: the shown media's, when it is an imported
        recording (or the project has no sample manifest); None builds the sample's."""
        from core.shape import media_source

        project, media = self.session.project, self.session.media
        if media is not None and (media.attributes or {}).get("recording"):
            return media_source(media)
        if project is not None and not (Path(project.directory) / "project.json").exists():
            return None if media is None else media_source(media)
        return None

    def cancel_build(self) -> None:
        if self.builder.cancel():
            self._say("Cancelling the codebook build...")

    def is_building(self) -> bool:
        return self.builder.is_running()

    def _on_built(self, codebook, path: str, report: str) -> None:
        self.controls.set_progress(1.0)
        project = self.session.project
        if project is not None and Path(project.directory) == self.builder.directory:
            try:
                self.set_codebook(codebook, path=path)
            except Exception as exc:
                self.set_codebook(None, f"Built {path}, but cannot show it: {error_text(exc)}")
        self._say(report)
        self.buildFinished.emit(codebook)
        self.session.poll_changes()         # the other views take the new codebook now

    def _on_failed(self, message: str) -> None:
        self.controls.set_progress(0.0)
        self._say(f"Building the codebook failed: {message}")
        if self.codebook is None:
            self.message.setText(f"Building the codebook failed:\n{message}")
        if "no training sentence" in message:     # for want of tracks: say which, offer them
            self._show_left_out_now()
        self.buildFailed.emit(message)

    def _show_left_out_now(self) -> None:
        """After a failed Build: which of the talker's recordings the latest model's tracks
        leave out, and why, with Re-track these (the usual cause: a retraining)."""
        from core.store.provenance import left_out_recordings

        p, talker = self.session.project, self.build_talker()
        if p is None or talker is None or not hasattr(p, "models"):
            return
        try:
            entries = [x.to_dict() for x in left_out_recordings(p, talker)]
        except Exception:                    # a closed or damaged store: say nothing more
            return
        self.info.set_failed(entries)

    def _on_cancelled(self) -> None:
        self.controls.set_progress(0.0)
        self._say("Codebook build cancelled; nothing was written")
        self.buildCancelled.emit()

    def shutdown(self, timeout_ms: int = 15000) -> None:
        """Cancel a running build and wait for its thread (before the window closes)."""
        self.builder.shutdown(timeout_ms)
        dlg = getattr(self, "track_all_dialog", None)
        if dlg is not None:
            try:
                dlg.shutdown(timeout_ms)
            except RuntimeError:            # already deleted
                pass

    # ------------------------------------------------------------------ status
    def _say(self, text: str) -> None:
        self.controls.say(text)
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
