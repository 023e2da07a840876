"""The codebook of a talker held in a project store (recordings brought in with
``workbench import``): each sentence's frames projected onto the talker's model from its
**tracked** landmarks, as in the paper (Section 3: the training video is tracked, every frame
mapped into the model space), its phones from the stored alignment, its split from
``workbench split``.

Landmarks per frame, by ``landmarks=``:

``tracked``  the predicted landmark sets the tracker stored for this model
             (``source = track:model=<id>``), every frame of the sentence; a sentence with an
             untracked frame is left out, named in the notes and listed with its reason in
             ``settings["left_out"]`` (:func:`core.store.provenance.left_out_recordings`:
             stale, untracked, partial, held out, no alignment);
``user``     the user's sets (all frames annotated; for tests and small corpora).

Held-out sentences (split ``test``) are projected too, so that evaluation can compare with them,
but never enter the observations (:func:`core.synthesis.codebook.assemble_codebook` reads only
``train``). A recording without a split counts as ``train``.
"""
from __future__ import annotations

import time

import numpy as np

from core.media.progress import CancelFn, ProgressFn, Reporter
from core.shape.dataset import media_source
from core.store.provenance import LeftOut, left_out_recordings
from core.synthesis.codebook import Codebook, CodebookError, _sha256, assemble_codebook
from core.synthesis.trajectory import Trajectory

__all__ = ["build_talker_codebook", "build_project_codebook", "LANDMARK_SOURCES"]

LANDMARK_SOURCES = ("tracked", "user")


def _model_row(project, model):
    rows = project.models()
    if not rows:
        raise CodebookError(f"{project.directory}: no model in the project; train one first "
                            "(workbench train PROJECT --talker NAME)")
    if model is None:
        return rows[-1]
    return project.get_model(model)


def _frame_landmarks(project, media, kind: str, source: str | None) -> np.ndarray | None:
    """(n_frames, n_points, 2) of every frame, or None if a frame has none (or NaN)."""
    rows = {r.frame: r for r in project.iter_landmarks(media.id, kind=kind)
            if source is None or r.source == source}
    if len(rows) < media.n_frames:
        return None
    pts = np.stack([rows[f].points for f in range(media.n_frames)])
    return pts if np.isfinite(pts).all() else None


def build_talker_codebook(project, talker: str, *, model=None, landmarks: str = "tracked",
                          n_samples: int = 5, shape_weight: float = 0.5,
                          gamma: float | None = None, v_statistic: str = "none",
                          progress: ProgressFn | None = None,
                          cancel: CancelFn | None = None) -> Codebook:
    """Build the codebook of ``talker`` (media whose ``source`` it is) from ``project`` (a
    :class:`core.store.Project`); ``model``: name or id (default the latest stored). The other
    parameters are :func:`core.synthesis.codebook.build_codebook`'s."""
    t_start, rep = time.perf_counter(), Reporter(progress, cancel)
    if landmarks not in LANDMARK_SOURCES:
        raise CodebookError(f"landmarks must be one of {', '.join(LANDMARK_SOURCES)}, "
                            f"not {landmarks!r}")
    row = _model_row(project, model)
    fm = project.load_model(row)
    media = [m for m in project.media() if media_source(m) == talker]
    if not media:
        raise CodebookError(f"{project.directory}: no media of talker {talker!r}")
    kind, source = ("predicted", f"track:model={row.id}") if landmarks == "tracked" \
        else ("user", None)
    ids, splits, trajs, poses, als, left_out = [], [], {}, {}, {}, []
    reasons = {x.name: x for x in left_out_recordings(project, talker, row.id,
                                                      landmarks=landmarks)}
    for k, m in enumerate(media):
        sub = rep.sub(k / len(media) * 0.95, (k + 1) / len(media) * 0.95)
        al = project.get_alignment(m.id)
        lm = _frame_landmarks(project, m, kind, source)
        if al is None or lm is None:
            why = reasons.get(m.name)
            left_out.append(why if why is not None and why.reason != "held out" else LeftOut(
                m.name, "unfitted", f"{landmarks} landmarks of some frames have no fit; "
                "re-track", retrack=landmarks == "tracked"))
            continue
        if m.name in reasons:                      # held out: projected, never observed
            left_out.append(reasons[m.name])
        if lm.shape[1] != fm.n_points:
            if fm.scheme is None or fm.scheme.source is None:
                raise CodebookError(f"{m.name}: landmarks have {lm.shape[1]} points, the model "
                                    f"{fm.n_points}")
            lm = np.stack([fm.scheme.from_source(x) for x in lm])
        params = np.empty((m.n_frames, fm.shape.n_modes + fm.appearance.n_modes))
        pz = np.empty((m.n_frames, 4))
        for i in range(m.n_frames):
            if i % 25 == 0:
                sub.step(i / m.n_frames, f"projecting {m.name} frame {i + 1}/{m.n_frames}")
            pose, p, q = fm.project(project.read_frame(m, i), lm[i])
            params[i], pz[i] = np.concatenate([p, q]), pose.params()
        fps = float(m.fps or 25.0)
        ids.append(m.name)
        splits.append(str(m.attributes.get("split", "train")))
        trajs[m.name], poses[m.name] = Trajectory(np.arange(m.n_frames) / fps, params), pz
        als[m.name] = al
    out = [f"{x.name} ({x.message})" for x in left_out if x.reason != "held out"]
    if "train" not in splits:
        raise CodebookError(f"{project.directory}: talker {talker!r} has no training sentence "
                            f"with an alignment and {landmarks} landmarks"
                            + (f" (left out: {', '.join(out[:5])})" if out else ""))
    notes = []
    if out:
        notes.append(f"{len(out)} recordings left out: " + ", ".join(out[:10])
                     + (" ..." if len(out) > 10 else ""))
    model_file = project.arrays_dir / f"{row.file_hash}.npz"
    settings = {"fps": float(media[0].fps or 25.0), "model_file": f"arrays/{model_file.name}",
                "model_sha256": _sha256(model_file), "model_id": row.id, "model_name": row.name,
                "talker": talker, "landmarks_source": landmarks,
                "left_out": [x.to_dict() for x in left_out]}   # structured, for the GUI
    return assemble_codebook(ids, splits, trajs, poses, als, fm, rep, n_samples=n_samples,
                             shape_weight=shape_weight, gamma=gamma, v_statistic=v_statistic,
                             settings=settings, project=str(project.directory), notes=notes,
                             t_start=t_start)


