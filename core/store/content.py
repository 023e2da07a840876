"""Project store, second half: what enters a project (media files, arrays, models, tracks,
codebooks, alignments, the sample folder), mixed into :class:`core.store.project.Project`.

Use it through :mod:`core.store` (``Project``, ``StoreError``, the row classes). This module is
the lower layer: it never imports :mod:`core.store.project`.

Arrays: ``put_arrays(**arrays)`` writes ``arrays/<hash>.npz`` (a plain uncompressed ``.npz``,
atomic, skipped if the file exists) where ``hash`` = :func:`arrays_hash` of the content, so
equal content is stored once whatever the zip timestamps. Models are stored the same way (the
model file's arrays), so ``arrays/<file_hash>.npz`` is itself a loadable model file.

The sample folder is imported by :mod:`core.store.sample_import`.
"""
from __future__ import annotations

import io
import json
import os
import tempfile
import time
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Mapping

import numpy as np

from core.media.atomic import atomic_write_bytes
from core.speech.alignment import Alignment, Segment, Word
from core.store.records import (CodebookRow, ImportSummary, Media, ModelRow, StoreError, TrackRow,
                                arrays_hash)

if TYPE_CHECKING:
    from core.model.face_model import FaceModel

__all__ = ["ProjectContent"]

_READERS_KEPT = 4  # open VideoReaders kept per project


def _media_row(r) -> Media:
    return Media(*r[:9], attributes=json.loads(r[9]))


