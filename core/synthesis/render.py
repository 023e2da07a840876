"""Frames from a synthesised parameter trajectory, and their export (paper Section 4, last step).

Each frame applies the shape parameters ``p`` (Eq. 1) and the appearance parameters ``q``
(Eq. 2) to the face model and warps the appearance image onto the landmarks placed by a
``pose`` (:class:`core.shape.Similarity`, model frame -> image frame):
``model.render(pose, p, q)``.

Pose: by default the mean pose of the codebook's training frames (``SynthResult.pose``: where
the talker usually is in the frame); or one :class:`~core.shape.Similarity` / ``(a, b, tx, ty)``
for every frame; or a per-frame ``(n, 4)`` trajectory (e.g. a real head-motion track).

Background: the face may be composited into background video frames (the paper's suggestion,
e.g. the talker's own video with the mouth region replaced): a :class:`core.media.VideoReader`,
a video path, one ``(H, W, 3)`` uint8 image, or a sequence of images. A background shorter than
the utterance holds its last frame. Without a background the face is drawn on black in a
``size`` frame (default: the landmarks' extent over the utterance).
"""
from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Iterable, Iterator, Sequence

import numpy as np

from core.media.atomic import atomic_open
from core.media.progress import CancelFn, ProgressFn, Reporter
from core.shape.align import Similarity
from core.synthesis.composite import feather_alpha
from core.synthesis.sound_blend import blends_sound, with_recorded_sound

__all__ = ["RenderError", "pose_track", "render_frames", "render_video", "write_png_frames",
           "write_trajectory_csv", "background_frames", "utterance_phones", "make_video",
           "open_background"]


class RenderError(ValueError):
    """Parameters, poses or a background that cannot be rendered (message says which)."""


def pose_track(pose, n: int) -> np.ndarray:
    """``(n, 4)`` ``(a, b, tx, ty)`` per frame from a Similarity, a (4,) or an (n, 4) array."""
    if isinstance(pose, Similarity):
        pose = pose.params()
    P = np.asarray(pose, dtype=float)
    if P.shape == (4,):
        return np.repeat(P[None], n, axis=0)
    if P.ndim == 2 and P.shape[1] == 4 and len(P) >= n:
        return P[:n]
    raise RenderError(f"pose must be a Similarity, (4,) or ({n}, 4) (a, b, tx, ty); got {P.shape}")


def background_frames(background, n: int) -> Iterator[np.ndarray]:
    """``n`` background frames (uint8 RGB) from a VideoReader, a path, an image or a sequence;
    the last one is held when the source is shorter."""
    from core.media.video import VideoReader

    if isinstance(background, (str, os.PathLike)):
        with VideoReader(background) as reader:
            yield from background_frames(reader, n)
        return
    if isinstance(background, np.ndarray) and background.ndim == 3:
        for _ in range(n):
            yield background
        return
    if isinstance(background, VideoReader):
        if len(background) == 0:
            raise RenderError("the background video has no frames")
        source: Iterable[np.ndarray] = background.iter_frames(0, min(n, len(background)))
    else:
        source = iter(background)
    last, i = None, 0
    for last in source:
        if i >= n:
            break
        yield np.asarray(last)
        i += 1
    if last is None:
        raise RenderError("the background has no frames")
    for _ in range(i, n):
        yield np.asarray(last)


def _extent(model, params: np.ndarray, n_shape: int, poses: np.ndarray) -> tuple[int, int]:
    """(H, W), even, covering the landmarks of every frame plus a margin of 3 px."""
    from core.synthesis.evaluation import landmark_track

    lm = landmark_track(model, params[:, :n_shape], poses)
    hi = np.nanmax(lm.reshape(-1, 2), axis=0) if lm.size else np.zeros(2)
    h, w = int(np.ceil(hi[1])) + 3, int(np.ceil(hi[0])) + 3
    return h + h % 2, w + w % 2