class TrackedOrTruth:
    """A ``landmarks_source`` for :func:`core.synthesis.codebook.build_codebook` on a sample
    folder: each sentence's **tracked** landmarks where the project store holds a track of
    every frame (the predicted sets of the latest model that tracked it: the paper's
    workflow), else the sample's ground truth (``truth=True``: always the truth; ``tracked``
    only: a sentence without a track is a :class:`CodebookError`). ``used`` counts them."""

    def __init__(self, directory, mode: str = "auto"):
        from core.store.project import Project

        self.mode, self.used = mode, {"tracked": 0, "truth": 0}
        self.store = Project.open(directory) if mode != "truth" and Project.is_project(
            directory) else None
        self.__name__ = {"truth": "truth_landmarks"}.get(mode, "tracked_landmarks")

    def __call__(self, project_dir, entry: dict) -> np.ndarray:
        from core.synthesis.codebook import truth_landmarks

        lm = self._tracked(entry["id"]) if self.store is not None else None
        if lm is not None:
            self.used["tracked"] += 1
            return lm
        if self.mode == "tracked":
            raise CodebookError(f"{entry['id']}: no track of every frame; track it first "
                                f"(workbench track {project_dir}) or build from the truth")
        self.used["truth"] += 1
        return truth_landmarks(project_dir, entry)

    def _tracked(self, name: str) -> np.ndarray | None:
        try:
            media = self.store.get_media(name)
        except Exception:
            return None
        for model_id in sorted({t.model_id for t in self.store.tracks(media)
                                if t.model_id is not None}, reverse=True):
            lm = _frame_landmarks(self.store, media, "predicted", f"track:model={model_id}")
            if lm is not None:
                return lm
        return None

    def describe(self) -> str:
        t, g = self.used["tracked"], self.used["truth"]
        return "tracked" if not g else "truth" if not t else f"tracked ({t}), truth ({g})"

    def close(self) -> None:
        if self.store is not None:
            self.store.close()


def build_project_codebook(directory, *, talker: str | None = None, model=None,
                           landmarks: str = "auto", progress: ProgressFn | None = None,
                           cancel: CancelFn | None = None, **kwargs) -> Codebook:
    """The codebook of a project folder, whichever kind it is.

    ``talker`` None and a sample folder (``project.json``): the sample's manifest
    (:func:`core.synthesis.codebook.build_codebook`), from each sentence's tracked landmarks
    where the store has them, else the ground truth (:class:`TrackedOrTruth`; ``landmarks``
    ``"auto"``, ``"tracked"`` or ``"truth"``; the codebook's ``landmarks_source`` says which
    were used). Otherwise a project store: the talker's recordings
    (:func:`build_talker_codebook`, ``landmarks`` ``"tracked"`` (``"auto"``) or ``"user"``;
    ``talker`` None takes the one with the most annotated frames,
    :func:`core.shape.dataset.default_training_source`). ``kwargs``: ``n_samples``,
    ``shape_weight``, ``gamma``, ``v_statistic``."""
    from pathlib import Path

    from core.shape.dataset import default_training_source
    from core.store.project import Project
    from core.synthesis.codebook import build_codebook

    directory = Path(directory)
    if talker is None and (directory / "project.json").exists():
        if landmarks not in ("auto", "tracked", "truth"):
            raise CodebookError(f"a sample's codebook is built from tracked or truth "
                                f"landmarks, not {landmarks!r}")
        source = TrackedOrTruth(directory, landmarks)
        try:
            cb = build_codebook(directory, landmarks_source=source, progress=progress,
                                cancel=cancel, **kwargs)
        finally:
            source.close()
        cb.settings["landmarks_source"] = source.describe()
        return cb
    landmarks = "tracked" if landmarks == "auto" else landmarks
    if not Project.is_project(directory):
        raise CodebookError(f"{directory}: neither a sample folder (project.json) nor a project "
                            "store (workbench import makes one)")
    with Project.open(directory) as p:
        talker = talker or default_training_source(p)
        if not talker:
            raise CodebookError(f"{directory}: no talker has annotated frames; annotate and "
                                "train a model first")
        return build_talker_codebook(p, talker, model=model, landmarks=landmarks,
                                     progress=progress, cancel=cancel, **kwargs)
