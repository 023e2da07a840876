"""Importing the sample folder (:func:`core.sample.corpus.build_sample`) into a project store.

Media are *referenced, never copied*. When the project lives in the sample folder
(:meth:`core.store.project.Project.create_from_sample`, the GUI's way) the paths are relative
(``talker/s001.mp4``), so the folder can be moved as a whole; from a project elsewhere they are
absolute.
"""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

from core.sample.corpus import FORMAT
from core.shape.formats import read_pts
from core.speech.alignment_files import read_textgrid
from core.store.records import ImportSummary, StoreError

__all__ = ["import_sample", "read_manifest"]


def import_sample(project, directory: str | os.PathLike) -> ImportSummary:
    """Import into ``project`` (a :class:`core.store.project.Project`) a sample folder written
    by :func:`core.sample.corpus.build_sample`, in one transaction (all or nothing). From its ``project.json``: each talker sentence becomes a
    video media named by its id (``s001``) with attributes ``split``, ``text``, ``index``,
    ``source``; its TextGrid the alignment; its ``*.truth.npz`` ``landmarks`` (n, 68, 2)
    the ``truth`` kind of every frame; the ``annotated`` frames' ``.pts`` user landmarks
    (provenance ``manual``); the carphone clip the video media ``carphone``. Media are
    referenced in place (module docstring)."""
    t0 = time.perf_counter()
    root = Path(directory).resolve()
    manifest = read_manifest(root)
    scheme = manifest.get("scheme", "ibug68")
    n_media = n_al = n_user = n_truth = 0
    try:
        with project._tx():
            for src in manifest["sources"]:
                if src.get("kind") == "video":
                    project.add_video(root / src["video"], src["name"],
                                      attributes={"source": src["name"]})
                    n_media += 1
                    for a in src.get("annotated", []):  # placed by hand on the real clip
                        project.set_landmarks(src["name"], int(a["frame"]),
                                              read_pts(root / a["points"]), provenance="manual",
                                              scheme=scheme, source=a["points"])
                        n_user += 1
                    continue
                for s in src.get("sentences", []):
                    m = project.add_video(root / s["video"], s["id"], attributes={
                        "source": src["name"], "split": s["split"], "text": s["text"],
                        "index": s["index"]})
                    n_media += 1
                    project.set_alignment(m.id, read_textgrid(root / s["textgrid"]), s["textgrid"])
                    n_al += 1
                    with np.load(root / s["truth"], allow_pickle=False) as z:
                        truth = z["landmarks"]
                    if truth.ndim != 3 or truth.shape[0] > m.n_frames:
                        raise StoreError(f"{root / s['truth']}: landmarks of shape "
                                         f"{truth.shape} do not fit {m.n_frames} frames")
                    n_truth += project.set_many_landmarks(
                        ((m.id, i, p) for i, p in enumerate(truth)),
                        provenance="ground_truth", scheme=scheme, source=s["truth"])
            for a in manifest.get("annotated", []):
                project.set_landmarks(a["sentence"], int(a["frame"]), read_pts(root / a["points"]),
                                      provenance=a.get("provenance", "manual"), scheme=scheme,
                                      source=a["points"])
                n_user += 1
            project.set_meta("sample", json.dumps({"folder": project._stored_path(root),
                                                   "seed": manifest.get("seed"),
                                                   "imported": time.time()}))
    except (KeyError, TypeError, ValueError, OSError) as exc:  # format errors: ValueError
        raise StoreError(f"{root}: cannot import the sample project "
                         f"({type(exc).__name__}: {exc}); nothing was imported") from None
    return ImportSummary(n_media, n_al, n_user, n_truth, round(time.perf_counter() - t0, 3))


def read_manifest(root: Path) -> dict:
    """The checked ``project.json`` of a sample folder."""
    path = root / "project.json"
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise StoreError(f"{root}: not a sample project (no project.json)") from None
    except (OSError, ValueError) as exc:
        raise StoreError(f"{path}: unreadable sample manifest ({exc})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise StoreError(f"{path}: not a {FORMAT} manifest")
    if int(manifest.get("version", 0)) > 1:
        raise StoreError(f"{path}: sample version {manifest['version']} is newer than this "
                         "program reads (1)")
    return manifest
