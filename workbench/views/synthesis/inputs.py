"""Input panels of the Synthesis view: the input (text, phone file, audio with or without its
transcript, or a held-out sentence) and the settings (N, C, smoothing, gamma).

They draw what they are given and emit signals; the state (codebook, model, the synthesised
utterance, the frame shown) lives in :class:`workbench.views.synthesis.view.SynthView`.
"""
from __future__ import annotations

from PySide6 import QtCore, QtWidgets

__all__ = ["InputPanel", "SettingsPanel", "MODES", "SMOOTHING", "AUDIO_ROUTES"]

#: input modes, in the order of the input tabs: (key, tab title).
MODES = (("text", "Text"), ("phones", "Phone file"), ("audio", "Audio"),
         ("heldout", "Held-out sentence"))
#: audio without a transcript: (combo text, route, grammar); the first is the default, as
#: ``workbench synth --audio`` has it (core.synthesis.audio_driven, README figures)
AUDIO_ROUTES = (("Acoustic predictor", "acoustic", None),
                ("Phones recognised", "phones", None),
                ("Phones recognised, GRID grammar", "phones", "grid"))
#: smoothing choices: (combo text, key) -- "weight" uses the lambda spin box.
SMOOTHING = (("GCV", "gcv"), ("off", "off"), ("weight \u03bb", "weight"))
PHONE_FILTER = "Phone alignments (*.lab *.TextGrid *.textgrid *.csv *.segs);;All files (*)"
AUDIO_FILTER = "Audio (*.wav *.flac *.mp3 *.ogg *.mp4 *.m4a);;All files (*)"


def _browse_row(placeholder: str, tip: str) -> tuple[QtWidgets.QWidget, QtWidgets.QLineEdit,
                                                      QtWidgets.QPushButton]:
    w = QtWidgets.QWidget()
    lay = QtWidgets.QHBoxLayout(w)
    lay.setContentsMargins(0, 0, 0, 0)
    edit = QtWidgets.QLineEdit()
    edit.setPlaceholderText(placeholder)
    edit.setToolTip(tip)
    button = QtWidgets.QPushButton("Browse...")
    lay.addWidget(edit, 1)
    lay.addWidget(button)
    return w, edit, button


