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

import time
from pathlib import Path

import numpy as np

from core.faces.displace import displaced_model
from core.faces.target import FaceError, TargetFace
from core.media.progress import CancelFn, ProgressFn, Reporter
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
                   progress: ProgressFn | None = None, cancel: CancelFn | None = None):
    """Yield the ``(H, W, 3)`` uint8 frames of the talker's ``params`` (n, k + l) spoken by
    ``face`` in its own picture (see :func:`core.faces.displaced_model` for ``appearance``,
    ``mouth_scale`` and ``match_opening``)."""
    from core.synthesis.render import render_frames

    dm = displaced_model(model, face, appearance=appearance, mouth_scale=mouth_scale,
                         match_opening=match_opening)
    bgs, poses = face_backdrop(model, face, backdrop).for_frames(len(params))
    yield from render_frames(dm, params, n_shape=n_shape, pose=poses, background=bgs,
                             feather=feather, progress=progress, cancel=cancel)


def make_face_video(project_dir, face, out_mp4, *, text: str | None = None, phones=None,
                    audio=None, transcript: str | None = None, n_best: int = 3,
                    context: int = 1, smoothing="gcv", csv_path=None, appearance: str = "full",
                    mouth_scale: bool = False, match_opening: bool = False,
                    backdrop: str = "auto", feather: float = 3.0,
                    progress: ProgressFn | None = None, cancel: CancelFn | None = None) -> dict:
    """End to end for a target face: the input (:func:`core.synthesis.utterance_phones`) ->
    the talker's synthesis (the project's codebook) -> ``face`` (a stored face's name, or a
    :class:`TargetFace`) speaking it in its own picture -> an H.264 mp4 with the audio.
    Returns a summary like :func:`core.synthesis.make_video`'s."""
    import tempfile

    from core.media.video import write_video
    from core.synthesis.render import RenderError, utterance_phones, write_trajectory_csv
    from core.synthesis.sources import SourceError, synthesis_inputs
    from core.synthesis.unit_selection import synthesize_parameters

    project, rep = Path(project_dir), Reporter(progress, cancel)
    t = {"start": time.perf_counter()}
    try:
        inputs = synthesis_inputs(project)
    except SourceError as exc:
        raise RenderError(str(exc)) from None
    cb, model = inputs.codebook, inputs.model
    if isinstance(face, str):
        from core.faces.storage import load_face
        from core.store.project import Project

        if not Project.is_project(project):
            raise FaceError(f"{project}: not a project store, so it holds no faces "
                            "(workbench face add)")
        with Project.open(project) as p:
            face = load_face(p, face)
    face = face.for_model(model)
    bd = face_backdrop(model, face, backdrop)
    t["load"] = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="synth-face-") as tmp:
        rep.step(0.0, "phones and durations")
        segs, sound, source = utterance_phones(text=text, phones=phones, audio=audio,
                                               transcript=transcript, workdir=tmp)
        t["input"] = time.perf_counter()
        res = synthesize_parameters(cb, segs, n_best=n_best, context=context, smoothing=smoothing,
                                    fps=float(cb.settings.get("fps", 25.0)))
        t["synth"] = time.perf_counter()
        from core.synthesis.render import render_frames

        dm = displaced_model(model, face, appearance=appearance, mouth_scale=mouth_scale,
                             match_opening=match_opening)
        bgs, poses = bd.for_frames(len(res))
        frames = render_frames(dm, res.params, n_shape=res.n_shape, pose=poses, background=bgs,
                               feather=feather)
        audio_rate = None
        if isinstance(sound, tuple):
            sound, audio_rate = np.asarray(sound[0], np.float32), int(sound[1])
        info = write_video(out_mp4, frames, res.fps, audio=sound, audio_rate=audio_rate,
                           n_frames=len(res), progress=rep.sub(0.2, 1.0).step
                           if progress or cancel else None, cancel=cancel)
        t["video"] = time.perf_counter()
    if csv_path is not None:
        write_trajectory_csv(csv_path, res)
    ms = lambda a, b: round((t[b] - t[a]) * 1e3, 1)
    d = dm.metadata["displaced"]
    return {"output": str(out_mp4), "source": source, "frames": info.n_frames, "fps": info.fps,
            "duration": round(res.duration, 3), "audio": info.has_audio,
            "phones": " ".join(s.phone for s in segs), "notes": inputs.notes + res.notes
            + list(face.settings.get("notes", [])),
            "face": face.name, "face_source": face.source, "backdrop": bd.kind,
            "appearance": appearance, "mouth_scale": bool(mouth_scale),
            "match_opening": bool(match_opening),
            "mouth_ratio": round(d["mouth_ratio"], 4),
            "carried_scale": round(d["carried_scale"], 4),
            "composited_into": f"face {face.name}'s "
                               f"{'video' if bd.kind == 'video' else 'picture'}",
            "settings": res.settings, "csv": None if csv_path is None else str(csv_path),
            "model": inputs.model_source,
            "ms": {"load": ms("start", "load"), "input": ms("load", "input"),
                   "synthesis": ms("input", "synth"), "render_and_encode": ms("synth", "video")}}