def render_frames(model, params: np.ndarray, *, n_shape: int | None = None, pose=None,
                  background=None, size: tuple[int, int] | None = None, feather: float = 0.0,
                  progress: ProgressFn | None = None, cancel: CancelFn | None = None,
                  renderer: str = "whole-face", region=None, samples=None
                  ) -> Iterator[np.ndarray]:
    """Yield one ``(H, W, 3)`` uint8 frame per row of ``params`` (n, K) raw ``(p, q)``.

    Each frame is ``model.render(pose_i, p_i, q_i, background_i)``; the shape and appearance
    instances (Eq. 1-2) are computed for 32 frames at once (one matrix product instead of 32),
    which the tests check gives model.render's frames to within one grey level.

    Parameters
    ----------
    model : :class:`core.model.FaceModel`. n_shape : ``k`` (default ``model.shape.n_modes``).
    pose : see :func:`pose_track`; required here (``render_video`` supplies the default).
    background : see :func:`background_frames`; sets the frame size.
    size : ``(H, W)`` without a background (default: the landmarks' extent).
    feather : with a background, the blend's soft edge in pixels
        (:func:`core.synthesis.composite.feather_alpha`; 0 pastes the face hard).
    renderer : ``"whole-face"`` (the face replaced), or with a background ``"mouth"`` /
        ``"mouth-model"``: only the speech ``region`` (:mod:`core.synthesis.mouth_region`;
        None: from the model alone) replaced, with the recorded ``samples``' detail
        (:mod:`core.synthesis.mouth_samples`; ``mouth`` only) (:mod:`core.synthesis.
        mouth_render`). Without a background every renderer draws the whole face.
    """
    params = np.asarray(params, dtype=float)
    k = model.shape.n_modes if n_shape is None else int(n_shape)
    if params.ndim != 2 or params.shape[1] != k + model.appearance.n_modes:
        raise RenderError(f"params must be (n, {k} + {model.appearance.n_modes}), got "
                          f"{params.shape}")
    if pose is None:
        raise RenderError("a pose is needed (the codebook's mean pose: SynthResult.pose)")
    n, rep = len(params), Reporter(progress, cancel)
    poses = pose_track(pose, n)
    bgs = background_frames(background, n) if background is not None else None
    if bgs is None and size is None:
        size = _extent(model, params, k, poses)
    if bgs is not None and renderer != "whole-face":
        from core.synthesis.mouth_region import region_for
        from core.synthesis.mouth_render import check_renderer, render_region_frames

        check_renderer(renderer)
        yield from render_region_frames(
            model, params, poses, bgs, region if region is not None else region_for(model),
            n_shape=k, samples=samples if renderer == "mouth" else None,
            feather=feather if feather > 0 else 3.0, progress=progress, cancel=cancel)
        return
    from core.model.face_model import _rgb
    from core.synthesis.evaluation import landmark_track

    pca, warp = model.appearance.pca, model.appearance.warp
    for c0 in range(0, n, _CHUNK):  # model.render, with Eq. 1-2 evaluated a chunk at a time
        c1 = min(c0 + _CHUNK, n)
        pts = landmark_track(model, params[c0:c1, :k], poses[c0:c1])
        app = pca.reconstruct(params[c0:c1, k:]).reshape(c1 - c0, -1, 3)
        for i in range(c0, c1):
            rep.step(i / max(n, 1), f"rendering frame {i + 1}/{n}")
            bg = next(bgs) if bgs is not None else None
            if bg is not None:
                shape = bg.shape[:2]
                bg = _rgb(bg).astype(np.float32) * np.float32(1 / 255)
            if bg is not None and feather > 0:
                face, mask = warp.from_base(app[i - c0], pts[i - c0], shape)
                a = feather_alpha(mask, feather)[..., None]
                img = bg + a * (face - bg)
            else:
                img, _ = warp.from_base(app[i - c0], pts[i - c0],
                                        shape if bg is not None else size, background=bg)
            yield (np.clip(img, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
    rep.step(1.0, "rendered")


#: frames whose shape and appearance instances are computed together by :func:`render_frames`.
_CHUNK = 32


def render_video(model, result, out_mp4, *, audio=None, pose=None, background=None,
                 size: tuple[int, int] | None = None, crf: int = 18, feather: float = 0.0,
                 progress: ProgressFn | None = None, cancel: CancelFn | None = None,
                 renderer: str = "whole-face", region=None, samples=None):
    """Render a :class:`core.synthesis.SynthResult` to an H.264 mp4, with audio if given.

    Parameters
    ----------
    audio : a wav (or any audio/video file) path, ``(samples, rate)``, or None (silent).
    pose : default ``result.pose`` (the codebook's mean training pose); see :func:`pose_track`.
    background, size, feather, renderer, region, samples : see :func:`render_frames`.

    Returns the written file's :class:`core.media.VideoInfo`.
    """
    from core.media.video import write_video

    audio_rate = None
    if isinstance(audio, tuple):
        audio, audio_rate = np.asarray(audio[0], np.float32), int(audio[1])
    frames = render_frames(model, result.params, n_shape=result.n_shape,
                           pose=result.pose if pose is None else pose, background=background,
                           size=size, feather=feather, renderer=renderer, region=region,
                           samples=samples)
    return write_video(out_mp4, frames, result.fps, audio=audio, audio_rate=audio_rate, crf=crf,
                       n_frames=len(result), progress=progress, cancel=cancel)


def write_png_frames(frames: Iterable[np.ndarray], folder, *, pattern: str = "frame_{:05d}.png",
                     progress: ProgressFn | None = None, cancel: CancelFn | None = None,
                     n_frames: int | None = None) -> list[Path]:
    """Write each frame as ``folder/pattern.format(i)`` (PNG, lossless); returns the paths."""
    from PIL import Image

    out, rep, paths = Path(folder), Reporter(progress, cancel), []
    out.mkdir(parents=True, exist_ok=True)
    for i, frame in enumerate(frames):
        rep.step(i / n_frames if n_frames else 0.0, f"frame {i}")
        path = out / pattern.format(i)
        Image.fromarray(np.asarray(frame, np.uint8)).save(path, format="PNG")
        paths.append(path)
    rep.step(1.0, "done")
    return paths


def write_trajectory_csv(path, result, *, unsmoothed: bool = False,
                         names: Sequence[str] | None = None) -> None:
    """The trajectory as CSV: ``frame, time, p1..pk, q1..ql`` (raw parameters), one row a frame;
    ``unsmoothed`` writes the concatenation before smoothing instead."""
    vals = result.unsmoothed if unsmoothed else result.params
    k = result.n_shape
    header = list(names) if names is not None else \
        [f"p{i + 1}" for i in range(k)] + [f"q{i + 1}" for i in range(vals.shape[1] - k)]
    if len(header) != vals.shape[1]:
        raise RenderError(f"{len(header)} names for {vals.shape[1]} parameters")
    with atomic_open(path, "w") as fh:
        w = csv.writer(fh)
        w.writerow(["frame", "time"] + header)
        for i, (t, row) in enumerate(zip(result.times, vals)):
            w.writerow([i, f"{t:.6f}"] + [f"{v:.9g}" for v in row])


def utterance_phones(*, text: str | None = None, phones=None, audio=None,
                     transcript: str | None = None, workdir=None):
    """The target phones and the soundtrack of one of the paper's three inputs.

    ``text``: Festival speaks it into ``workdir/speech.wav`` (phones, durations and the wav);
    ``phones``: an alignment file (HTK ``.lab``, TextGrid, CSV, ``.segs``), with ``audio`` as
    the soundtrack if given; ``audio`` + ``transcript``: pocketsphinx forced alignment, the
    audio used as it is. Returns ``(segments, audio path or None, source name)``.
    """
    if sum(x is not None for x in (text, phones, transcript)) != 1:
        raise RenderError("give exactly one of text, phones, or audio with a transcript")
    if text is not None:
        from core.speech.festival import synthesize

        if audio is not None:
            raise RenderError("audio goes with a transcript or a phone file, not with text")
        wav = Path(workdir) / "speech.wav"
        return list(synthesize(text, wav)), wav, "festival"
    if phones is not None:
        from core.speech.alignment_files import read_alignment

        return list(read_alignment(phones).phones), audio, "phone file"
    if audio is None:
        raise RenderError("a transcript needs the audio it transcribes")
    from core.speech.forced_align import align

    return list(align(audio, transcript).phones), audio, "forced alignment"


def open_background(path):
    """A background for :func:`render_frames` from a file: an image (``.png``, ``.jpg``, ...)
    as one (H, W, 3) uint8 frame, else a video (checked readable here, read when rendering).
    :class:`RenderError` naming the file if it is neither."""
    from core.media.video import VideoError, probe
    from core.shape.dataset import IMAGE_EXTENSIONS, DatasetError, read_image

    p = Path(path)
    if not p.is_file():
        raise RenderError(f"{p}: background file not found")
    if p.suffix.lower() in IMAGE_EXTENSIONS:
        try:
            return read_image(p)
        except DatasetError as exc:
            raise RenderError(f"{p}: cannot read the background image ({exc})") from None
    try:
        if probe(p).n_frames < 1:
            raise RenderError(f"{p}: the background video has no frames")
    except VideoError as exc:
        raise RenderError(f"{p}: not a readable image or video ({exc})") from None
    return str(p)


def composite_video(project, inputs, model, res, out_mp4, sound, *, bg=None, scene=None,
                    backdrop: str | None = None, on_black: bool = False, feather: float = 3.0,
                    renderer: str = "mouth", rep: Reporter, t: dict, progress=None, cancel=None):
    """Where :func:`make_video`'s face goes (its docstring), drawn by ``renderer`` and encoded
    with ``sound``: the synthesis result ``res`` into a new face's ``scene``, the talker's own
    video (the backdrop's non-speech part, recorded mouth samples), ``bg`` or black. Used by
    every route from parameters to video (:func:`make_video`, the acoustic route of
    :mod:`core.synthesis.audio_driven`). Sets ``t["samples"]`` and ``t["video"]``; returns
    ``(video info, res with the backdrop's own motion, backdrop used, renderer used, notes)``."""
    import dataclasses
    import time

    from core.synthesis.composite import talker_backdrop
    from core.synthesis.mouth_render import check_renderer, region_inputs

    check_renderer(renderer)
    pose, used, blend, how, region, samples = None, None, 0.0, "whole-face", None, None
    notes: list = []
    if scene is not None:
        bg, pose = scene.for_frames(len(res))
        blend = feather
        how = "mouth-model" if renderer == "mouth" else renderer
        region = region_inputs(how, model, inputs.codebook, res.params)[0]
    elif bg is None and not on_black and (inputs.talker or backdrop) and inputs.is_store:
        rep.step(0.15, "reading the talker's video")
        try:
            bd = talker_backdrop(project, inputs.codebook, len(res), sentence=backdrop)
        except ValueError as exc:
            raise RenderError(str(exc)) from None
        bg, pose = bd.for_frames(len(res))
        used, blend = bd.sentence, feather
        res = dataclasses.replace(res, params=bd.own_motion(inputs.codebook, res.params))
        how = renderer
        if renderer != "whole-face":
            rep.step(0.18, "recorded mouth samples")
            region, samples, notes = region_inputs(renderer, model, inputs.codebook,
                                                   res.params, directory=project)
    elif bg is not None:
        blend = feather
    t["samples"] = time.perf_counter()
    info = render_video(model, res, out_mp4, audio=sound, size=inputs.size, background=bg,
                        pose=pose, feather=blend, renderer=how, region=region, samples=samples,
                        progress=rep.sub(0.2, 1.0).step if progress or cancel else None,
                        cancel=cancel)
    t["video"] = time.perf_counter()
    return info, res, used, how, notes


def make_video(project_dir, out_mp4, *, text: str | None = None, phones=None, audio=None,
               transcript: str | None = None, n_best: int | None = None,
               context: int | None = None,
               smoothing="gcv", csv_path=None, background=None, backdrop: str | None = None,
               on_black: bool = False, feather: float = 3.0, render_as=None,
               method: str = "unit", selection: str = "search", renderer: str = "mouth",
               sound_blend: bool = True,
               progress: ProgressFn | None = None, cancel: CancelFn | None = None) -> dict:
    """End to end: input (see :func:`utterance_phones`) -> synthesis -> mp4 with its audio.

    ``method`` / ``selection``: :func:`core.synthesis.methods.synthesize` (unit selection by
    the sentence-level search or the paper's Eq. 5, or the project's learned predictor).
    ``renderer``: into the talker's video or a new face's picture, ``mouth`` (default) replaces
    only the speech region, with the talker's recorded mouth samples (a new face: its model's
    pixels), ``mouth-model`` the region with the model's pixels, ``whole-face`` the whole face
    as before (:mod:`core.synthesis.mouth_render`); on black or into a ``background`` file,
    always the whole face. ``sound_blend``: the search's face for a recording (``audio`` with its
    transcript or phones) is blended with what the project's acoustic predictor hears in it
    (:mod:`core.synthesis.sound_blend`); False: the phones alone.

    ``project_dir`` holds ``codebook.npz`` and its model (:func:`core.synthesis.sources.
    synthesis_inputs`: a sample folder's ``model.npz``, or the stored model a talker's codebook
    was built on). Where the face goes:

    * a talker of a project store (default): composited into the talker's own video
      (:mod:`core.synthesis.composite`): the recorded sentence ``backdrop`` (a media name;
      default the shortest training sentence long enough), the face at each frame's tracked
      head pose, blended with a ``feather`` px soft edge;
    * ``background`` (an image or video file, :func:`open_background`): composited into it at
      the codebook's mean pose, a shorter video holding its last frame;
    * ``on_black`` (or a sample project without either): the face patch on black in the
      project's frame size, as in the paper's viewing tests;
    * ``render_as(model) -> (model, scene)``: another face speaks (:mod:`core.faces`): the
      talker's model is replaced by the returned one (same parameters) and the frames go into
      ``scene.for_frames(n) -> (frames, poses)`` with the ``feather``.

    Returns a summary (frames, notes, timings, the backdrop used...).
    """
    import tempfile
    import time

    from core.synthesis.methods import project_predictor, synthesize
    from core.synthesis.sources import SourceError, synthesis_inputs

    project, rep = Path(project_dir), Reporter(progress, cancel)
    t = {"start": time.perf_counter()}
    try:
        inputs = synthesis_inputs(project)
    except SourceError as exc:
        raise RenderError(str(exc)) from None
    t["load"] = time.perf_counter()
    cb, model = inputs.codebook, inputs.model
    scene = None
    if render_as is not None:
        model, scene = render_as(model)
    bg = None if background is None or on_black else open_background(background)
    with tempfile.TemporaryDirectory(prefix="synth-") as tmp:
        rep.step(0.0, "phones and durations")
        segs, sound, source = utterance_phones(text=text, phones=phones, audio=audio,
                                               transcript=transcript, workdir=tmp)
        t["input"] = time.perf_counter()
        predictor, why = project_predictor(project, cb) if method == "learned" else (None, None)
        if method == "learned" and predictor is None and why:
            raise RenderError(why)
        res = synthesize(cb, segs, method=method, selection=selection, n_best=n_best,
                         context=context, smoothing=smoothing,
                         fps=float(cb.settings.get("fps", 25.0)), predictor=predictor)
        sound_note = None
        if sound_blend and blends_sound(sound, source, method, selection):
            from core.synthesis.acoustic import project_acoustic     # read only when it blends

            acoustic, why = project_acoustic(project, cb)
            res, sound_note = with_recorded_sound(res, cb, acoustic, sound, source,
                                                  method=method, selection=selection,
                                                  acoustic_why=why)
        t["synth"] = time.perf_counter()
        info, res, used, how, extra_notes = composite_video(
            project, inputs, model, res, out_mp4, sound, bg=bg, scene=scene, backdrop=backdrop,
            on_black=on_black, feather=feather, renderer=renderer, rep=rep, t=t,
            progress=progress, cancel=cancel)
    if csv_path is not None:
        write_trajectory_csv(csv_path, res)
    ms = lambda a, b: round((t[b] - t[a]) * 1e3, 1)
    where = (f"the talker's video ({used})" if used else "background " + str(background)
             if bg is not None else "black")
    return {"output": str(out_mp4), "source": source, "frames": info.n_frames, "fps": info.fps,
            "duration": round(res.duration, 3), "audio": info.has_audio,
            "phones": " ".join(s.phone for s in segs),
            "notes": inputs.notes + res.notes + extra_notes + ([sound_note] if sound_note else []),
            "renderer": how,
            "fallbacks": [{"target": c.target, "used": c.used} for c in res.choices
                          if c.used != c.target],
            "settings": res.settings, "csv": None if csv_path is None else str(csv_path),
            "background": None if background is None else str(background),
            "backdrop": used, "composited_into": where, "model": inputs.model_source,
            "ms": {"input": ms("load", "input"), "load": ms("start", "load"),
                   "synthesis": ms("input", "synth"), "samples": ms("synth", "samples"),
                   "render_and_encode": ms("samples", "video")}}
