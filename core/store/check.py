"""Checking a project store, and pruning what nothing refers to (``workbench check``).

A project is ``project.sqlite`` plus ``arrays/<sha256>.npz`` files named by their content
(:mod:`core.store`). Arrays are written before the row that refers to them (so a crash never
leaves a row without its file); a crash between the two, a cancelled run or a superseded track
leaves files nothing refers to. :func:`check_project` reports, without changing anything:

* ``sqlite``: ``PRAGMA integrity_check`` and ``PRAGMA foreign_key_check`` of the database;
* ``missing``: array files that rows refer to (models, tracks, codebooks) but that are gone;
* ``corrupt``: array files that cannot be read or whose content no longer matches their name
  (with ``verify``, the default; every file is read, ~1 s per GB);
* ``media_missing``: media whose video file or image folder (or one of its images) is gone;
* ``orphans``: files in ``arrays/`` no row refers to, and temporary files of interrupted
  atomic writes, with their sizes and ages.

With ``prune=True`` the orphans older than ``min_age_s`` (default one hour: a file younger than
that may belong to a run still writing its row) are deleted and listed in ``pruned``.
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from core.media.progress import CancelFn, ProgressFn, Reporter
from core.store.records import StoreError

__all__ = ["CheckReport", "check_project", "PRUNE_MIN_AGE_S"]

PRUNE_MIN_AGE_S = 3600.0


@dataclass
class CheckReport:
    """What :func:`check_project` found (paths relative to the project folder)."""

    project: str
    sqlite: list[str] = field(default_factory=list)          # problems; empty = "ok"
    missing: list[dict] = field(default_factory=list)        # {what, file}
    corrupt: list[dict] = field(default_factory=list)        # {what, file, problem}
    media_missing: list[dict] = field(default_factory=list)  # {media, path}
    orphans: list[dict] = field(default_factory=list)        # {file, bytes, age_s}
    pruned: list[str] = field(default_factory=list)
    referenced: int = 0
    verified: bool = False

    @property
    def ok(self) -> bool:
        """No damage found (orphans are waste, not damage)."""
        return not (self.sqlite or self.missing or self.corrupt or self.media_missing)

    def to_dict(self) -> dict:
        return dict(asdict(self), ok=self.ok,
                    orphan_bytes=sum(o["bytes"] for o in self.orphans))


def _references(project) -> dict[str, list[str]]:
    """array hash -> what refers to it ("model 'name'", "track 3 of 's001'", ...)."""
    refs: dict[str, list[str]] = {}
    names = {m.id: m.name for m in project.media()}
    for m in project.models():
        refs.setdefault(m.file_hash, []).append(f"model {m.name!r}")
    for t in project.tracks():
        refs.setdefault(t.arrays_hash, []).append(
            f"track {t.id} of {names.get(t.media_id, t.media_id)!r}")
    for c in project.codebooks():
        refs.setdefault(c.arrays_hash, []).append(f"codebook {c.name!r}")
    for f in project.faces():
        refs.setdefault(f.arrays_hash, []).append(f"face {f.name!r}")
    return refs


def check_project(project, *, verify: bool = True, prune: bool = False,
                  min_age_s: float = PRUNE_MIN_AGE_S, progress: ProgressFn | None = None,
                  cancel: CancelFn | None = None) -> CheckReport:
    """Check an open :class:`core.store.Project` (module docstring); prune orphans if asked."""
    rep = Reporter(progress, cancel)
    root = Path(project.directory)
    out = CheckReport(project=str(root), verified=bool(verify))
    rel = lambda p: str(Path(p).relative_to(root))           # noqa: E731
    rep.step(0.0, "checking the database")
    rows = project._q("PRAGMA integrity_check")
    if [tuple(r) for r in rows] != [("ok",)]:
        out.sqlite += [str(r[0]) for r in rows]
    for table, rowid, parent, _fk in project._q("PRAGMA foreign_key_check"):
        out.sqlite.append(f"{table} row {rowid} refers to a missing {parent} row")
    refs = _references(project)
    out.referenced = len(refs)
    for k, (h, what) in enumerate(sorted(refs.items())):
        rep.step(0.05 + 0.85 * k / max(len(refs), 1), f"checking array file {k + 1}/{len(refs)}")
        path = project._array_file(h)
        if not path.exists():
            out.missing.append({"what": ", ".join(what), "file": rel(path)})
        elif verify:
            try:
                project.get_arrays(h, verify=True)
            except StoreError as exc:
                problem = str(exc).split(": ", 1)[-1]
                out.corrupt.append({"what": ", ".join(what), "file": rel(path), "problem": problem})
    rep.step(0.9, "checking media files")
    for m in project.media():
        p = project.media_path(m)
        if m.kind == "images":
            files = [f for (f,) in project._q("SELECT file FROM image_files WHERE media_id = ?",
                                              (m.id,))]
            gone = [f for f in files if not (p / f).is_file()]
            if not p.is_dir() or gone:
                out.media_missing.append({"media": m.name, "path": str(p),
                                          "missing_images": len(gone) if p.is_dir() else len(files)})
        elif not p.is_file():
            out.media_missing.append({"media": m.name, "path": str(p)})
    now = time.time()
    known = {f"{h}.npz" for h in refs}
    for f in sorted(project.arrays_dir.iterdir()) if project.arrays_dir.is_dir() else []:
        if f.is_file() and f.name not in known:
            st = f.stat()
            out.orphans.append({"file": rel(f), "bytes": int(st.st_size),
                                "age_s": round(now - st.st_mtime, 1)})
    if prune:
        for o in out.orphans:
            if o["age_s"] >= min_age_s:
                try:
                    (root / o["file"]).unlink()
                except FileNotFoundError:
                    continue
                except OSError as exc:
                    raise StoreError(f"{root / o['file']}: cannot delete ({exc})") from None
                out.pruned.append(o["file"])
    rep.step(1.0, "checked")
    return out
