"""What a synthesis needs from a project folder: the codebook, the face model its parameters
belong to, the frame size, and for a talker of the project store the talker's own video to
composite the face into.

Two kinds of project hold a codebook (``PROJECT/codebook.npz``, written by ``workbench
codebook``):

* a **sample** folder (``project.json``): the model is ``PROJECT/model.npz``, the frame size
  the manifest's ``frame_size``;
* a **store** project of imported recordings (``project.sqlite``): the codebook's settings name
  the stored model it was built on (``model_file`` ``arrays/<hash>.npz``, ``model_sha256``,
  ``model_id``) and the ``talker``; the frame size is that of the talker's media.

:func:`synthesis_inputs` finds them and says plainly what is missing.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["SynthesisInputs", "synthesis_inputs", "codebook_model", "talker_frame_size",
           "sentence_video", "sentence_text", "SourceError"]


class SourceError(ValueError):
    """The project lacks what synthesis needs (the message names the file and the fix);
    ``tried``: what was looked at, for a caller with other candidates."""

    tried: list[str] = []


@dataclass(eq=False)
class SynthesisInputs:
    """A project's codebook and model. ``size``: (H, W) of the talker's frames or None;
    ``talker``: the codebook's talker (store projects) or None; ``model_source``: where the
    model came from; ``notes``: warnings for the user (e.g. a model changed since)."""

    directory: Path
    codebook: object
    model: object
    size: tuple[int, int] | None
    talker: str | None = None
    model_source: str = ""
    notes: list[str] = field(default_factory=list)

    @property
    def is_store(self) -> bool:
        return (self.directory / "project.sqlite").exists()


def codebook_model(directory, codebook) -> tuple[object, str, list[str]]:
    """``(model, source, notes)``: the model whose parameters the codebook holds.

    Tried in order: the stored model the codebook names (``settings["model_file"]``, relative
    to the project), ``PROJECT/model.npz``; the first with the codebook's numbers of shape and
    appearance parameters wins. :class:`SourceError` says what was tried."""
    from core.model.face_model import load_model
    from core.synthesis.codebook import _sha256

    directory = Path(directory)
    k, K = codebook.n_shape, len(codebook.scale)
    cands, tried = [], []
    named = codebook.settings.get("model_file")
    if named:
        cands.append((f"the project's model {codebook.settings.get('model_name', named)}",
                      directory / named))
    cands.append(("model.npz", directory / "model.npz"))
    seen = set()
    for label, path in cands:
        if path in seen:
            continue
        seen.add(path)
        if not path.exists():
            tried.append(f"{path} is missing")
            continue
        try:
            m = load_model(path)
        except Exception as exc:                   # a corrupt file is a message
            tried.append(f"{path} is unreadable ({exc})")
            continue
        if m.shape.n_modes != k or m.shape.n_modes + m.appearance.n_modes != K:
            tried.append(f"{path.name} has {m.shape.n_modes} + {m.appearance.n_modes} modes")
            continue
        notes = []
        want = codebook.settings.get("model_sha256")
        if want and _sha256(path) != want:
            notes.append(f"{path.name} has changed since the codebook was built: rebuild the "
                         "codebook for faithful faces")
        return m, label, notes
    err = SourceError(f"{directory}: no face model matches the codebook ({k} shape + {K - k} "
                      f"appearance parameters): {'; '.join(tried)}. Train a model and rebuild "
                      "the codebook (workbench codebook).")
    err.tried = tried
    raise err


def talker_frame_size(project, talker: str | None) -> tuple[int, int] | None:
    """(H, W) of ``talker``'s media (any media when None) in an open project store, or None."""
    from core.shape.dataset import media_source

    media = [m for m in project.media() if talker is None or media_source(m) == talker]
    return (int(media[0].height), int(media[0].width)) if media else None


def _store_frame_size(directory: Path, talker: str | None):
    from core.store.project import Project

    if not Project.is_project(directory):
        return None
    with Project.open(directory) as p:
        return talker_frame_size(p, talker)


def synthesis_inputs(directory) -> SynthesisInputs:
    """The codebook, model and frame size of ``directory`` (module docstring)."""
    from core.synthesis.codebook import Codebook

    directory = Path(directory)
    path = directory / "codebook.npz"
    if not path.exists():
        raise SourceError(f"{path} is missing: build it with  workbench codebook {directory}"
                          + ("" if (directory / "project.json").exists() else " --talker NAME"))
    cb = Codebook.load(path)
    model, source, notes = codebook_model(directory, cb)
    talker = cb.settings.get("talker")
    size = None
    manifest = directory / "project.json"
    if manifest.exists():
        fs = json.loads(manifest.read_text(encoding="utf-8")).get("frame_size")
        size = (int(fs[0]), int(fs[1])) if fs else None
    if size is None:
        size = _store_frame_size(directory, talker)
    return SynthesisInputs(directory, cb, model, size, talker, source, notes)


def sentence_video(directory, sid: str) -> Path | None:
    """The recording of sentence ``sid`` (its video, with the sentence's sound): the sample
    manifest's ``video`` entry, else the project store's media of that name; None if neither
    exists."""
    return sentence_videos(directory, [sid])[sid]


def sentence_videos(directory, sids) -> dict[str, Path | None]:
    """:func:`sentence_video` of each of ``sids``, the manifest read and the store opened once
    (opening and closing the store costs ~10 ms: a WAL checkpoint)."""
    directory, sids = Path(directory), list(dict.fromkeys(sids))
    out: dict[str, Path | None] = dict.fromkeys(sids)
    manifest = directory / "project.json"
    if manifest.exists():
        man = json.loads(manifest.read_text(encoding="utf-8"))
        for src in man.get("sources", []):
            for e in src.get("sentences", []):
                sid = e.get("id")
                if sid in out and out[sid] is None and e.get("video") and \
                        (directory / e["video"]).is_file():
                    out[sid] = directory / e["video"]
    rest = [s for s in sids if out[s] is None]
    if not rest:
        return out
    from core.store.project import Project
    from core.store.records import StoreError

    if Project.is_project(directory):
        with Project.open(directory) as p:
            for sid in rest:
                try:
                    path = Path(p.media_path(sid))
                except (StoreError, KeyError, ValueError):
                    continue
                out[sid] = path if path.is_file() else None
    return out


def sentence_text(codebook, sid: str, manifest: dict | None = None) -> str:
    """Sentence ``sid``'s text: from a sample's manifest (``project.json``, already read),
    else the words of its alignment in the codebook."""
    for src in (manifest or {}).get("sources", []):
        for e in src.get("sentences", []) or []:
            if e.get("id") == sid and e.get("text"):
                return e["text"]
    return " ".join(w.word for w in codebook.alignments[sid].words)
