"""What the Synthesis view shows of a synthesised utterance (:class:`ResultsPanel`): the preview
(:mod:`~workbench.views.synthesis.preview`) beside the Fig. 3 trajectory plot
(:mod:`~workbench.views.synthesis.trajectory`) over the units table
(:mod:`~workbench.views.synthesis.units`).

The panel draws the :class:`core.synthesis.Utterance` it is given and passes its parts'
signals on; the utterance, the frame shown and the parameter drawn live in
:class:`workbench.views.synthesis.view.SynthView`.
"""
from __future__ import annotations

import numpy as np
from PySide6 import QtCore, QtWidgets

from workbench.views.synthesis.preview import PreviewPanel
from workbench.views.synthesis.trajectory import TrajectoryPanel
from workbench.views.synthesis.units import UnitsTable

__all__ = ["ResultsPanel", "notes_text"]


def notes_text(utt) -> str:
    """One line on how ``utt`` was made: source, label, N, C, smoothing, gamma, notes."""
    res = utt.result
    lam = "off" if res.lam is None else f"lambda {np.min(res.lam):.3g}-{np.max(res.lam):.3g}"
    s = res.settings
    how = (f"causal smoother a = {s.get('smooth')}" if s.get("method") == "acoustic" else
           f"N = {s.get('n_best')}, C = {s.get('context')}, smoothing {lam}, "
           f"gamma = {utt.gamma:.4g}")
    return f"{utt.source}: {utt.label}  |  {how}" + ("  |  " + "; ".join(res.notes)
                                                     if res.notes else "")


class ResultsPanel(QtWidgets.QSplitter):
    """The preview (left) beside the Fig. 3 plot over the units table (right).

    Signals
    -------
    playClicked(), scrubbed(int frame) : from the preview.
    parameterPicked(int) : the Fig. 3 combo.
    unitClicked(int) : a phone of the Fig. 3 tier or a row of the units table (the index into
        the result's ``choices``).
    """

    playClicked = QtCore.Signal()
    scrubbed = QtCore.Signal(int)
    parameterPicked = QtCore.Signal(int)
    unitClicked = QtCore.Signal(int)

    def __init__(self, parent=None):
        super().__init__(QtCore.Qt.Orientation.Horizontal, parent)
        self.preview = PreviewPanel()
        self.trajectory = TrajectoryPanel()
        self.units_table = UnitsTable()
        self.addWidget(self.preview)
        side = QtWidgets.QSplitter(QtCore.Qt.Orientation.Vertical)
        side.addWidget(self.trajectory)
        side.addWidget(self.units_table)
        side.setSizes([330, 250])
        self.addWidget(side)
        self.setSizes([660, 540])          # the two faces near their native width
        self.preview.playClicked.connect(self.playClicked)
        self.preview.scrubbed.connect(self.scrubbed)
        self.trajectory.parameterPicked.connect(self.parameterPicked)
        self.trajectory.phoneClicked.connect(self.unitClicked)
        self.units_table.unitClicked.connect(self.unitClicked)

    def set_utterance(self, utt, audio_note: str) -> None:
        """Draw ``utt`` (but not its curves, :meth:`draw_parameter`, nor a frame,
        :meth:`show_frame`); ``audio_note`` says how its sound plays."""
        res = utt.result
        title = f"original ({utt.sentence})" if utt.original_frames is not None else None
        self.preview.set_count(len(res), title)
        self.set_face(utt)
        self.preview.audio_label.setText(audio_note)
        self.trajectory.set_tier(list(res.segments))
        self.trajectory.set_joins(res.times[res.joins] if len(res.joins) else [])
        self.units_table.set_choices(res.choices, res.notes)

    def set_face(self, utt) -> None:
        """The face pane for ``utt.face_frames`` (a new face speaking it; hidden if None)."""
        face = getattr(utt, "face_frames", None)
        self.preview.set_face(None if face is None else f"face {utt.face_name}")

    def draw_parameter(self, utt, m: int, name: str) -> None:
        """Fig. 3 for parameter ``m`` (called ``name``) of ``utt``."""
        res = utt.result
        orig = utt.original[:, m] if utt.original is not None else None
        self.trajectory.set_curves(res.times, res.unsmoothed[:, m], res.params[:, m], orig, name)

    def show_frame(self, utt, k: int, unit: int, select: bool) -> None:
        """Frame ``k`` of ``utt`` (in target phone ``unit``; ``select``: that row too), and the
        original's frame at the same time."""
        res = utt.result
        orig = utt.original_frames[utt.original_index[k]] \
            if utt.original_frames is not None else None
        ch = res.choices[unit] if res.choices else None     # none: from the acoustics
        t = float(res.times[k])
        face = getattr(utt, "face_frames", None)
        phone = f"  /{ch.target.lower()}/" if ch is not None else ""
        self.preview.show_frame(k, utt.frames[k], orig, f"frame {k + 1}/{len(res)}  {t:.2f} s"
                                f"{phone}", None if face is None else face[k])
        self.trajectory.set_cursor(t)
        if select and ch is not None:
            self.units_table.select_unit(unit)

    def clear(self, audio_note: str) -> None:
        self.preview.clear()
        self.preview.audio_label.setText(audio_note)
        self.trajectory.clear()
        self.units_table.setRowCount(0)

    def fit(self) -> None:
        """Re-fit the plots."""
        self.trajectory.plot.enableAutoRange()
        for pane in (self.preview.synth_pane, self.preview.original_pane,
                     self.preview.face_pane):
            pane.vb.autoRange(padding=0.0)
