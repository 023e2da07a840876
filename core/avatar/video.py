"""End to end for the avatar: a project's codebook and model, an utterance (text, phones,
audio + transcript, or a held-out sentence) -> parameters (Section 4) -> the avatar's frames
along a pose path -> an mp4 with the utterance's audio.

Qt-free, for ``workbench avatar`` and the Avatar view's background jobs.
"""
from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.media.progress import CancelFn, ProgressFn, Reporter

__all__ = ["AvatarUtterance", "avatar_utterance", "tracked_utterance", "make_avatar_video",
           "write_stills"]


@dataclass(eq=False)
class AvatarUtterance:
    """``params`` (n, K) raw (p, q); ``times`` (n,) s; ``fps``; ``audio`` path or None;
    ``model`` the face model; ``label`` what was said; ``source`` how the phones came."""

    params: np.ndarray
    times: np.ndarray
    fps: float
    audio: Path | None
    model: object
    label: str
    source: str
    workdir: Path


def avatar_utterance(project_dir, *, text: str | None = None, phones=None, audio=None,
                     transcript: str | None = None, sentence: str | None = None,
                     n_best: int = 3, context: int = 1, smoothing="gcv", workdir=None,
                     lts: bool = False,
                     progress: ProgressFn | None = None, cancel: CancelFn | None = None
                     ) -> AvatarUtterance:
    """Synthesise the parameters of one utterance of ``project_dir``'s talker.

    Exactly one of ``text`` (Festival), ``phones`` (an alignment file, ``audio`` its
    soundtrack), ``transcript`` (with ``audio``: forced alignment) or ``sentence`` (a held-out
    sentence of the codebook, its own phones; silent) is given. Words of ``text`` outside
    CMUdict are refused unless ``lts`` (Festival would only guess them by letter-to-sound
    rules), as in the Synthesis view.
    """
    from core.synthesis.render import RenderError
    from core.synthesis.sources import SourceError, synthesis_inputs
    from core.synthesis.unit_selection import SynthError, synthesize_parameters
    from core.synthesis.utterance import request_phones

    rep = Reporter(progress, cancel)
    try:
        inputs = synthesis_inputs(project_dir)
    except SourceError as exc:
        raise RenderError(str(exc)) from None
    cb = inputs.codebook
    workdir = Path(workdir or tempfile.mkdtemp(prefix="tfw-avatar-"))
    workdir.mkdir(parents=True, exist_ok=True)
    rep.step(0.05, "phones and durations")
    if sentence is not None:
        if any(v is not None for v in (text, phones, transcript)):
            raise RenderError("a held-out sentence goes alone (no text, phones or transcript)")
        request = {"mode": "heldout", "sentence": sentence}
    elif text is not None:
        request = {"mode": "text", "text": text, "lts": lts}
    elif phones is not None:
        request = {"mode": "phones", "phones": phones, "audio": audio}
    elif transcript is not None:
        request = {"mode": "audio", "audio": audio, "transcript": transcript}
    else:
        raise RenderError("give text, a phone file, audio with its transcript, or a held-out "
                          "sentence")
    segs, sound, source, label, held = request_phones(request, cb, workdir)
    if held is not None and audio is not None:
        sound = Path(audio)                    # a held-out sentence with the sound given
    exclude = (held,) if held else ()
    rep.step(0.5, "unit selection")
    fps = float(cb.settings.get("fps", 25.0))
    res = synthesize_parameters(cb, segs, n_best=n_best, context=context, smoothing=smoothing,
                                fps=fps, exclude_sentences=exclude)
    if len(res) == 0:
        raise SynthError("the utterance is shorter than one frame")
    rep.step(1.0, f"{len(res)} frames")
    return AvatarUtterance(np.asarray(res.params, float), np.asarray(res.times, float), fps,
                           Path(sound) if sound else None, inputs.model, label, source, workdir)


def tracked_utterance(project_dir, media: str, *, model=None, first: int | None = None,
                      last: int | None = None, workdir=None,
                      progress: ProgressFn | None = None, cancel: CancelFn | None = None
                      ) -> AvatarUtterance:
    """A recorded (tracked or annotated) original as avatar parameters: each frame of
    ``media`` with landmarks (the tracker's, else the user's), between ``first`` and ``last``
    (frame numbers, inclusive), projected on ``model`` (default the store's latest):
    ``p`` from its landmarks (Eq. 1), ``q`` from its pixels under them (Eq. 2). The media's
    soundtrack comes along when the frames are contiguous."""
    from core.media.video import VideoError, VideoReader, read_audio, write_wav
    from core.store import Project

    rep = Reporter(progress, cancel)
    workdir = Path(workdir or tempfile.mkdtemp(prefix="tfw-avatar-"))
    workdir.mkdir(parents=True, exist_ok=True)
    with Project.open(project_dir) as p:
        m = p.get_media(media)
        if model is None:
            rows = p.models()
            if not rows:
                raise ValueError(f"{project_dir}: no trained model (workbench train)")
            model = p.load_model(rows[-1])
        frames = points = None
        for kind in ("predicted", "user"):
            f, pts = p.landmarks_array(m.id, kind)
            keep = (f >= (first or 0)) & (f <= (last if last is not None else f.max(initial=0)))
            if keep.any():
                frames, points, source = f[keep], pts[keep], kind
                break
    if frames is None:
        raise ValueError(f"{media}: no tracked or annotated frames to show (workbench track)")
    if points.shape[1] != model.n_points:
        raise ValueError(f"{media}: landmarks of {points.shape[1]} points, the model has "
                         f"{model.n_points}")
    k = model.shape.n_modes
    params = np.zeros((len(frames), k + model.appearance.n_modes))
    want = {int(f): i for i, f in enumerate(frames)}
    with VideoReader(m.path) as reader:
        fps = float(reader.info.fps or 25.0)
        for j, img in enumerate(reader.iter_frames(0, int(frames.max()) + 1)):
            if j in want:
                i = want[j]
                rep.step(i / len(frames), f"projecting frame {j}")
                _, pp, qq = model.project(img, points[i])
                params[i, :k], params[i, k:] = pp, qq
    audio = None
    if len(frames) > 1 and np.all(np.diff(frames) == 1):
        try:
            samples, rate = read_audio(m.path)
            s0, s1 = int(frames[0] / fps * rate), int((frames[-1] + 1) / fps * rate)
            audio = workdir / f"{media}.wav"
            write_wav(audio, samples[s0:s1], rate)
        except VideoError:
            audio = None
    rep.step(1.0, f"{len(frames)} frames")
    label = f"{media} frames {int(frames[0])}-{int(frames[-1])} ({source} landmarks)"
    return AvatarUtterance(params, (frames - frames[0]) / fps, fps, audio, model, label,
                           "tracked original" if source == "predicted" else "annotated frames",
                           workdir)


