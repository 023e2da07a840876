"""A target face from an image or a video file: the frames, their landmarks (dlib's automatic
proposals, :mod:`core.shape.proposals`, or the user's corrected landmark files), and for a
video the landmarks of every frame (the head pose of a video backdrop).

Landmarks come in the iBUG-68 order (dlib's, or ``.pts`` / LJSON / CSV files read by
:func:`core.shape.read_landmarks`) and are converted to the model's scheme
(:func:`core.shape.to_scheme`: e.g. ``mouth38`` keeps the lower face). The predictor was trained
on iBUG 300-W, whose licence excludes commercial use (``PROPOSAL_LICENCE``).
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from core.faces.target import FaceError, TargetFace, build_face
from core.media.progress import CancelFn, ProgressFn, Reporter

__all__ = ["face_from_file", "face_from_media", "read_frames", "default_frames",
           "DEFAULT_N_FRAMES"]

#: frames of a video the mean comes from when none are named (evenly spaced).
DEFAULT_N_FRAMES = 5


def default_frames(n: int, k: int = DEFAULT_N_FRAMES) -> list[int]:
    """``k`` frames evenly spaced over an ``n``-frame video (all of them if fewer)."""
    if n <= k:
        return list(range(n))
    return [int(round(v)) for v in np.linspace(0, n - 1, k + 2)[1:-1]]


def read_frames(path, frames: Sequence[int] | None = None
                ) -> tuple[dict[int, np.ndarray], int, bool, float]:
    """``({frame index: (H, W, 3) uint8 RGB}, n_frames, is_video, fps)`` of an image or a
    video file: every frame, or only ``frames`` (of a video); :class:`FaceError` naming the
    file if it is neither, or a frame is outside it."""
    from core.media.video import VideoError, VideoReader
    from core.shape.dataset import IMAGE_EXTENSIONS, DatasetError, read_image

    p = Path(path)
    if not p.is_file():
        raise FaceError(f"{p}: no such image or video file")
    if p.suffix.lower() in IMAGE_EXTENSIONS:
        try:
            return {0: read_image(p)}, 1, False, 0.0
        except DatasetError as exc:
            raise FaceError(f"{p}: cannot read the image ({exc})") from None
    try:
        with VideoReader(p) as reader:
            n, fps = len(reader), float(reader.info.fps or 25.0)
            bad = [f for f in (frames or ()) if not 0 <= f < n]
            if bad:
                raise FaceError(f"{p}: frame {bad[0]} is outside the {n} frames of the video")
            if frames is None:
                got = dict(enumerate(reader.iter_frames(0, n)))
            else:
                got = {int(f): reader.frame(int(f)) for f in sorted(set(frames))}
    except VideoError as exc:
        raise FaceError(f"{p}: not a readable image or video ({exc})") from None
    if n == 0:
        raise FaceError(f"{p}: the video has no frames")
    return got, n, True, fps


def _to_model_scheme(model, pts: np.ndarray, who: str) -> np.ndarray:
    from core.shape.dataset import to_scheme

    if model.scheme is None:
        if len(pts) != model.n_points:
            raise FaceError(f"{who}: {len(pts)} landmarks, the model has {model.n_points}")
        return pts
    out = to_scheme(pts, "ibug68" if len(pts) == 68 else None, model.scheme)
    if out is None:
        raise FaceError(f"{who}: {len(pts)} landmarks cannot be converted to the model's "
                        f"{model.scheme.name} scheme")
    return np.asarray(out, float)


def face_from_file(model, path, *, name: str = "face", frames: Sequence[int] | None = None,
                   landmarks: Sequence | None = None, track: bool = True, upsample: int = 1,
                   progress: ProgressFn | None = None, cancel: CancelFn | None = None
                   ) -> TargetFace:
    """The :class:`TargetFace` of the person in ``path`` (an image or a video).

    Parameters
    ----------
    model : the talker's :class:`core.model.FaceModel` (the means are made in its frames).
    frames : 0-based frames the mean comes from (default: the image, or
        :data:`DEFAULT_N_FRAMES` evenly spaced frames of a video); frames where dlib finds no
        face are left out (noted in ``settings["notes"]``).
    landmarks : the user's landmarks instead of dlib's for those frames: one landmark file
        path or ``(n, 2)`` array per frame (the same count as ``frames``).
    track : for a video, also propose landmarks on every frame (the head pose of a video
        backdrop, :mod:`core.faces.animate`); ~50 ms a 360x288 frame.
    upsample : dlib's detector upsampling (1 finds faces down to ~40 px wide).
    """
    rep = Reporter(progress, cancel)
    rep.step(0.0, f"reading {Path(path).name}")
    who = f"{path}"
    everything = track or frames is None
    images, n_source, is_video, fps = read_frames(
        path, None if everything else [int(f) for f in frames])
    if is_video and not track and frames is None:
        images = {f: images[f] for f in default_frames(n_source)}
    if frames is None:
        frames = default_frames(n_source) if is_video else [0]
        if landmarks is not None and is_video and len(landmarks) != len(frames):
            raise FaceError(f"{who}: {len(landmarks)} landmark files: name their frames "
                            "(--frames)")
    frames = [int(f) for f in frames]
    bad = [f for f in frames if f not in images]
    if bad:
        raise FaceError(f"{who}: frame {bad[0]} is outside the {n_source} frame(s) of the file")
    notes: list[str] = []
    proposer = None
    if landmarks is None or (is_video and track):
        from core.shape.proposals import LandmarkProposer, proposals_available

        ok, why = proposals_available()
        if not ok:
            raise FaceError(f"{who}: {why}; or give the landmarks of each frame (--landmarks)")
        proposer = LandmarkProposer(upsample=upsample)
    if landmarks is not None:
        if len(landmarks) != len(frames):
            raise FaceError(f"{who}: {len(landmarks)} landmark files for {len(frames)} frames")
        pts = [_read_points(lm) for lm in landmarks]
        kept = frames
        how = "file"
    else:
        pts, kept = [], []
        for j, f in enumerate(frames):
            rep.step(0.05 + 0.25 * j / max(len(frames), 1), f"landmarks of frame {f}")
            prop = proposer.best(images[f])
            if prop is None:
                notes.append(f"no face found on frame {f}: left out")
                continue
            pts.append(prop.points)
            kept.append(f)
        how = "dlib"
        if not kept:
            raise FaceError(f"{who}: dlib found no face on frame(s) "
                            f"{', '.join(map(str, frames))}; give other frames or landmarks")
    pts = [_to_model_scheme(model, np.asarray(p, float), f"{who} frame {f}")
           for p, f in zip(pts, kept)]
    tr = None
    if is_video and track:
        tr = _track(model, (images[i] for i in range(n_source)), n_source, proposer,
                    rep.sub(0.3, 0.95), who, notes)
    rep.step(0.95, "mean shape and appearance")
    face = build_face(model, [images[f] for f in kept], pts, name=name,
                      source=str(Path(path).resolve()),
                      frames=kept, track=tr,
                      settings={"landmarks": how, "video": is_video, "fps": fps,
                                "n_source_frames": n_source, "notes": notes})
    rep.step(1.0, "done")
    return face


def _track(model, frames, n: int, proposer, rep: Reporter, who: str, notes: list) -> np.ndarray:
    """(n, n_points, 2) dlib's landmarks of each of ``n`` frames (NaN where no face)."""
    rows = []
    for i, img in enumerate(frames):
        rep.step(i / max(n, 1), f"head pose: frame {i + 1}/{n}")
        prop = proposer.best(img)
        rows.append(np.full((model.n_points, 2), np.nan) if prop is None else
                    _to_model_scheme(model, prop.points, f"{who} frame {i}"))
    tr = np.stack(rows)
    missed = int(np.isnan(tr[:, 0, 0]).sum())
    if missed:
        notes.append(f"no face found on {missed} of {n} frames (pose interpolated)")
    return tr


