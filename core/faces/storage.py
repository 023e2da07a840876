"""Target faces in a project store (:mod:`core.store.faces`): the arrays of
:meth:`core.faces.TargetFace.to_arrays` under the face's name, its source file and settings."""
from __future__ import annotations

from core.faces.target import TargetFace

__all__ = ["save_face", "load_face", "face_summary"]


def save_face(project, face: TargetFace, *, replace: bool = False):
    """Store ``face`` in the open :class:`core.store.Project` under ``face.name``; returns the
    :class:`core.store.FaceRow`. A name already taken is refused unless ``replace``."""
    return project.add_face(face.name, face.to_arrays(), source=face.source,
                            settings=face.settings, replace=replace)


def load_face(project, name: str) -> TargetFace:
    """The face named ``name`` of the open project (``StoreError`` listing the stored faces if
    there is none; :class:`core.faces.FaceError` if its arrays are malformed)."""
    row = project.get_face(name)
    return TargetFace.from_arrays(row.name, project.face_arrays(name), source=row.source,
                                  settings=row.settings)


def face_summary(row) -> dict:
    """A stored face's row as a JSON-ready dict (``workbench face list --json``)."""
    s = row.settings or {}
    return {"name": row.name, "source": row.source, "frames": s.get("n_frames"),
            "landmarks": s.get("landmarks"), "video": bool(s.get("video")),
            "frame_size": s.get("frame_size"), "scheme": s.get("scheme"),
            "model_key": s.get("model_key"), "notes": s.get("notes", []),
            "created": row.created}
