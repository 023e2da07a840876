"""Loading for the Synthesis view: ``PROJECT/codebook.npz``, the face model it was built on
(``PROJECT/model.npz``, else the store's latest model, whichever has the codebook's parameter
counts), and the project manifest's sentence texts, videos and frame size.

Plain functions without Qt: what cannot be loaded raises :class:`NotReady` with the message for
the user. :class:`workbench.views.synthesis.view.SynthView` holds what they return and shows
the messages.
"""
from __future__ import annotations

import json
from pathlib import Path

from workbench.jobs import error_text

__all__ = ["NotReady", "read_codebook", "read_manifest", "match_model", "parameter_names",
           "sentence_text", "frame_size", "talker_frame_size", "CODEBOOK_FILE",
           "MODEL_FILE", "NO_PROJECT_TEXT"]

CODEBOOK_FILE = "codebook.npz"
MODEL_FILE = "model.npz"
NO_PROJECT_TEXT = "Open a project (a sample folder with its codebook) to synthesise."


class NotReady(Exception):
    """Synthesis cannot start: ``str(exc)`` says why, for the user."""


def read_codebook(directory: Path):
    """``directory``'s synthesis codebook (:class:`core.synthesis.Codebook`)."""
    from core.synthesis import Codebook

    path = directory / CODEBOOK_FILE
    if not path.exists():
        raise NotReady(f"No synthesis codebook in {directory}: build it in the Codebook tab or "
                       f"run  workbench codebook {directory}")
    global _LOADED
    try:
        st = path.stat()
        key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
        if _LOADED is None or _LOADED[0] != key:  # the views opening a project share one load
            _LOADED = (key, Codebook.load(path))
        return _LOADED[1]
    except Exception as exc:  # a corrupt file is a message
        raise NotReady(f"Cannot read the codebook {path}: {error_text(exc)}") from exc


#: the last codebook read: (path, mtime, size) and the Codebook (read-only to its users).
_LOADED = None


def read_manifest(directory: Path) -> dict:
    """``directory/project.json`` ({} when absent or unreadable)."""
    try:
        mf = directory / "project.json"
        return json.loads(mf.read_text(encoding="utf-8")) if mf.exists() else {}
    except (OSError, ValueError):
        return {}


def match_model(codebook, directory: Path, session_model) -> tuple[object, str, list[str]]:
    """``(model, source, notes)``: the model the codebook's parameters belong to -- the
    stored model it names or ``directory/model.npz``
    (:func:`core.synthesis.sources.codebook_model`), else ``session_model`` (the store's
    latest) if it has the codebook's shape and appearance counts; ``notes`` are warnings for
    the user."""
    from core.synthesis.sources import SourceError, codebook_model

    cb = codebook
    k, K = cb.n_shape, len(cb.scale)
    try:
        return codebook_model(directory, cb)
    except SourceError as exc:
        tried = list(exc.tried)
    m = session_model
    if m is not None and m.shape.n_modes == k and m.shape.n_modes + m.appearance.n_modes == K:
        return m, "the project's latest model", []
    if m is not None:
        tried.append(f"the project's latest model has {m.shape.n_modes} + "
                     f"{m.appearance.n_modes} modes")
    why = "; ".join(tried) or "no model.npz and no model in the project"
    raise NotReady(f"No face model matches the codebook ({k} shape + {K - k} appearance "
                   f"parameters): {why}. Train one and rebuild the codebook.")


def parameter_names(codebook) -> list[str]:
    """'p1'..'pk' (shape) then 'q1'..'ql' (appearance); [] without a codebook."""
    if codebook is None:
        return []
    k, K = codebook.n_shape, len(codebook.scale)
    return [f"p{i + 1}" for i in range(k)] + [f"q{i + 1}" for i in range(K - k)]


def sentence_text(manifest: dict, codebook, sid: str) -> str:
    """Sentence ``sid``'s text: from project.json, else the words of its alignment
    (:func:`core.synthesis.sources.sentence_text`)."""
    from core.synthesis.sources import sentence_text as text_of

    return text_of(codebook, sid, manifest)


def talker_frame_size(project, codebook):
    """(H, W) of the codebook's talker's media in the project store, or None."""
    from core.synthesis.sources import talker_frame_size as size_of

    talker = None if codebook is None else codebook.settings.get("talker")
    return size_of(project, talker) if project is not None and talker else None


def frame_size(manifest: dict):
    """(H, W) of the frames: the project's frame size (as ``workbench``'s make_video)."""
    fs = manifest.get("frame_size")
    return (int(fs[0]), int(fs[1])) if fs else None