def write_stills(avatar, params_row, path, *, yaws=(-30.0, 0.0, 30.0), pitch: float = 0.0,
                 **draw) -> None:
    """One frame of the avatar at each yaw, side by side, as a PNG."""
    from PIL import Image

    tiles = [avatar.frame(params_row, (float(y), float(pitch), 0.0), **draw) for y in yaws]
    Image.fromarray(np.concatenate(tiles, axis=1)).save(path, format="PNG")


def make_avatar_video(project_dir, out, *, size=(512, 512), kind: str = "perspective",
                      fov: float = 20.0, yaw: str = "", pitch: str = "", roll: str = "",
                      lighting: float = 0.0, wireframe: bool = False, points: bool = False,
                      correspondence=None, length: float = 64.0, crf: int = 18,
                      yaws=(-30.0, 0.0, 30.0), frame: int | None = None, pose_track=None,
                      progress: ProgressFn | None = None, cancel: CancelFn | None = None,
                      **utterance) -> dict:
    """An utterance (:func:`avatar_utterance` keywords, or ``media`` with ``first``/``last``:
    :func:`tracked_utterance`) on the avatar: an mp4 along the pose path (``yaw`` etc.:
    ``"seconds:degrees,..."``, :func:`core.avatar.animation.pose_path`) when ``out`` ends in
    ``.mp4`` (``pose_track``: a CSV of key poses instead, :func:`read_pose_track`); a PNG of
    one frame (``frame``, default the middle one) at each of ``yaws`` when it ends in
    ``.png``. Returns a summary."""
    from core.avatar.animation import Avatar, pose_path, read_pose_track, render_avatar_video
    from core.avatar.correspondence import load_correspondence

    rep = Reporter(progress, cancel)
    out = Path(out)
    t0 = time.perf_counter()
    media, first, last = (utterance.pop(k, None) for k in ("media", "first", "last"))
    if media is not None:
        utt = tracked_utterance(project_dir, media, first=first, last=last,
                                progress=rep.sub(0.0, 0.15).step, cancel=cancel)
    else:
        utt = avatar_utterance(project_dir, progress=rep.sub(0.0, 0.15).step, cancel=cancel,
                               **utterance)
    poses = (read_pose_track(pose_track, utt.times) if pose_track is not None else
             pose_path(utt.times, yaw=yaw, pitch=pitch, roll=roll))
    corr = None if correspondence is None else load_correspondence(correspondence)
    t1 = time.perf_counter()
    av = Avatar(utt.model, correspondence=corr, size=size, kind=kind, fov=fov, length=length)
    n = len(utt.params)
    try:
        draw = {"lighting": lighting, "wireframe": wireframe,
                "points": av.mesh.constrained if points else None}
        if out.suffix.lower() == ".png":
            i = n // 2 if frame is None else int(frame)
            if not 0 <= i < n:
                raise ValueError(f"--frame {i}: the utterance has frames 0..{n - 1}")
            write_stills(av, utt.params[i], out, yaws=yaws, pitch=float(poses[i, 1]), **draw)
            frames, has_audio = 1, False
        else:
            info = render_avatar_video(av, utt.params, utt.fps, out, poses=poses,
                                       audio=utt.audio, crf=crf,
                                       progress=rep.sub(0.15, 1.0).step, cancel=cancel, **draw)
            frames, has_audio = int(info.n_frames), bool(info.has_audio)
        renderer = av.renderer.name
        pitch_fit, resid = av.mesh.pitch, av.mesh.residual
    finally:
        av.release()
    t2 = time.perf_counter()
    return {"output": str(out), "frames": frames, "fps": utt.fps,
            "size": [int(size[0]), int(size[1])], "camera": kind, "audio": has_audio,
            "label": utt.label, "source": utt.source,
            "yaw_range": [float(poses[:, 0].min()), float(poses[:, 0].max())],
            "mesh_pitch_deg": round(pitch_fit, 2), "similarity_residual_px": round(resid, 2),
            "renderer": renderer,
            "ms": {"synthesis": round((t1 - t0) * 1e3, 1),
                   "render_and_encode": round((t2 - t1) * 1e3, 1),
                   "per_frame": round((t2 - t1) * 1e3 / max(frames, 1), 2)}}
