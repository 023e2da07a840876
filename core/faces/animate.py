"""The talker's synthesis spoken by a target face, in the target's own picture.

Where the face goes (``backdrop``):

* ``still``: the first frame the face was made from (an image's only frame), the face at that
  frame's pose; the head, hair and background are the person's own, held still;
* ``video``: the person's own video (the face's ``source``), each output frame on a frame of it
  (played forward then backward when shorter: :func:`core.synthesis.pingpong_index`) at that
  frame's head pose: the similarity taking the target's mean shape onto the frame's proposed
  landmarks, weighted to the rigid points (brows, eyes, nose: 1; jaw 0.25; lips 0.1) so the
  person's own speech does not move the pose, NaN frames interpolated;
* ``auto`` (default): ``video`` when the face has a per-frame track and its video is still
  readable, else ``still``.

The displaced model (:func:`core.faces.displaced_model`) is drawn by
:func:`core.synthesis.render_frames` / ``render_video``: same warps, same feathered blend
(:func:`core.synthesis.feather_alpha`) as the talker's own composites.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from core.faces.displace import displaced_model
from core.faces.target import FaceError, TargetFace
from core.media.progress import CancelFn, ProgressFn
from core.shape.align import procrustes

__all__ = ["FaceBackdrop", "face_backdrop", "rigid_weights", "animate_frames",
           "make_face_video", "BACKDROPS"]

BACKDROPS = ("auto", "still", "video")


def rigid_weights(model) -> np.ndarray:
    """(n_points,) pose weights: 1 for brows, eyes and nose, 0.25 jaw, 0.1 lips."""
    w = np.ones(model.n_points)
    sch = model.scheme
    groups = sch.groups if sch is not None else (
        {"jaw": range(17), "outer_lip": range(48, 60), "inner_lip": range(60, 68)}
        if model.n_points == 68 else {})
    for g, v in (("jaw", 0.25), ("outer_lip", 0.1), ("inner_lip", 0.1)):
        w[list(groups.get(g, ()))] = v
    return w


class FaceBackdrop:
    """A target's picture behind the animated face: ``frames`` (m, H, W, 3) uint8 and
    ``poses`` (m, 4) ``(a, b, tx, ty)``; ``kind`` ``still`` or ``video``."""

    def __init__(self, frames, poses, kind: str):
        self.frames, self.poses, self.kind = frames, np.asarray(poses, float), kind

    def for_frames(self, n: int) -> tuple[list[np.ndarray], np.ndarray]:
        """(``n`` background frames, ``(n, 4)`` poses)."""
        from core.synthesis.composite import pingpong_index

        idx = pingpong_index(len(self.frames), n)
        return [self.frames[i] for i in idx], self.poses[idx]


def _video_poses(model, face: TargetFace) -> np.ndarray:
    w = rigid_weights(model)
    t0 = face.mean_shape
    P = np.full((len(face.track), 4), np.nan)
    for i, x in enumerate(face.track):
        if np.isfinite(x).all():
            P[i] = procrustes(t0, x, w).params()
    ok = np.isfinite(P[:, 0])
    if not ok.any():
        raise FaceError(f"face {face.name!r}: no frame of its video has landmarks")
    t = np.arange(len(P))
    for c in range(4):
        P[:, c] = np.interp(t, t[ok], P[ok, c])
    if len(P) > 2:                                   # a light [1 2 1] / 4 filter: dlib jitter
        P[1:-1] = (P[:-2] + 2 * P[1:-1] + P[2:]) / 4
    return P


def face_backdrop(model, face: TargetFace, backdrop: str = "auto") -> FaceBackdrop:
    """The picture the animated ``face`` goes into (module docstring); ``face`` made for
    ``model`` (:meth:`TargetFace.for_model`)."""
    if backdrop not in BACKDROPS:
        raise FaceError(f"backdrop must be one of {', '.join(BACKDROPS)}, got {backdrop!r}")
    face = face.for_model(model)
    has_track = len(face.track) > 0 and np.isfinite(face.track[:, 0, 0]).any()
    readable = has_track and Path(face.source).is_file()
    if backdrop == "video" and not readable:
        why = "was made from a still" if not has_track else f"video {face.source} is missing"
        raise FaceError(f"face {face.name!r} {why}: use the still backdrop (or add the face "
                        "again from its video)")
    if backdrop == "still" or not readable:
        return FaceBackdrop(face.images[:1], face.poses[:1], "still")
    from core.media.video import VideoError, VideoReader

    try:
        with VideoReader(face.source) as reader:
            frames = np.stack(list(reader.iter_frames(0, min(len(reader), len(face.track)))))
    except VideoError as exc:
        raise FaceError(f"{face.source}: cannot read the video of face {face.name!r} ({exc})") \
            from None
    return FaceBackdrop(frames, _video_poses(model, face)[:len(frames)], "video")


def animate_frames(model, face: TargetFace, params: np.ndarray, *, n_shape: int | None = None,
                   appearance: str = "full", mouth_scale: bool = False,
                   match_opening: bool = False, backdrop: str = "auto", feather: float = 3.0,
                   progress: ProgressFn | None = None, cancel: CancelFn | None = None,
                   renderer: str = "mouth", codebook=None):
    """Yield the ``(H, W, 3)`` uint8 frames of the talker's ``params`` (n, k + l) spoken by
    ``face`` in its own picture (see :func:`core.faces.displaced_model` for ``appearance``,
    ``mouth_scale`` and ``match_opening``). ``renderer``: ``mouth`` (default) replaces only
    the speech region (of ``codebook``'s speech space, else from the model's lip motion) with
    the displaced model's pixels, the face's own picture elsewhere; ``whole-face`` the whole
    face (:mod:`core.synthesis.mouth_render`)."""
    from core.synthesis.render import render_frames

    dm = displaced_model(model, face, appearance=appearance, mouth_scale=mouth_scale,
                         match_opening=match_opening)
    bgs, poses = face_backdrop(model, face, backdrop).for_frames(len(params))
    from core.synthesis.mouth_render import check_renderer

    how = "mouth-model" if check_renderer(renderer) == "mouth" else renderer
    region = None
    if how != "whole-face":
        from core.synthesis.mouth_region import region_for

        region = region_for(dm, codebook)
    yield from render_frames(dm, params, n_shape=n_shape, pose=poses, background=bgs,
                             feather=feather, progress=progress, cancel=cancel,
                             renderer=how, region=region)


def make_face_video(project_dir, face, out_mp4, *, text: str | None = None, phones=None,
                    audio=None, transcript: str | None = None, n_best: int | None = None,
                    context: int | None = None, smoothing="gcv", csv_path=None,
                    appearance: str = "full",
                    mouth_scale: bool = False, match_opening: bool = False,
                    backdrop: str = "auto", feather: float = 3.0,
                    progress: ProgressFn | None = None, cancel: CancelFn | None = None,
                    renderer: str = "mouth", sound_blend: bool = True) -> dict:
    """End to end for a target face: the input (:func:`core.synthesis.utterance_phones`) ->
    the talker's synthesis (the project's codebook) -> ``face`` (a stored face's name, or a
    :class:`TargetFace`) speaking it in its own picture -> an H.264 mp4 with the audio
    (:func:`core.synthesis.make_video` with ``render_as``; ``sound_blend`` as there: the
    talker's own recording blends the face with what its sound says). Returns its summary,
    with the face's."""
    from core.synthesis.render import make_video

    project = Path(project_dir)
    if isinstance(face, str):
        from core.faces.storage import load_face
        from core.store.project import Project

        if not Project.is_project(project):
            raise FaceError(f"{project}: not a project store, so it holds no faces "
                            "(workbench face add)")
        with Project.open(project) as p:
            face = load_face(p, face)
    made = {}

    def render_as(model):
        made["face"] = f = face.for_model(model)
        made["model"] = displaced_model(model, f, appearance=appearance,
                                        mouth_scale=mouth_scale, match_opening=match_opening)
        made["backdrop"] = face_backdrop(model, f, backdrop)
        return made["model"], made["backdrop"]

    out = make_video(project, out_mp4, text=text, phones=phones, audio=audio,
                     transcript=transcript, n_best=n_best, context=context, smoothing=smoothing,
                     csv_path=csv_path, feather=feather, render_as=render_as,
                     renderer=renderer, sound_blend=sound_blend,
                     progress=progress, cancel=cancel)
    f, d, kind = made["face"], made["model"].metadata["displaced"], made["backdrop"].kind
    out.update({"notes": out["notes"] + list(f.settings.get("notes", [])),
                "face": f.name, "face_source": f.source, "backdrop": kind,
                "appearance": appearance, "mouth_scale": bool(mouth_scale),
                "match_opening": bool(match_opening),
                "mouth_ratio": round(d["mouth_ratio"], 4),
                "carried_scale": round(d["carried_scale"], 4),
                "composited_into": f"face {f.name}'s {'video' if kind == 'video' else 'picture'}"})
    return out