# ------------------------------------------------------------------------------ input
class InputPanel(QtWidgets.QTabWidget):
    """The paper's inputs (Section 4), one tab each: text (Festival), a phone file (HTK
    ``.lab`` / TextGrid / CSV / ``.segs``, with an optional soundtrack), audio + transcript
    (pocketsphinx forced alignment), or a held-out sentence of the codebook.

    Without a transcript the audio goes by the chosen route (:data:`AUDIO_ROUTES`); the view's
    wiring (:mod:`workbench.views.synthesis.any_speech`) gives the project's acoustic predictor
    (:meth:`set_acoustic`).

    Signals: ``submitted()`` (Return in a text field), ``trainAcousticClicked()``.
    """

    submitted = QtCore.Signal()
    trainAcousticClicked = QtCore.Signal()

    def __init__(self, parent=None):
        super().__init__(parent)
        self.setDocumentMode(True)
        # text
        page = QtWidgets.QWidget()
        lay = QtWidgets.QVBoxLayout(page)
        self.text_edit = QtWidgets.QLineEdit()
        self.text_edit.setPlaceholderText("Type a sentence; Festival gives its phones, "
                                          "durations and audio")
        self.text_edit.returnPressed.connect(self.submitted)
        self.lts_check = QtWidgets.QCheckBox("Allow words outside CMUdict (Festival guesses "
                                             "them by letter-to-sound rules)")
        lay.addWidget(self.text_edit)
        lay.addWidget(self.lts_check)
        lay.addStretch(1)
        self.addTab(page, MODES[0][1])
        # phone file
        page = QtWidgets.QWidget()
        form = QtWidgets.QFormLayout(page)
        row, self.phones_edit, self.phones_browse = _browse_row(
            "an HTK .lab, TextGrid, CSV or Festival .segs file", "The target phones and times")
        self.phones_browse.clicked.connect(
            lambda: self._pick(self.phones_edit, "Phone file", PHONE_FILTER))
        form.addRow("Phones", row)
        row, self.phones_audio_edit, self.phones_audio_browse = _browse_row(
            "optional: the soundtrack for playback and export", "A wav (or any audio file)")
        self.phones_audio_browse.clicked.connect(
            lambda: self._pick(self.phones_audio_edit, "Soundtrack", AUDIO_FILTER))
        form.addRow("Audio", row)
        self.addTab(page, MODES[1][1])
        # audio + transcript
        page = QtWidgets.QWidget()
        form = QtWidgets.QFormLayout(page)
        row, self.audio_edit, self.audio_browse = _browse_row(
            "speech to align (pocketsphinx, 16 kHz mono is best)", "The utterance's audio")
        self.audio_browse.clicked.connect(
            lambda: self._pick(self.audio_edit, "Audio", AUDIO_FILTER))
        form.addRow("Audio", row)
        self.transcript_edit = QtWidgets.QLineEdit()
        self.transcript_edit.setPlaceholderText("optional: what is said, word for word "
                                                "(forced alignment)")
        self.transcript_edit.returnPressed.connect(self.submitted)
        self.transcript_edit.textChanged.connect(lambda _t: self._route_enabled())
        form.addRow("Transcript", self.transcript_edit)
        row = QtWidgets.QWidget()
        rl = QtWidgets.QHBoxLayout(row)
        rl.setContentsMargins(0, 0, 0, 0)
        self.route_combo = QtWidgets.QComboBox()
        for text, route, grammar in AUDIO_ROUTES:
            self.route_combo.addItem(text, (route, grammar))
        self.route_combo.setToolTip(
            "Without a transcript: the project's acoustic predictor maps the sound to the "
            "face frame by frame, or pocketsphinx recognises the phones (free decoding, or "
            "the words of GRID's grammar) for the usual synthesis")
        self.route_combo.currentIndexChanged.connect(lambda _i: self._route_enabled())
        self.train_acoustic_button = QtWidgets.QPushButton("Train acoustic predictor")
        self.train_acoustic_button.setToolTip(
            "Train the acoustic predictor on the codebook's training sentences and their "
            "recordings (in the background) and keep it in the project (acoustic.npz)")
        self.train_acoustic_button.clicked.connect(self.trainAcousticClicked)
        self.acoustic_state = QtWidgets.QLabel("")
        self.acoustic_state.setStyleSheet("color: #555;")
        rl.addWidget(self.route_combo, 1)
        rl.addWidget(self.acoustic_state)
        rl.addWidget(self.train_acoustic_button)
        form.addRow("No transcript", row)
        self.acoustic, self.acoustic_why = None, "no project"
        self.addTab(page, MODES[2][1])
        # held-out
        page = QtWidgets.QWidget()
        lay = QtWidgets.QVBoxLayout(page)
        self.heldout_combo = QtWidgets.QComboBox()
        self.heldout_combo.setToolTip("A 'test' sentence of the codebook: synthesised with its "
                                      "own phone timings, shown beside its original video, "
                                      "played with its original audio")
        lay.addWidget(self.heldout_combo)
        lay.addStretch(1)
        self.addTab(page, MODES[3][1])

    def _pick(self, edit: QtWidgets.QLineEdit, title: str, filt: str) -> None:
        path, _ = QtWidgets.QFileDialog.getOpenFileName(self, title, edit.text(), filt)
        if path:
            edit.setText(path)

    def set_acoustic(self, predictor, why: str | None) -> None:
        """The project's acoustic predictor (None, and ``why`` not)."""
        self.acoustic, self.acoustic_why = predictor, why
        if predictor is not None:
            info = predictor.info
            self.acoustic_state.setText(f"trained on {info.get('sentences', '?')} sentences")
            self.acoustic_state.setToolTip(
                f"The project's acoustic predictor: {info.get('sentences', '?')} sentences, "
                f"{info.get('frames', '?')} frames, {info.get('train_seconds', 0):.0f} s to "
                "train")
        else:
            self.acoustic_state.setText("no acoustic predictor")
            self.acoustic_state.setToolTip(why or "")
        self.train_acoustic_button.setText("Retrain acoustic predictor" if predictor else
                                           "Train acoustic predictor")
        self._route_enabled()

    def _route_enabled(self) -> None:
        words = bool(self.transcript_edit.text().strip())
        self.route_combo.setEnabled(not words)

    def route(self) -> tuple[str, str | None]:
        """``(route, grammar)`` for audio without a transcript."""
        return self.route_combo.currentData()

    def mode(self) -> str:
        return MODES[max(self.currentIndex(), 0)][0]

    def set_mode(self, mode: str) -> None:
        self.setCurrentIndex([k for k, _ in MODES].index(mode))

    def set_heldout(self, items: list[tuple[str, str]]) -> None:
        """Held-out sentences ``(id, text)``."""
        self.heldout_combo.clear()
        for sid, text in items:
            self.heldout_combo.addItem(f"{sid}: {text}" if text else sid, sid)
        self.setTabEnabled(3, bool(items))

    def request(self) -> dict:
        """The current input as a dict (``mode`` plus its fields; empty fields are None)."""
        def val(edit):
            return edit.text().strip() or None

        mode = self.mode()
        if mode == "text":
            return {"mode": mode, "text": val(self.text_edit), "lts": self.lts_check.isChecked()}
        if mode == "phones":
            return {"mode": mode, "phones": val(self.phones_edit),
                    "audio": val(self.phones_audio_edit)}
        if mode == "audio":
            route, grammar = self.route()
            return {"mode": mode, "audio": val(self.audio_edit),
                    "transcript": val(self.transcript_edit), "route": route,
                    "grammar": grammar, "acoustic": self.acoustic,
                    "acoustic_why": self.acoustic_why}
        return {"mode": mode, "sentence": self.heldout_combo.currentData()}


