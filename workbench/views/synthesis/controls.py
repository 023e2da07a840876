"""The widgets of the Synthesis view (:class:`SynthLayoutMixin`): the message bar and Reload,
the input and settings panels with Synthesise and the job bar, the preview beside the Fig. 3
trajectory plot and the units table, the export buttons, the status and notes lines.

A mixin of :class:`workbench.views.synth_view.SynthView`: ``_build_ui`` creates the view's
widget attributes and connects them to its methods.
"""
from __future__ import annotations

from PySide6 import QtCore, QtWidgets

from workbench.jobs import JobBar
from workbench.views.synth_loading import NO_PROJECT_TEXT
from workbench.views.synth_panels import InputPanel, SettingsPanel
from workbench.views.synth_result_panels import PreviewPanel, TrajectoryPanel, UnitsTable

__all__ = ["SynthLayoutMixin"]


class SynthLayoutMixin:
    """The layout of :class:`SynthView`."""

    def _build_ui(self) -> None:
        lay = QtWidgets.QVBoxLayout(self)
        self.message = QtWidgets.QLabel(NO_PROJECT_TEXT, wordWrap=True)
        self.message.setTextInteractionFlags(QtCore.Qt.TextInteractionFlag.TextSelectableByMouse)
        self.message.setStyleSheet("padding: 6px; background: #fde8e4; color: #7a1a0a;")
        head = QtWidgets.QHBoxLayout()
        head.addWidget(self.message, 1)
        self.reload_button = QtWidgets.QPushButton("Reload")
        self.reload_button.setToolTip("Read PROJECT/codebook.npz and the model again (after "
                                      "building a new codebook)")
        self.reload_button.clicked.connect(lambda: self.load(self.directory))
        head.addWidget(self.reload_button, 0, QtCore.Qt.AlignmentFlag.AlignTop)
        lay.addLayout(head)
        self.content = QtWidgets.QWidget()
        cl = QtWidgets.QVBoxLayout(self.content)
        cl.setContentsMargins(0, 0, 0, 0)
        top = QtWidgets.QHBoxLayout()
        self.input_panel = InputPanel()
        self.input_panel.setMaximumHeight(110)
        self.input_panel.submitted.connect(lambda: self.synthesise())
        self.text_edit = self.input_panel.text_edit
        top.addWidget(self.input_panel, 3)
        right = QtWidgets.QVBoxLayout()
        self.settings_panel = SettingsPanel()
        right.addWidget(self.settings_panel)
        row = QtWidgets.QHBoxLayout()
        self.synth_button = QtWidgets.QPushButton("Synthesise")
        self.synth_button.setToolTip("Unit selection, smoothing and rendering in the background")
        self.synth_button.clicked.connect(lambda: self.synthesise())
        self.job_bar = JobBar()
        row.addWidget(self.synth_button)
        row.addWidget(self.job_bar, 1)
        right.addLayout(row)
        top.addLayout(right, 2)
        cl.addLayout(top)

        split = QtWidgets.QSplitter(QtCore.Qt.Orientation.Horizontal)
        self.preview = PreviewPanel()
        self.preview.playClicked.connect(self.toggle_play)
        self.preview.scrubbed.connect(self.seek)
        split.addWidget(self.preview)
        side = QtWidgets.QSplitter(QtCore.Qt.Orientation.Vertical)
        self.trajectory = TrajectoryPanel()
        self.trajectory.parameterPicked.connect(self.set_parameter)
        self.trajectory.phoneClicked.connect(self.seek_unit)
        self.units_table = UnitsTable()
        self.units_table.unitClicked.connect(self.seek_unit)
        side.addWidget(self.trajectory)
        side.addWidget(self.units_table)
        side.setSizes([330, 250])
        split.addWidget(side)
        split.setSizes([520, 680])
        cl.addWidget(split, 1)

        bottom = QtWidgets.QHBoxLayout()
        self.export_mp4_button = QtWidgets.QPushButton("Export mp4...")
        self.export_mp4_button.setToolTip("H.264 + AAC video with the utterance's audio")
        self.export_mp4_button.clicked.connect(lambda: self.export_mp4())
        self.export_png_button = QtWidgets.QPushButton("Export PNG frames...")
        self.export_png_button.clicked.connect(lambda: self.export_png())
        self.export_csv_button = QtWidgets.QPushButton("Export CSV...")
        self.export_csv_button.setToolTip("frame, time, p1..pk, q1..ql (smoothed, raw values)")
        self.export_csv_button.clicked.connect(lambda: self.export_csv())
        self.status_label = QtWidgets.QLabel("")
        self.status_label.setSizePolicy(QtWidgets.QSizePolicy.Policy.Ignored,
                                        QtWidgets.QSizePolicy.Policy.Preferred)
        for w in (self.export_mp4_button, self.export_png_button, self.export_csv_button):
            bottom.addWidget(w)
        bottom.addWidget(self.status_label, 1)
        cl.addLayout(bottom)
        self.notes_label = QtWidgets.QLabel("")
        self.notes_label.setWordWrap(True)
        self.notes_label.setStyleSheet("color: #555;")
        cl.addWidget(self.notes_label)
        lay.addWidget(self.content, 1)
        self.content.setEnabled(False)
        self.preview.audio_label.setText(self._audio_device_text())
        self._update_buttons()
