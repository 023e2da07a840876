"""The codebook of a talker held in a project store (recordings brought in with
``workbench import``): each sentence's frames projected onto the talker's model from its
**tracked** landmarks, as in the paper (Section 3: the training video is tracked, every frame
mapped into the model space), its phones from the stored alignment, its split from
``workbench split``.

Landmarks per frame, by ``landmarks=``:

``tracked``  the predicted landmark sets the tracker stored for this model
             (``source = track:model=<id>``), every frame of the sentence; a sentence with an
             untracked frame is left out and named in the notes;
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
from core.synthesis.codebook import Codebook, CodebookError, _sha256, assemble_codebook
from core.synthesis.trajectory import Trajectory

__all__ = ["build_talker_codebook", "LANDMARK_SOURCES"]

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
                          gamma: float | None = None, v_statistic: str = "sd",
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
    for k, m in enumerate(media):
        sub = rep.sub(k / len(media) * 0.95, (k + 1) / len(media) * 0.95)
        al = project.get_alignment(m.id)
        lm = _frame_landmarks(project, m, kind, source)
        if al is None or lm is None:
            why = "no alignment" if al is None else f"{landmarks} landmarks missing"
            left_out.append(f"{m.name} ({why})")
            continue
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
    if "train" not in splits:
        raise CodebookError(f"{project.directory}: talker {talker!r} has no training sentence "
                            f"with an alignment and {landmarks} landmarks"
                            + (f" (left out: {', '.join(left_out[:5])})" if left_out else ""))
    notes = []
    if left_out:
        notes.append(f"{len(left_out)} recordings left out: " + ", ".join(left_out[:10])
                     + (" ..." if len(left_out) > 10 else ""))
    model_file = project.arrays_dir / f"{row.file_hash}.npz"
    settings = {"fps": float(media[0].fps or 25.0), "model_file": f"arrays/{model_file.name}",
                "model_sha256": _sha256(model_file), "model_id": row.id, "model_name": row.name,
                "talker": talker, "landmarks_source": landmarks}
    return assemble_codebook(ids, splits, trajs, poses, als, fm, rep, n_samples=n_samples,
                             shape_weight=shape_weight, gamma=gamma, v_statistic=v_statistic,
                             settings=settings, project=str(project.directory), notes=notes,
                             t_start=t_start)