# ------------------------------------------------------------------------------ settings
class SettingsPanel(QtWidgets.QWidget):
    """N, C, smoothing (GCV / off / a fixed lambda) and gamma.

    gamma re-weights the similarity matrix: ``S = exp(-gamma_cb D)`` in the codebook, so
    ``S' = S ** (gamma / gamma_cb) = exp(-gamma D)`` (Eq. 4 with another gamma); the ranking
    of contexts by Eq. 5 changes only through the sums, the blend weights change more.
    """

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        self.n_spin = QtWidgets.QSpinBox(minimum=1, maximum=50, value=3)
        self.n_spin.setToolTip("N: codebook examples blended per target phone (paper: 1, 3, 5)")
        self.c_spin = QtWidgets.QSpinBox(minimum=0, maximum=6, value=1)
        self.c_spin.setToolTip("C: context width of Eq. 5 (1 = triphones, as in the paper)")
        self.smooth_combo = QtWidgets.QComboBox()
        for text, key in SMOOTHING:
            self.smooth_combo.addItem(text, key)
        self.smooth_combo.setToolTip("Cubic smoothing spline through each parameter: lambda by "
                                     "generalised cross-validation, none, or a fixed weight")
        self.lam_spin = QtWidgets.QDoubleSpinBox(minimum=0.0, maximum=1e6, value=10.0,
                                                 decimals=3)
        self.lam_spin.setStepType(QtWidgets.QAbstractSpinBox.StepType.AdaptiveDecimalStepType)
        self.lam_spin.setToolTip("The smoothing spline's lambda (time in frames; 0 interpolates)")
        self.lam_spin.setEnabled(False)
        self.smooth_combo.currentIndexChanged.connect(
            lambda _i: self.lam_spin.setEnabled(self.smooth_combo.currentData() == "weight"))
        self.gamma_spin = QtWidgets.QDoubleSpinBox(minimum=1e-4, maximum=1e4, value=1.0,
                                                   decimals=4)
        self.gamma_spin.setStepType(QtWidgets.QAbstractSpinBox.StepType.AdaptiveDecimalStepType)
        self.gamma_spin.setToolTip(
            "gamma of Eq. 4, S = exp(-gamma D). The codebook's S is re-weighted as "
            "S' = S ** (gamma / gamma_codebook) = exp(-gamma D): larger gamma, sharper "
            "similarities (more weight on the closest contexts)")
        self.gamma_reset = QtWidgets.QPushButton("Codebook \u03b3")
        self.gamma_reset.setToolTip("Back to the codebook's own gamma")
        self.codebook_gamma = 1.0
        self.gamma_reset.clicked.connect(lambda: self.gamma_spin.setValue(self.codebook_gamma))
        self.face_combo = QtWidgets.QComboBox()
        self.face_combo.addItem("Face in the talker's video", "talker")
        self.face_combo.addItem("Face on black", "black")
        self.face_combo.setToolTip(
            "Composite the synthesised face into the talker's own recording (head, hair, "
            "background; a held-out sentence into its own video), or show the face patch on "
            "black as in the paper's viewing tests")
        self.renderer_combo = QtWidgets.QComboBox()
        for text, key in (("Mouth (recorded)", "mouth"), ("Mouth (model)", "mouth-model"),
                          ("Whole face", "whole-face")):
            self.renderer_combo.addItem(text, key)
        self.renderer_combo.setToolTip(
            "In the talker's video: replace only the region speech moves, with the talker's "
            "recorded mouth pixels (sharp as the recording), or with the model's pixels, or "
            "the whole face as the paper's renderer does")
        self.face_combo.currentIndexChanged.connect(
            lambda _i: self.renderer_combo.setEnabled(self.face_combo.currentData() == "talker"))
        self.set_backdrop_available(False)
        for w in (QtWidgets.QLabel("N"), self.n_spin, QtWidgets.QLabel("C"), self.c_spin,
                  QtWidgets.QLabel("Smoothing"), self.smooth_combo, self.lam_spin,
                  QtWidgets.QLabel("\u03b3"), self.gamma_spin, self.gamma_reset,
                  self.face_combo, self.renderer_combo):
            lay.addWidget(w)

    def set_backdrop_available(self, available: bool) -> None:
        """Offer the talker's video (a codebook of recorded sentences in a project store);
        otherwise the face is on black."""
        self.face_combo.setCurrentIndex(0 if available else 1)
        self.face_combo.model().item(0).setEnabled(bool(available))

    def backdrop(self) -> str:
        """``"talker"`` or ``"black"``."""
        return self.face_combo.currentData()

    def set_codebook_gamma(self, gamma: float) -> None:
        self.codebook_gamma = float(gamma)
        self.gamma_spin.setValue(float(gamma))

    def gamma(self) -> float:
        """The gamma asked for: the codebook's own when the spin box shows it (rounded)."""
        spin, g = self.gamma_spin, self.codebook_gamma
        v = float(spin.value())
        return g if abs(v - round(g, spin.decimals())) <= 0.5 * 10 ** -spin.decimals() else v

    def set_smoothing(self, value) -> None:
        """``"gcv"``, ``"off"`` / None, or a float lambda."""
        if value is None or value == "off":
            key = "off"
        elif isinstance(value, str):
            key = value
        else:
            key = "weight"
            self.lam_spin.setValue(float(value))
        self.smooth_combo.setCurrentIndex(self.smooth_combo.findData(key))

    def smoothing(self):
        key = self.smooth_combo.currentData()
        return float(self.lam_spin.value()) if key == "weight" else key

    def values(self) -> dict:
        return {"n_best": self.n_spin.value(), "context": self.c_spin.value(),
                "smoothing": self.smoothing(), "gamma": float(self.gamma_spin.value()),
                "backdrop": self.backdrop(), "renderer": self.renderer_combo.currentData()}
