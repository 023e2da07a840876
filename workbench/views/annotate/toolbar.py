"""The Annotate view's toolbar: media, frame counter and the buttons of its tools (the view
owns the slots; the buttons and menus only call them)."""
from __future__ import annotations

from PySide6 import QtWidgets

from workbench.views.annotate.proposals import SPREAD_FRAMES

__all__ = ["build"]


def build(view) -> QtWidgets.QHBoxLayout:
    """The toolbar row of ``view`` (an AnnotateView): sets ``view.media_box``,
    ``view.frame_label``, ``view.propose_button`` and ``view.files_button``."""
    bar = QtWidgets.QHBoxLayout()
    view.media_box = QtWidgets.QComboBox()
    view.media_box.setMinimumWidth(140)
    # as wide as its longest entry ("bbizzn (75 frames held out, stale track)"), never cut
    view.media_box.setSizeAdjustPolicy(
        QtWidgets.QComboBox.SizeAdjustPolicy.AdjustToContents)
    view.media_box.activated.connect(view._pick_media)
    bar.addWidget(QtWidgets.QLabel("Media"))
    bar.addWidget(view.media_box)
    view.frame_label = QtWidgets.QLabel("no media")
    bar.addWidget(view.frame_label)
    bar.addStretch(1)
    for text, slot, tip in (
            ("Place first shape", view.place_first_shape,
             "Place the scheme's template in the face the detector finds (I), or in a box "
             "you drag (Shift+I); with a model, fit it from there"),
            ("Copy previous", view.copy_previous, "Copy the previous annotated frame (C)"),
            ("Propagate", view.propagate, "Optical flow to the next frame (P)"),
            ("Fit model", view.fit_model, "Fit the current model, keeping fixed points (F)"),
            ("Occluded", view.toggle_occluded, "Mark selected points occluded (O)"),
            ("Delete", view.delete_selected, "Remove selected points (Del)"),
            ("Fit view", view.fit_view, "Zoom to the whole frame (Z)")):
        b = QtWidgets.QPushButton(text)
        b.setToolTip(tip)
        b.clicked.connect(slot)
        bar.addWidget(b)
    view.propose_button = QtWidgets.QToolButton()
    view.propose_button.setText("Propose")
    view.propose_button.setToolTip(view.proposals.tooltip)
    view.propose_button.setPopupMode(QtWidgets.QToolButton.ToolButtonPopupMode.InstantPopup)
    menu = QtWidgets.QMenu(view.propose_button)
    menu.addAction("On this frame (D)", lambda: view.propose_here())
    view.spread_action = menu.addAction("", lambda: view.propose_spread())
    menu.addSeparator()
    menu.addAction("Next proposal (])", lambda: view.step_proposal(+1))
    menu.addAction("Previous proposal ([)", lambda: view.step_proposal(-1))
    menu.addAction("Accept the proposal as it is (A)", lambda: view.accept_shown())
    view.accept_all_action = menu.addAction("Accept all proposals (Shift+A)",
                                            lambda: view.accept_all())
    view.propose_menu = menu
    view.propose_button.setMenu(menu)
    view.propose_button.setEnabled(view.proposals.available)
    bar.insertWidget(bar.count() - 1, view.propose_button)
    view.spread_spin = QtWidgets.QSpinBox()
    view.spread_spin.setRange(1, 5000)
    view.spread_spin.setValue(SPREAD_FRAMES)
    view.spread_spin.setSuffix(" frames")
    view.spread_spin.setMaximumWidth(96)
    view.spread_spin.setToolTip("How many frames Shift+D proposes on, spread over the talker's "
                                "training recordings (new frames each time)")
    view.spread_spin.setEnabled(view.proposals.available)

    def _spread_text(n: int) -> None:
        view.spread_action.setText(f"On {n} new frames spread over the talker's training "
                                   "recordings (Shift+D)")
    view.spread_spin.valueChanged.connect(_spread_text)
    _spread_text(SPREAD_FRAMES)
    bar.insertWidget(bar.count() - 1, view.spread_spin)
    view.files_button = QtWidgets.QToolButton()
    view.files_button.setText("Files")
    view.files_button.setToolTip("Import or export .pts / LJSON landmark files")
    view.files_button.setPopupMode(QtWidgets.QToolButton.ToolButtonPopupMode.InstantPopup)
    files_menu = QtWidgets.QMenu(view.files_button)
    files_menu.addAction("Import landmarks for this frame...", view.import_dialog)
    files_menu.addAction("Export this frame (or all, to a folder)...", view.export_dialog)
    view.files_button.setMenu(files_menu)
    bar.insertWidget(bar.count() - 1, view.files_button)
    return bar
