"""The mode sliders of the Model view: a scrollable column of one slider per shape or
appearance mode, in standard deviations (``STEPS_PER_SD`` integer steps per sd).

:class:`ModeColumn` owns its sliders and emits signals; the parameters live in
:class:`workbench.views.model.view.ModelView`.
"""
from __future__ import annotations

import numpy as np
from PySide6 import QtCore, QtWidgets

__all__ = ["ModeColumn", "STEPS_PER_SD"]

STEPS_PER_SD = 100


class ModeColumn(QtWidgets.QScrollArea):
    """A scrollable column of mode sliders; integer steps, ``STEPS_PER_SD`` per sd.

    Signals: ``valueChanged(int mode, float sd)``, ``selected(int mode)`` (slider pressed)."""

    valueChanged = QtCore.Signal(int, float)
    selected = QtCore.Signal(int)

    def __init__(self, prefix: str, parent=None):
        super().__init__(parent)
        self.prefix = prefix
        self.setWidgetResizable(True)
        self.sliders: list[QtWidgets.QSlider] = []
        self.labels: list[QtWidgets.QLabel] = []
        self.set_modes([], 2.0)

    def set_modes(self, explained, k_sd: float) -> None:
        """Rebuild: one row per mode (``explained`` fraction per mode), range +-``k_sd``."""
        body = QtWidgets.QWidget()
        grid = QtWidgets.QGridLayout(body)
        grid.setContentsMargins(2, 2, 2, 2)
        self.sliders, self.labels, self.speech = [], [], []
        for i, frac in enumerate(explained):
            name = QtWidgets.QLabel(f"{self.prefix}{i + 1}")
            name.setToolTip(f"{100 * frac:.1f}% of the variance")
            s = QtWidgets.QSlider(QtCore.Qt.Orientation.Horizontal, objectName=name.text(),
                                  singleStep=STEPS_PER_SD // 20, pageStep=STEPS_PER_SD // 2,
                                  tickInterval=STEPS_PER_SD, minimumWidth=120,
                                  tickPosition=QtWidgets.QSlider.TickPosition.TicksBelow)
            s.setRange(-int(k_sd * STEPS_PER_SD), int(k_sd * STEPS_PER_SD))
            value = QtWidgets.QLabel(self.format(0.0))
            value.setMinimumWidth(value.fontMetrics().horizontalAdvance("+3.00 sd") + 4)
            s.valueChanged.connect(lambda v, i=i: self._moved(i, v))
            s.sliderPressed.connect(lambda i=i: self.selected.emit(i))
            share = QtWidgets.QLabel("")
            share.setMinimumWidth(share.fontMetrics().horizontalAdvance("speech 100%") + 4)
            for j, w in enumerate((name, s, value, share)):
                grid.addWidget(w, i, j)
            self.sliders.append(s)
            self.labels.append(value)
            self.speech.append(share)
        grid.setRowStretch(len(self.sliders), 1)
        self.setWidget(body)

    def set_speech(self, shares, tooltip: str = "", unused_tooltip: str = "") -> None:
        """Each mode's share of speech ("speech 79%") beside its slider, or none (None);
        "speech -" (``unused_tooltip``) where the share is NaN."""
        for i, label in enumerate(self.speech):
            if shares is None or i >= len(shares):
                label.setText("")
                label.setToolTip("")
            elif not np.isfinite(shares[i]):                # the tracks hardly use it
                label.setText("speech -")
                label.setToolTip(unused_tooltip)
            else:
                label.setText(f"speech {100 * float(shares[i]):.0f}%")
                label.setToolTip(tooltip)

    def speech_texts(self) -> list[str]:
        return [label.text() for label in self.speech]

    @staticmethod
    def format(sd: float) -> str:
        return f"{sd:+.2f} sd"

    def _moved(self, i: int, steps: int) -> None:
        sd = steps / STEPS_PER_SD
        self.labels[i].setText(self.format(sd))
        self.valueChanged.emit(i, sd)

    def set_values(self, values) -> np.ndarray:
        """Move the sliders without signals; returns the values (sd) as set."""
        out = np.zeros(len(self.sliders))
        for i, (s, v) in enumerate(zip(self.sliders, values)):
            with QtCore.QSignalBlocker(s):
                s.setValue(int(round(v * STEPS_PER_SD)))
            out[i] = s.value() / STEPS_PER_SD
            self.labels[i].setText(self.format(out[i]))
        return out

    def set_range(self, k_sd: float) -> None:
        for s in self.sliders:
            s.setRange(-int(k_sd * STEPS_PER_SD), int(k_sd * STEPS_PER_SD))
