"""Two programs on one project (issue 25, point 8): the window open on a project while command
line writers (``workbench import``, whose alignments run in worker processes, and ``workbench
media --rename``) write to it for half a minute. The window lists the project folder in the
Import dialog's file chooser over and over, the way File > Import recordings does: Qt's file
dialog reads unknown files to choose their icon, which dropped the window's SQLite locks, so a
command closing its connection removed ``project.sqlite-shm`` under the window ("disk I/O
error"). Every write of every program must be kept, ``workbench check`` clean, no error.

The clips are copies of sample_data/grid-s1 (GRID corpus, Cooke et al. 2006, CC BY 4.0).
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from core.store import Project

ROOT = Path(__file__).resolve().parents[1]
CLIPS = ROOT / "sample_data" / "grid-s1"
#: 30 s in the suite; the issue's minute: TFW_STRESS_SECONDS=60 pytest tests/test_store_two_programs.py
SECONDS = float(os.environ.get("TFW_STRESS_SECONDS", "30"))

#: The "window": the store as the GUI uses it (its main connection, a job thread with its own
#: connection) and the Import dialog's file chooser on the project folder, every 0.3 s.
WINDOW = r"""
import json, sys, threading, time
from pathlib import Path
sys.path.insert(0, sys.argv[3])
from PySide6 import QtCore, QtWidgets
from core.store import Project
from workbench import file_dialogs

d, seconds = Path(sys.argv[1]), float(sys.argv[2])
unsafe = len(sys.argv) > 4 and sys.argv[4] == "unsafe"   # the program before the fix
if unsafe:
    import core.store.project as P
    P._persist_wal = lambda *a: False
app = QtWidgets.QApplication([])
project = Project.open(d)
writes, errors = [], []

def job():                                   # a background job on its own connection
    own = project.reopen()
    k = 0
    try:
        while time.time() < t_end:
            try:
                own.set_meta(f"job{k}", str(k)); writes.append(f"job{k}"); k += 1
                own.media()
            except Exception as exc:
                errors.append(f"job: {exc}")
            time.sleep(0.05)
    finally:
        own.close()

def close_dialog():
    w = QtWidgets.QApplication.activeModalWidget()
    if w is not None:
        w.reject()

t_end = time.time() + seconds
threading.Thread(target=job, daemon=True).start()
k = 0
while time.time() < t_end:
    QtCore.QTimer.singleShot(300, close_dialog)
    if unsafe:
        QtWidgets.QFileDialog(None, "Recordings", str(d)).exec()
    else:
        file_dialogs.get_open_file_names(None, "Recordings", str(d), "All files (*)")
    try:
        project.set_meta(f"window{k}", str(k)); writes.append(f"window{k}"); k += 1
        project.media()
    except Exception as exc:
        errors.append(f"window: {exc}")
time.sleep(0.3)
project.close()
print(json.dumps({"writes": writes, "errors": errors}))
"""


def _start(args, **kw):
    return subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, **kw)


def run_two_programs(tmp_path: Path, seconds: float, unsafe: bool = False) -> dict:
    """The window and the command-line writers for ``seconds``; what each did."""
    d = tmp_path / "project"
    Project.create(d).close()
    clips = tmp_path / "clips"
    clips.mkdir()
    src = sorted(CLIPS.glob("*.mpg"))[:4]
    for k in range(40):                       # distinct names: each import adds new media
        c = src[k % len(src)]
        shutil.copy(c, clips / f"r{k:02d}.mpg")
        shutil.copy(c.with_suffix(".align"), clips / f"r{k:02d}.align")
    shm, inodes, watching = d / "project.sqlite-shm", set(), [True]

    def watch():                              # the WAL index must stay one file throughout
        while watching[0]:
            try:
                inodes.add(shm.stat().st_ino)
            except OSError:
                inodes.add(None)
            time.sleep(0.005)
    threading.Thread(target=watch, daemon=True).start()
    script = tmp_path / "window.py"
    script.write_text(WINDOW)
    window = _start([sys.executable, str(script), str(d), str(seconds), str(ROOT)]
                    + (["unsafe"] if unsafe else []),
                    env={**os.environ, "QT_QPA_PLATFORM": "offscreen"})
    wb = [sys.executable, "-m", "workbench"]
    imported, renamed, failures, k = [], [], [], 0
    t_end = time.time() + seconds - 2
    while time.time() < t_end and k < 40:
        name = f"r{k:02d}"
        procs = [(None, name, _start(wb + ["import", str(d), str(clips / f"{name}.mpg"),
                                           "--talker", "s1", "--workers", "1", "-q"]))]
        if imported:                          # meanwhile the previous one is renamed
            j = len(imported) - 1
            old = imported[j]
            procs.append((j, f"{old}x", _start(wb + ["media", str(d), "--rename", old,
                                                     f"{old}x"])))
        for j, what, p in procs:
            out = p.communicate(timeout=120)[0]
            if p.returncode != 0:
                failures.append(f"{what}: {out.strip()[-300:]}")
            elif j is not None:
                renamed.append(imported[j])
                imported[j] = what
            else:
                imported.append(what)
        k += 1
    out = window.communicate(timeout=seconds + 120)[0]
    watching[0] = False
    try:
        win = json.loads([x for x in out.splitlines() if x.startswith("{")][-1])
    except (ValueError, IndexError):
        win = {"writes": [], "errors": [f"window died: {out[-500:]}"]}
    check = subprocess.run(wb + ["check", str(d), "--json"], cwd=ROOT, capture_output=True,
                           text=True)
    return {"dir": d, "window": win, "shm_inodes": inodes, "imported": imported, "renamed": renamed,
            "failures": failures, "check": check}


def test_the_window_and_command_line_writers_on_one_project(tmp_path):
    r = run_two_programs(tmp_path, SECONDS)
    assert r["window"]["errors"] == [] and r["failures"] == [], (r["window"]["errors"][:3],
                                                                 r["failures"][:3])
    assert len(r["shm_inodes"]) == 1 and None not in r["shm_inodes"], \
        "project.sqlite-shm was deleted under the open window"
    # the writers overlapped (how many ran in the time depends on the machine's load)
    assert len(r["imported"]) >= 2 and len(r["window"]["writes"]) >= 10
    with Project.open(r["dir"]) as p:                   # every write kept
        for key in r["window"]["writes"]:
            assert p.get_meta(key) is not None, key
        names = {m.name for m in p.media()}
        assert set(r["imported"]) <= names
        for name in r["imported"]:
            assert p.get_alignment(name) is not None, name
    assert r["check"].returncode == 0, r["check"].stdout[-1000:]
    assert json.loads(r["check"].stdout)["ok"]
