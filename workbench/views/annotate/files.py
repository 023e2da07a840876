"""Landmark files of the Annotate view: import ``.pts`` / LJSON / CSV onto the current frame
or a folder onto the frames its file names number (1-based), export one frame or every
annotated frame. Functions of the view (its session, scheme, ``commit`` and ``_error``); every
import is an undoable command like any edit.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from PySide6 import QtCore, QtWidgets

from workbench.commands import LandmarkState

__all__ = ["import_dialog", "import_file", "import_folder", "export_dialog", "export"]


def _folder() -> str:
    return str(QtCore.QSettings().value("dialogs/landmarks", ""))


def _remember(path: str) -> None:
    QtCore.QSettings().setValue("dialogs/landmarks", str(Path(path).parent))


def _no_media(view) -> bool:
    if view.session.media is None or view.session.project is None:
        view.session.status.emit("No media: import a recording first (File > Import "
                                 "recordings...)")
        return True
    return False


def import_dialog(view) -> None:
    if _no_media(view):
        return
    path, _ = QtWidgets.QFileDialog.getOpenFileName(
        view, "Import landmarks for this frame", _folder(),
        "Landmarks (*.pts *.ljson *.json *.csv);;All files (*)")
    if path:
        _remember(path)
        import_file(view, path)


def import_file(view, path: str) -> bool:
    """Import one landmark file onto the current frame; a bad file changes nothing."""
    from core.shape import LandmarkFormatError, check_point_count, read_landmarks

    try:
        pts = read_landmarks(path)
        check_point_count(pts, view.scheme.n_points, path, view.scheme.name)
    except LandmarkFormatError as exc:
        view._error(f"Cannot import: {exc}")
        return False
    m = view.session.media
    if m is None:
        return False
    w, h = m.width or 0, m.height or 0
    fin = pts[np.isfinite(pts).all(axis=1)]
    if w and h and len(fin) and ((fin[:, 0] < -0.5 * w) | (fin[:, 0] > 1.5 * w)
                                 | (fin[:, 1] < -0.5 * h) | (fin[:, 1] > 1.5 * h)).any():
        view._error(f"Cannot import: {path}: points lie far outside the {w}x{h} frame "
                    f"(e.g. x={fin[0, 0]:g}, y={fin[0, 1]:g}); is it this video's file?")
        return False
    n = len(pts)
    view.commit(LandmarkState(pts, np.zeros(n, np.uint8), "manual", view.scheme.name),
                f"Import {Path(path).name}")
    return True


def import_folder(view, folder: str) -> int:
    """Import ``*.pts``/``*.ljson`` whose names end in a frame number (1-based)."""
    imported = 0
    view.session.undo_stack.beginMacro(f"Import {folder}")
    try:
        for f in sorted(Path(folder).iterdir()):
            m = re.search(r"(\d+)$", f.stem)
            if f.suffix.lower() not in (".pts", ".ljson") or not m:
                continue
            frame = int(m.group(1)) - 1
            if not 0 <= frame < view.session.media.n_frames:
                continue
            view.session.set_frame(frame)
            imported += bool(import_file(view, str(f)))
    finally:
        view.session.undo_stack.endMacro()
    return imported


def export_dialog(view) -> None:
    if _no_media(view):
        return
    path, _ = QtWidgets.QFileDialog.getSaveFileName(
        view, "Export this frame (or choose a folder name ending in / for all)", _folder(),
        "iBUG pts (*.pts);;LJSON (*.ljson)")
    if path:
        _remember(path)
        view.export(path, all_frames=path.endswith("/"))


def export(view, path: str, all_frames: bool = False) -> int:
    """Write this frame's landmarks to ``path``, or every annotated frame into a folder."""
    from core.shape import write_landmarks, write_ljson

    if _no_media(view):
        return 0
    m, p = view.session.media, view.session.project
    frames = p.annotated_frames(m.id) if all_frames else [view.session.frame]
    if not all_frames and p.get_landmarks(m.id, view.session.frame, kind="user") is None:
        view.session.status.emit(f"Frame {view.session.frame + 1} has no landmarks to export")
        return 0
    out = Path(path)
    written = 0
    for f in frames:
        row = p.get_landmarks(m.id, int(f), kind="user")
        if row is None:
            continue
        target = out / f"{m.name}_f{int(f) + 1:05d}.pts" if all_frames else out
        if target.suffix.lower() == ".ljson":
            write_ljson(target, row.points)
        else:
            if not np.isfinite(row.points).all():
                view._error(f"Frame {int(f) + 1} has unplaced points; .pts cannot hold them")
                continue
            write_landmarks(target, row.points)
        written += 1
    view.session.status.emit(f"Exported {written} frame(s) to {out}")
    return written
