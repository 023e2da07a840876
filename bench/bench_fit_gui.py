"""Interactive fitting stays instant (issue #23): fitting a frame from the Annotate view (F) and
the re-fit after a drag in the Track view, timed to the redrawn points (goal <= 20 ms).

Run from the repository root: ``python -m bench.bench_fit_gui`` (Qt offscreen). Data: a copy of
the GRID s1 training project of :func:`bench.grid_fixture.grid_training_project` (its model
id 1: 21 shape / 41 appearance modes, 9,415 pixels; GRID corpus, Cooke et al. 2006, CC BY
4.0), opened in the workbench's main window; the frames are its annotated (dlib) frames.

* ``gui_fit_annotate``: Annotate view, the current points reset to the frame's dlib points
  (untimed), then ``fit_model`` (the F key's action: the fit, the undoable commit to the
  store, the view's update) and a synchronous repaint of the view.
* ``gui_refit_track``: Track view, the lower-lip centre (point 57) dragged 3 px down as a
  user correction (a fixed point, untimed), then ``refit`` (F: the fit with the fixed point,
  the commit, the update) and the repaint.

Each is timed with this checkout's fitter and with today's (``core/fitting`` at
:data:`bench._fit_baseline.BASELINE_COMMIT`, swapped into the view), interleaved, over the
frames; ``median`` is the new one, ``median_today`` today's, ``p90`` beside;
``fit_only_ms`` is the fitter's call alone on the same frame and start (``rest_ms`` = the
commit, the view's landmark redraw and the repaint, which the fitter does not touch).
"""
from __future__ import annotations

import os
import shutil
import statistics
import sys
import tempfile
import time

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

import numpy as np  # noqa: E402

from bench._harness import report  # noqa: E402

N_FRAMES = 12
REPEATS = 3


def main() -> None:
    import json

    from bench._fit_baseline import BASELINE_COMMIT, baseline_fitter
    from bench.grid_fixture import FixtureUnavailable, grid_dir, grid_training_project
    if not grid_dir().is_dir():
        print(json.dumps({"name": "gui_fit", "skipped": "GRID s1 clips not found"}))
        return
    try:
        src = grid_training_project(80)
    except FixtureUnavailable as exc:
        print(json.dumps({"name": "gui_fit", "skipped": str(exc)}))
        return
    from PySide6 import QtWidgets

    from core.fitting import AAMFitter
    from workbench.app import MainWindow
    from workbench.commands import LandmarkState

    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv[:1])
    tmp = tempfile.mkdtemp(prefix="bench-fit-gui-")
    try:
        shutil.copytree(src, os.path.join(tmp, "p"))
        win = MainWindow()
        win.resize(1400, 900)
        win.show()
        assert win.open_project(os.path.join(tmp, "p"))
        s = win.session
        project = s.project
        model = project.load_model(1)
        s.set_model(model)
        rows = [r for r in project.iter_landmarks(kind="user")][:N_FRAMES]
        names = {m.id: m for m in project.media()}
        fitters = {"new": AAMFitter(model), "today": baseline_fitter(model)}
        FIXED = 2

        def wait_image(view, frame):
            for _ in range(2000):
                app.processEvents()
                if view.image is not None and getattr(view, "_shown", frame) == frame:
                    return
                time.sleep(0.001)

        for label, tab, action in (("gui_fit_annotate", "Annotate", "fit_model"),
                                   ("gui_refit_track", "Track", "refit")):
            view = win.views[tab]
            win.tabs.setCurrentWidget(view)
            app.processEvents()
            times = {"new": [], "today": []}
            fit_only = {"new": [], "today": []}
            for r in rows:
                s.set_media(names[r.media_id])
                s.set_frame(r.frame)
                wait_image(view, r.frame)
                for _ in range(REPEATS):
                    for kind, fitter in fitters.items():
                        pts = np.asarray(r.points, float).copy()
                        flags = np.zeros(len(pts), np.uint8)
                        if tab == "Track":              # the drag: a fixed, moved point
                            pts[57] += (0.0, 3.0)
                            flags[57] |= FIXED
                        view.commit(LandmarkState(pts, flags, "corrected", "ibug68"),
                                    "bench reset")
                        app.processEvents()
                        win.session.wait_for_background()
                        win.session._fitter = (win.session.model, fitter)   # the views' fitter
                        fixed = (flags & FIXED).astype(bool)
                        t0 = time.perf_counter()
                        fitter.fit(view.image, pts, fixed=(fixed, pts.copy()) if fixed.any()
                                   else None)
                        fit_only[kind].append(time.perf_counter() - t0)
                        t0 = time.perf_counter()
                        getattr(view, action)()
                        app.processEvents()
                        view.repaint()
                        times[kind].append(time.perf_counter() - t0)
            new, old = times["new"], times["today"]
            report(label, new, unit="ms", goal=20.0,
                   median_today=round(1e3 * statistics.median(old), 3),
                   p90=round(1e3 * float(np.percentile(new, 90)), 3),
                   p90_today=round(1e3 * float(np.percentile(old, 90)), 3),
                   ratio=round(statistics.median(old) / statistics.median(new), 2),
                   fit_only_ms=round(1e3 * statistics.median(fit_only["new"]), 3),
                   fit_only_ms_today=round(1e3 * statistics.median(fit_only["today"]), 3),
                   rest_ms=round(1e3 * (statistics.median(new)
                                        - statistics.median(fit_only["new"])), 3),
                   goal_met=bool(1e3 * statistics.median(new) <= 20.0),
                   frames=len(rows), repeats=REPEATS, today=BASELINE_COMMIT[:10],
                   load_avg_1min=round(os.getloadavg()[0], 2))
        win.close()
        app.processEvents()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