def face_from_media(model, project, media, *, name: str = "face",
                    frames: Sequence[int] | None = None, track: bool = True,
                    progress: ProgressFn | None = None, cancel: CancelFn | None = None
                    ) -> TargetFace:
    """The :class:`TargetFace` of a project media from the user's landmarks on its frames
    (placed or corrected by hand in the Annotate view, or dlib's proposals once accepted):
    ``frames`` (default every frame with user landmarks). For a video, ``track`` also proposes
    landmarks on every frame for the head pose of a video backdrop."""
    from core.shape.dataset import to_scheme

    rep = Reporter(progress, cancel)
    m = project.get_media(media)
    who = f"{project.directory}: media {m.name!r}"
    frames = [int(f) for f in (project.annotated_frames(m.id) if frames is None else frames)]
    if not frames:
        raise FaceError(f"{who} has no frame with your landmarks: annotate (or propose and "
                        "accept) one first")
    images, pts = [], []
    for f in frames:
        ls = project.get_landmarks(m.id, f)
        if ls is None:
            raise FaceError(f"{who} frame {f} has no landmarks of yours")
        want = model.scheme
        got = ls.points if want is None else to_scheme(ls.points, ls.scheme, want)
        if got is None or len(got) != model.n_points:
            raise FaceError(f"{who} frame {f}: {ls.scheme} landmarks, the model needs "
                            f"{getattr(want, 'name', model.n_points)}")
        if not np.isfinite(got).all():
            raise FaceError(f"{who} frame {f} has unplaced points; place them all first")
        images.append(project.read_frame(m, f))
        pts.append(np.asarray(got, float))
    rep.step(0.1, "landmarks read")
    notes: list[str] = []
    tr = None
    if m.kind == "video" and track:
        from core.shape.proposals import LandmarkProposer, proposals_available

        ok, why = proposals_available()
        if not ok:
            notes.append(f"no head pose track ({why}): composited into its first frame")
        else:
            proposer = LandmarkProposer()
            tr = _track(model, (project.read_frame(m, i) for i in range(m.n_frames)),
                        m.n_frames, proposer, rep.sub(0.1, 0.95), who, notes)
    face = build_face(model, images, pts, name=name, source=str(project.media_path(m)),
                      frames=frames, track=tr,
                      settings={"landmarks": "user", "media": m.name, "video": m.kind == "video",
                                "fps": float(m.fps or 0.0), "n_source_frames": m.n_frames,
                                "notes": notes})
    rep.step(1.0, "done")
    return face


def _read_points(lm) -> np.ndarray:
    if isinstance(lm, (str, Path)):
        from core.shape.formats import read_landmarks

        return np.asarray(read_landmarks(lm), float)
    return np.asarray(lm, float)
