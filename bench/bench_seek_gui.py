"""Random seek in the annotation view on a 34,000-frame H.264 video (goal <= 50 ms).

Measures from ``session.set_frame(i)`` to the frame shown in the view (decoded by the
background loader, delivered by a queued signal, set on the ImageItem), against the bare
``VideoReader.frame(i)`` decode measured in the same run.
"""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

from bench._harness import report
from bench.bench_video import long_video


def main() -> None:
    os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    from PySide6 import QtWidgets

    from core.media import VideoReader
    from core.store import Project
    from workbench.app import MainWindow

    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication([])
    video = long_video()
    d = Path(tempfile.mkdtemp(prefix="tfw-seek-")) / "p"
    with Project.create(d) as p:
        p.add_video(video, name="long")
    win = MainWindow()
    win.show()
    win.open_project(d)
    view = win.views["Annotate"]
    rng = np.random.default_rng(0)
    frames = rng.integers(0, 34000, size=60)
    times = []
    for k, i in enumerate(frames):
        t0 = time.perf_counter()
        win.session.set_frame(int(i))
        while not (view.image is not None and view._shown == int(i)):
            app.processEvents()
            if time.perf_counter() - t0 > 5:
                break
        if k >= 5:  # warm-up: first decoder open
            times.append(time.perf_counter() - t0)
    with VideoReader(video) as r:
        base = []
        for i in frames[5:]:
            t0 = time.perf_counter()
            r.frame(int(i))
            base.append(time.perf_counter() - t0)
    report("annotate_view_random_seek_34k", times, unit="ms", goal_ms=50, n_frames=34000,
           baseline_decode_ms=round(float(np.median(base)) * 1e3, 3),
           ratio_vs_decode=round(float(np.median(times) / np.median(base)), 2))
    win.close()


if __name__ == "__main__":
    main()
