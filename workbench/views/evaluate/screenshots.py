"""Screenshots of the Evaluate view's panels, for the documentation:

    python -m workbench.views.evaluate.screenshots PROJECT OUT_DIR [--test NAME] [--pair NAME]

``PROJECT`` a project store with a rendered naturalness test (``--test``, default ``nat``) and
optionally a rendered DSCQS test (``--pair``); writes ``design.png``, ``results.png``,
``session_start.png``, ``session_rating.png``, ``session_fullscreen.png``,
``session_break.png``, ``session_end.png``, ``session_dscqs_playing.png`` and
``session_dscqs.png``. The viewer ``screenshot`` rates every stimulus of the test (after the
results were taken) in the project given: use a copy.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path


def _pump(app, n: int = 20) -> None:
    for _ in range(n):
        app.processEvents()
        time.sleep(0.01)


def _until(app, cond, timeout: float = 30.0) -> None:
    t0 = time.monotonic()
    while not cond() and time.monotonic() - t0 < timeout:
        _pump(app, 2)


def main(argv=None) -> list[Path]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("project")
    ap.add_argument("out")
    ap.add_argument("--test", default="nat")
    ap.add_argument("--pair", default="")
    args = ap.parse_args(argv)
    from PySide6 import QtWidgets

    from core.store import Project
    from workbench.session import Session
    from workbench.views.evaluate import EvaluateView

    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication([])
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    session = Session()
    view = EvaluateView(session, audio=False, speed=8.0)
    view.resize(1200, 800)
    view.show()
    session.open_project(Project.open(args.project))
    written = []

    def shot(name: str, widget=None) -> None:
        _pump(app)
        path = out / f"{name}.png"
        (widget or view).grab().save(str(path))
        written.append(path)

    view.design_panel.test_list.set_rows([], args.test)
    view.refresh(args.test)
    view.form.set_values(name="naturalness-2", sentences=["s051", "s052", "s053", "s054"],
                         break_every=10, seed=4)
    shot("design")
    view.tabs.setCurrentWidget(view.results_panel)
    view.results_panel.test_combo.setCurrentText(args.test)
    view.show_results(args.test)
    shot("results")
    panel = view.session_panel
    view.tabs.setCurrentWidget(panel)
    panel.test_combo.setCurrentText(args.test)
    panel.viewer_edit.setText("screenshot")
    shot("session_start")
    panel.start()
    _until(app, lambda: panel.state in ("rating", "break", "end"))
    if panel.state == "rating":
        panel.sliders[0].slider.setValue(36)
        shot("session_rating")
        view.set_full_screen(True)
        shot("session_fullscreen", view.full_screen_window)
        view.set_full_screen(False)
    while panel.state in ("rating", "break"):
        if panel.state == "break":
            shot("session_break")
            panel.continue_after_break()
        else:
            panel.sliders[0].slider.setValue(30)
            panel.sliders[0].confirm()
        _until(app, lambda: panel.state in ("rating", "break", "end"))
    if not any(p.stem == "session_break" for p in written):   # the test has no breaks
        panel.break_progress.setText("4 of 10 done")
        panel.pages.setCurrentIndex(2)
        view._viewer_mode(True)
        shot("session_break")
        panel.pages.setCurrentIndex(3)
    shot("session_end")
    panel.to_start()
    view._viewer_mode(False)
    if args.pair:
        panel.test_combo.setCurrentText(args.pair)
        panel.start(args.pair, "screenshot")
        _until(app, lambda: panel.state == "playing" and panel.header.text().endswith("B"))
        _pump(app, 10)
        shot("session_dscqs_playing")
        _until(app, lambda: panel.state in ("rating", "end"))
        if panel.state == "rating":
            panel.sliders[0].slider.setValue(22)
            panel.sliders[0].confirm()
            panel.sliders[1].slider.setValue(38)
            shot("session_dscqs")
        panel.stop()
    view.shutdown()
    session.project.close()
    for p in written:
        print(p)
    return written


if __name__ == "__main__":
    main()