class ProjectContent:
    """Media, arrays, models, tracks, codebooks, alignments and the sample importer.

    A mixin of :class:`core.store.Project` (it uses ``directory``, ``arrays_dir``, ``_q``,
    ``_tx``, ``_media_frames`` and the landmark methods from there)."""

    # ------------------------------------------------------------------------- media
    def _stored_path(self, path: str | os.PathLike) -> str:
        p = Path(path).resolve()
        return p.relative_to(self.directory).as_posix() if p.is_relative_to(self.directory) else str(p)

    def add_media_record(self, name: str, *, kind: str, path: str | os.PathLike, n_frames: int,
                         fps: float | None = None, width: int | None = None,
                         height: int | None = None, attributes: dict | None = None,
                         image_files: Iterable[str] | None = None) -> Media:
        """Low level: insert a media row from known facts without reading the file (importers,
        tests, benchmarks). ``image_files``: names of frames 0, 1, ... inside folder ``path``."""
        if kind not in ("video", "images"):
            raise StoreError(f"{self.directory}: media kind {kind!r} is not 'video' or 'images'")
        if self._q("SELECT 1 FROM media WHERE name = ?", (name,)):
            raise StoreError(f"{self.directory}: a media named {name!r} already exists")
        with self._tx() as c:
            mid = c.execute("INSERT INTO media (name, kind, path, n_frames, fps, width, height, "
                            "added, attributes) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                            (name, kind, self._stored_path(path), int(n_frames), fps, width, height,
                             time.time(), json.dumps(attributes or {}))).lastrowid
            if image_files is not None:
                c.executemany("INSERT INTO image_files VALUES (?, ?, ?)",
                              [(mid, i, f) for i, f in enumerate(image_files)])
        return self.get_media(mid)

    def add_video(self, path: str | os.PathLike, name: str | None = None, *,
                  attributes: dict | None = None) -> Media:
        """Add a video file (probed: frame count, fps, size); ``name`` defaults to its stem."""
        from core.media.video import VideoError, probe
        p = Path(path).resolve()
        try:
            info = probe(p)
        except VideoError as exc:
            raise StoreError(f"{self.directory}: cannot add video {exc}") from None
        return self.add_media_record(name or p.stem, kind="video", path=p, n_frames=info.n_frames,
                                     fps=info.fps, width=info.width, height=info.height,
                                     attributes=attributes)

    def add_image_folder(self, path: str | os.PathLike, name: str | None = None, *,
                         attributes: dict | None = None) -> Media:
        """Add a folder of images as frames in file-name order (size read from the first)."""
        from core.shape.dataset import IMAGE_EXTENSIONS, DatasetError, read_image
        p = Path(path).resolve()
        files = sorted(f.name for f in p.iterdir()
                       if f.suffix.lower() in IMAGE_EXTENSIONS) if p.is_dir() else []
        if not files:
            raise StoreError(f"{self.directory}: cannot add image folder {p}: "
                             + ("no images in it" if p.is_dir() else "not a folder"))
        try:
            h, w = read_image(p / files[0]).shape[:2]
        except DatasetError as exc:
            raise StoreError(f"{self.directory}: cannot add image folder {p}: {exc}") from None
        return self.add_media_record(name or p.name, kind="images", path=p, n_frames=len(files),
                                     width=w, height=h, attributes=attributes, image_files=files)

    def media(self) -> list[Media]:
        """Every media, by id."""
        return [_media_row(r) for r in self._q("SELECT * FROM media ORDER BY id")]

    def get_media(self, name_or_id: str | int | Media) -> Media:
        """A media by name or id (:class:`StoreError` if there is none)."""
        key = name_or_id.id if isinstance(name_or_id, Media) else name_or_id
        col = "name" if isinstance(key, str) else "id"
        rows = self._q(f"SELECT * FROM media WHERE {col} = ?", (key if col == "name" else int(key),))
        if not rows:
            raise StoreError(f"{self.directory}: no media {key!r}")
        return _media_row(rows[0])

    def set_media_attributes(self, media: str | int | Media, **attributes: Any) -> Media:
        """Merge ``attributes`` into the media's JSON attributes (None removes a key)."""
        m = self.get_media(media)
        attrs = {k: v for k, v in {**m.attributes, **attributes}.items() if v is not None}
        with self._tx() as c:
            c.execute("UPDATE media SET attributes = ? WHERE id = ?", (json.dumps(attrs), m.id))
        return self.get_media(m.id)

    def remove_media(self, media: str | int | Media) -> None:
        """Delete a media with (cascading) its landmarks, alignment and tracks."""
        m = self.get_media(media)
        with self._tx() as c:
            c.execute("DELETE FROM media WHERE id = ?", (m.id,))
        self._frames.pop(m.id, None)
        self._sizes.pop(m.id, None)
        if m.id in self._readers:
            self._readers.pop(m.id).close()

    def rename_media(self, media: str | int | Media, new_name: str) -> Media:
        """Give a media another name (its landmarks, alignment and tracks stay with it)."""
        m = self.get_media(media)
        new_name = str(new_name).strip()
        if not new_name:
            raise StoreError(f"{self.directory}: a media name cannot be empty")
        if new_name != m.name and self._q("SELECT 1 FROM media WHERE name = ?", (new_name,)):
            raise StoreError(f"{self.directory}: a media named {new_name!r} already exists")
        with self._tx() as c:
            c.execute("UPDATE media SET name = ? WHERE id = ?", (new_name, m.id))
        self._frames.pop(m.id, None)
        return self.get_media(m.id)

    def media_dependents(self, media: str | int | Media) -> dict[str, int]:
        """What goes with a media if it is removed: landmark sets by kind, tracks, alignment."""
        m = self.get_media(media)
        out = {f"{k} landmark sets": int(n) for k, n in self._q(
            "SELECT kind, COUNT(*) FROM landmarks WHERE media_id = ? GROUP BY kind", (m.id,))}
        out["tracks"] = int(self._q("SELECT COUNT(*) FROM tracks WHERE media_id = ?",
                                    (m.id,))[0][0])
        out["alignment"] = int(self._q("SELECT COUNT(*) FROM alignments WHERE media_id = ?",
                                       (m.id,))[0][0])
        return out

    def media_path(self, media: str | int | Media) -> Path:
        """Absolute path of the media's video file or image folder."""
        p = Path((media if isinstance(media, Media) else self.get_media(media)).path)
        return p if p.is_absolute() else self.directory / p

    def read_frame(self, media: str | int | Media, i: int) -> np.ndarray:
        """Frame ``i`` as (H, W, 3) uint8 RGB; the last few videos used stay open."""
        from core.media.video import VideoError, VideoReader
        from core.shape.dataset import DatasetError, read_image
        m = media if isinstance(media, Media) else self.get_media(media)
        if not 0 <= int(i) < m.n_frames:
            raise StoreError(f"{self.directory}: media {m.name!r} has no frame {i} "
                             f"({m.n_frames} frames)")
        try:
            if m.kind == "images":
                (f,), = self._q("SELECT file FROM image_files WHERE media_id = ? AND frame = ?",
                                (m.id, int(i)))
                return read_image(self.media_path(m) / f)
            reader = self._readers.pop(m.id, None) or VideoReader(self.media_path(m))
            self._readers[m.id] = reader
            while len(self._readers) > _READERS_KEPT:
                self._readers.popitem(last=False)[1].close()
            return reader.frame(int(i))
        except (VideoError, DatasetError, ValueError) as exc:
            raise StoreError(f"{self.directory}: media {m.name!r} frame {i}: {exc}") from None

    def _close_readers(self) -> None:
        while self._readers:
            self._readers.popitem()[1].close()

    # ------------------------------------------------------------------------ arrays
    def _array_file(self, h: str) -> Path:
        if not (isinstance(h, str) and len(h) == 64 and set(h) <= set("0123456789abcdef")):
            raise StoreError(f"{self.directory}: {h!r} is not an array hash")
        return self.arrays_dir / f"{h}.npz"

    def put_arrays(self, **arrays: np.ndarray) -> str:
        """Store named arrays in ``arrays/<hash>.npz`` (once per content); return the hash."""
        h = arrays_hash(arrays)
        path = self._array_file(h)
        if not path.exists():
            buf = io.BytesIO()
            with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED, allowZip64=True) as z:
                for name in sorted(arrays):
                    with z.open(f"{name}.npy", "w", force_zip64=True) as f:
                        np.lib.format.write_array(f, np.asarray(arrays[name]), allow_pickle=False)
            try:
                atomic_write_bytes(path, buf.getvalue())
            except OSError as exc:
                raise StoreError(f"{path}: cannot write arrays ({exc})") from None
        return h

    def get_arrays(self, h: str, *, verify: bool = True) -> dict[str, np.ndarray]:
        """The arrays stored under hash ``h`` (content checked against it unless ``verify``
        is False); never unpickles."""
        path = self._array_file(h)
        try:
            with np.load(path, allow_pickle=False) as z:
                out = {k: z[k] for k in z.files}
        except FileNotFoundError:
            raise StoreError(f"{path}: missing array file") from None
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            raise StoreError(f"{path}: unreadable array file ({exc})") from None
        if verify and arrays_hash(out) != h:
            raise StoreError(f"{path}: content does not match its hash (corrupt file)")
        return out

    # ------------------------------------------------------------------------ models
    def add_model(self, model: Any, name: str, *, metadata: dict | None = None) -> ModelRow:
        """Store a FaceModel, or a model ``.npz`` path (checked by loading it), as ``name``.
        ``metadata`` defaults to the model's own."""
        from core.model.face_model import load_model
        from core.model.model_file import ModelFormatError, save_model
        if self._q("SELECT 1 FROM models WHERE name = ?", (name,)):
            raise StoreError(f"{self.directory}: a model named {name!r} already exists")
        tmp = None
        try:
            if isinstance(model, (str, os.PathLike)):
                path, model = Path(model), load_model(model)
            else:
                fd, tmp = tempfile.mkstemp(suffix=".npz", dir=self.arrays_dir)
                os.close(fd)
                path = Path(tmp)
                save_model(model, path)
            with np.load(path, allow_pickle=False) as z:
                h = self.put_arrays(**{k: z[k] for k in z.files})
        except (ModelFormatError, OSError, ValueError) as exc:
            raise StoreError(f"{self.directory}: cannot add model {name!r}: {exc}") from None
        finally:
            if tmp:
                os.unlink(tmp)
        meta = json.dumps(dict(model.metadata if metadata is None else metadata))
        with self._tx() as c:
            mid = c.execute("INSERT INTO models (name, file_hash, created, metadata) "
                            "VALUES (?, ?, ?, ?)", (name, h, time.time(), meta)).lastrowid
        return self.get_model(mid)

    def models(self) -> list[ModelRow]:
        """Every stored model, by id."""
        return [ModelRow(*r[:4], metadata=json.loads(r[4]))
                for r in self._q("SELECT * FROM models ORDER BY id")]

    def get_model(self, name_or_id: str | int) -> ModelRow:
        """A model row by name or id."""
        found = [m for m in self.models() if name_or_id in (m.id, m.name)]
        if not found:
            raise StoreError(f"{self.directory}: no model {name_or_id!r}")
        return found[0]

    def load_model(self, row: ModelRow | str | int) -> FaceModel:
        """The :class:`core.model.FaceModel` of a stored model."""
        from core.model.face_model import load_model
        from core.model.model_file import ModelFormatError
        row = row if isinstance(row, ModelRow) else self.get_model(row)
        try:
            return load_model(self._array_file(row.file_hash))
        except ModelFormatError as exc:
            raise StoreError(f"{self.directory}: model {row.name!r}: {exc}") from None

    # ------------------------------------------------------------ tracks, codebooks
    def add_track(self, media: int | str | Media, arrays: Mapping[str, np.ndarray], *,
                  model: ModelRow | int | None = None, settings: dict | None = None) -> TrackRow:
        """Record a tracking run: its arrays (by hash), its model and settings."""
        mid = self._media_frames(media)[0]
        model_id = model.id if isinstance(model, ModelRow) else model
        h = self.put_arrays(**arrays)
        with self._tx() as c:
            tid = c.execute("INSERT INTO tracks (media_id, model_id, created, settings, arrays_hash)"
                            " VALUES (?, ?, ?, ?, ?)",
                            (mid, model_id, time.time(), json.dumps(settings or {}), h)).lastrowid
        return next(t for t in self.tracks(mid) if t.id == tid)

    def tracks(self, media: int | str | Media | None = None) -> list[TrackRow]:
        """Tracking runs (of one media, or all), by id."""
        where, args = ("", ()) if media is None else (" WHERE media_id = ?",
                                                      (self._media_frames(media)[0],))
        return [TrackRow(*r[:4], settings=json.loads(r[4]), arrays_hash=r[5])
                for r in self._q(f"SELECT * FROM tracks{where} ORDER BY id", args)]

    def add_codebook(self, name: str, arrays: Mapping[str, np.ndarray], *,
                     settings: dict | None = None) -> CodebookRow:
        """Store a codebook's arrays (by hash) under a unique name."""
        if self._q("SELECT 1 FROM codebooks WHERE name = ?", (name,)):
            raise StoreError(f"{self.directory}: a codebook named {name!r} already exists")
        h = self.put_arrays(**arrays)
        with self._tx() as c:
            c.execute("INSERT INTO codebooks (name, arrays_hash, settings, created) VALUES "
                      "(?, ?, ?, ?)", (name, h, json.dumps(settings or {}), time.time()))
        return next(cb for cb in self.codebooks() if cb.name == name)

    def codebooks(self) -> list[CodebookRow]:
        """Every stored codebook, by id."""
        return [CodebookRow(r[0], r[1], r[2], json.loads(r[3]), r[4])
                for r in self._q("SELECT * FROM codebooks ORDER BY id")]

    # -------------------------------------------------------------------- alignments
    def set_alignment(self, media_id: int | str | Media, alignment: Alignment,
                      source: str = "") -> None:
        """Store (replace) a media's alignment: phones as JSON rows [start, end, phone, label]
        and words as [start, end, word], seconds; ``source`` says where it came from."""
        mid = self._media_frames(media_id)[0]
        phones = [[s.start, s.end, s.phone, s.label] for s in alignment.phones]
        words = [[w.start, w.end, w.word] for w in alignment.words]
        with self._tx() as c:
            c.execute("INSERT INTO alignments (media_id, phones, words, source, updated) VALUES "
                      "(?, ?, ?, ?, ?) ON CONFLICT(media_id) DO UPDATE SET phones = excluded.phones,"
                      " words = excluded.words, source = excluded.source, updated = excluded.updated",
                      (mid, json.dumps(phones), json.dumps(words), source, time.time()))

    def get_alignment(self, media_id: int | str | Media) -> Alignment | None:
        """The media's alignment, or None (its ``source``: :meth:`alignment_source`)."""
        rows = self._q("SELECT phones, words FROM alignments WHERE media_id = ?",
                       (self._media_frames(media_id)[0],))
        if not rows:
            return None
        return Alignment(tuple(Segment(a, b, p, lab) for a, b, p, lab in json.loads(rows[0][0])),
                         tuple(Word(a, b, w) for a, b, w in json.loads(rows[0][1])))

    def alignment_source(self, media_id: int | str | Media) -> str | None:
        """Where the media's alignment came from (e.g. its TextGrid), or None."""
        rows = self._q("SELECT source FROM alignments WHERE media_id = ?",
                       (self._media_frames(media_id)[0],))
        return rows[0][0] if rows else None

    # ------------------------------------------------------------------------ sample
    def import_sample(self, directory: str | os.PathLike) -> ImportSummary:
        """Import a sample folder, in one transaction (all or nothing):
        :func:`core.store.sample_import.import_sample`."""
        from core.store.sample_import import import_sample
        return import_sample(self, directory)

    @classmethod
    def create_from_sample(cls, sample_dir: str | os.PathLike) -> "ProjectContent":
        """The project ``sample_dir/project.sqlite`` over a sample folder, created and imported
        on the first call (media referenced relative to it); later calls just open it."""
        root = Path(sample_dir).resolve()
        from core.store.sample_import import read_manifest
        read_manifest(root)
        project = cls.open(root) if cls.is_project(root) else cls._create_in(root)
        try:
            if project.get_meta("sample") is None:
                project.import_sample(root)
        except BaseException:
            project.close()
            raise
        return project
