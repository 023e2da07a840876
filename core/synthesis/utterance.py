"""Utterances for the synthesis view and command line: input -> phones -> parameters -> frames.

:func:`compute_utterance` turns a request (text, a phone file, audio + transcript, or a held-out
sentence of the codebook) into an :class:`Utterance`: the phone segments, the
:func:`core.synthesis.synthesize_parameters` result, the rendered frames, the audio, and for a
held-out sentence its original trajectory and frames. Qt-free, so views run it in a background
job and tests call it directly.
"""
from __future__ import annotations

import dataclasses
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["Utterance", "compute_utterance", "request_phones", "reweight_codebook"]


@dataclass(eq=False)
class Utterance:
    """A synthesised utterance, ready to preview.

    Attributes
    ----------
    result : core.synthesis.SynthResult. frames : (n, H, W, 3) uint8, one per result frame.
    audio : the soundtrack (wav or any audio file) or None. source : how the phones were
    obtained ("festival", "phone file", "forced alignment", "held-out"). label : the text,
    file or sentence. sentence : the held-out sentence id or None. original : (n, K) the
    held-out sentence's own raw parameters at ``result.times`` (None otherwise).
    original_frames : (m, H, W, 3) its video frames; original_index : (n,) the original
    frame shown with each synthesised frame. gamma : the gamma used. workdir : its files.
    backdrop : the recorded sentence the face was composited into (None: on black).
    """

    result: object
    frames: np.ndarray
    audio: Path | None
    source: str
    label: str
    sentence: str | None = None
    original: np.ndarray | None = None
    original_frames: np.ndarray | None = None
    original_index: np.ndarray | None = None
    gamma: float = 0.0
    workdir: Path | None = None
    codebook: object = None
    backdrop: str | None = None


def reweight_codebook(codebook, gamma: float):
    """The codebook with ``S' = S ** (gamma / codebook.gamma)`` (= ``exp(-gamma D)``, Eq. 4),
    sharing every other array; ``codebook`` itself when gamma is its own."""
    gamma = float(gamma)
    if not gamma > 0:
        raise ValueError(f"gamma must be > 0, got {gamma}")
    if gamma == float(codebook.gamma):
        return codebook
    S = np.power(np.asarray(codebook.S, float), gamma / float(codebook.gamma))
    return dataclasses.replace(codebook, S=S, gamma=gamma)


def _check_words(text: str) -> None:
    from core.speech.sentences import load_cmudict, words_of

    table = load_cmudict()
    unknown = list(dict.fromkeys(w for w in words_of(text) if w not in table))
    if unknown:
        listed = ", ".join(repr(w) for w in unknown)
        raise ValueError(f"unknown word{'s' if len(unknown) > 1 else ''} {listed}: not in the "
                         "CMU pronouncing dictionary (Festival would only guess by "
                         "letter-to-sound rules). Rephrase, spell numbers out, or tick "
                         "'Allow words outside CMUdict'.")


def request_phones(request: dict, codebook, workdir) -> tuple:
    """``(segments, soundtrack or None, source, label, held-out sentence or None)`` of a
    request (:func:`compute_utterance`'s): Festival, a phone file, forced alignment, or a
    held-out sentence's own phones (its ``video``'s sound, when given, into ``workdir``).
    ``ValueError`` says what is missing."""
    from core.synthesis.render import utterance_phones

    mode, sid = request.get("mode"), None
    if mode == "text":
        text = (request.get("text") or "").strip()
        if not text:
            raise ValueError("type a sentence to synthesise")
        if not request.get("lts"):
            _check_words(text)
        segs, audio, source = utterance_phones(text=text, workdir=workdir)
        label = text
    elif mode == "phones":
        phones = request.get("phones")
        if not phones:
            raise ValueError("choose a phone file (HTK .lab, TextGrid, CSV or .segs)")
        if not Path(phones).is_file():
            raise ValueError(f"{phones}: no such phone file")
        audio = request.get("audio")
        if audio and not Path(audio).is_file():
            raise ValueError(f"{audio}: no such audio file")
        segs, audio, source = utterance_phones(phones=phones, audio=audio or None)
        label = Path(phones).name
    elif mode == "audio":
        audio, transcript = request.get("audio"), (request.get("transcript") or "").strip()
        if not audio:
            raise ValueError("choose the audio (its transcript is optional)")
        if not Path(audio).is_file():
            raise ValueError(f"{audio}: no such audio file")
        if transcript:
            segs, audio, source = utterance_phones(audio=audio, transcript=transcript,
                                                   workdir=workdir)
            label = transcript
        else:   # no words: core.synthesis.audio_driven's routes
            from core.synthesis.audio_driven import request_route_phones

            segs, source, label = request_route_phones(request)
    elif mode == "heldout":
        from core.media.video import VideoError, read_audio, write_wav

        sid, video = request.get("sentence"), request.get("video")
        if not sid or sid not in codebook.alignments:
            raise ValueError(f"no held-out sentence {sid!r} in the codebook")
        segs, audio, source, label = list(codebook.alignments[sid].phones), None, "held-out", sid
        if video:
            try:
                samples, rate = read_audio(video)
                audio = workdir / f"{sid}.wav"
                write_wav(audio, samples, rate)
            except VideoError:  # a silent video: no soundtrack
                audio = None
    else:
        raise ValueError(f"unknown input mode {mode!r}")
    return segs, (Path(audio) if audio else None), source, label, sid


def compute_utterance(request: dict, codebook, model, *, n_best: int | None = None,
                      context: int | None = None,
                      smoothing="gcv", gamma: float | None = None, fps: float | None = None,
                      size=None, workdir=None, composite: dict | None = None, progress=None,
                      cancel=None, method: str = "unit", selection: str = "search",
                      predictor=None, sound_blend: bool = False, acoustic=None,
                      acoustic_why: str | None = None) -> Utterance:
    """Input -> phones -> parameters (Section 4) -> frames, off the GUI thread (no Qt).

    ``request``: ``{"mode": "text", "text", "lts"}``, ``{"mode": "phones", "phones", "audio"}``,
    ``{"mode": "audio", "audio", "transcript"}`` (no transcript: ``"route"`` ``acoustic`` with
    the ``"acoustic"`` predictor, or ``phones``: :mod:`core.synthesis.audio_driven`) or ``{"mode": "heldout", "sentence", "video"}``.
    ``codebook`` the loaded codebook (``gamma`` re-weights it, :func:`reweight_codebook`);
    ``size`` (H, W) of the frames (None: the landmarks' extent); files go to ``workdir``.
    ``composite``: ``{"directory": project store, "feather": px}`` puts the face into the
    talker's own video (:func:`core.synthesis.composite.talker_backdrop`: a held-out
    sentence's own recording, else a training sentence long enough), at each backdrop frame's
    head pose, with that frame's own non-speech part (head pose, blinks, lighting); None
    renders the face on black. ``composite["renderer"]``: ``mouth`` (default: only the speech
    region, with the talker's recorded mouth samples), ``mouth-model`` or ``whole-face``
    (:mod:`core.synthesis.mouth_render`). ``method``, ``selection``, ``predictor``:
    :func:`core.synthesis.methods.synthesize`. ``sound_blend``: a recording's search result is
    blended with what the ``acoustic`` predictor hears in it (``acoustic_why``: why there is
    none; :func:`core.synthesis.sound_blend.with_recorded_sound`).
    """
    from core.media.progress import Reporter
    from core.synthesis.render import render_frames
    import dataclasses as _dc

    from core.synthesis.methods import synthesize
    from core.synthesis.unit_selection import SynthError

    rep = Reporter(progress, cancel)
    workdir = Path(workdir or tempfile.mkdtemp(prefix="tfw-utt-"))
    workdir.mkdir(parents=True, exist_ok=True)
    fps = float(fps or codebook.settings.get("fps", 25.0))
    rep.step(0.0, "phones and durations")
    segs, audio, source, label, sid = request_phones(request, codebook, workdir)
    video = request.get("video") if sid else None
    rep.step(0.12, "unit selection")
    cb = codebook if gamma is None else reweight_codebook(codebook, gamma)
    if source == "acoustic predictor":      # audio alone, no phones
        from core.synthesis.audio_driven import request_acoustic_result

        res = request_acoustic_result(request, cb, fps)
    else:
        res = synthesize(cb, segs, method=method, selection=selection, n_best=n_best,
                         context=context, smoothing=smoothing, fps=fps,
                         exclude_sentences=(sid,) if sid else (), predictor=predictor)
        if sound_blend:
            from core.synthesis.sound_blend import with_recorded_sound

            res, note = with_recorded_sound(res, cb, acoustic, audio, source, method=method,
                                            selection=selection, acoustic_why=acoustic_why)
            if note:
                res = dataclasses.replace(res, notes=list(res.notes) + [note])
    if len(res) == 0:
        raise SynthError("the utterance is shorter than one frame")
    end = 0.9 if video else 0.97
    pose, bgs, feather, backdrop, bd = res.pose, None, 0.0, None, None
    if composite:
        from core.synthesis.composite import talker_backdrop

        rep.step(0.13, "reading the talker's video")
        bd = talker_backdrop(composite["directory"], codebook, len(res),
                             sentence=sid if sid in codebook.poses else None)
        bgs, pose = bd.for_frames(len(res))
        feather, backdrop = float(composite.get("feather", 3.0)), bd.sentence
        res = _dc.replace(res, params=bd.own_motion(codebook, res.params),   # both curves
                          unsmoothed=bd.own_motion(codebook, res.unsmoothed))  # of Fig. 3
    renderer, region, samples = "whole-face", None, None
    if composite:
        from core.synthesis.mouth_render import DEFAULT_RENDERER, region_inputs

        renderer = composite.get("renderer") or DEFAULT_RENDERER
        rep.step(0.14, "recorded mouth samples")
        region, samples, notes = region_inputs(renderer, model, codebook, res.params,
                                               directory=composite["directory"],
                                               exclude=(sid,) if sid else ())
        if notes:
            res = _dc.replace(res, notes=list(res.notes) + notes)
    frames = np.stack(list(render_frames(model, res.params, n_shape=res.n_shape, pose=pose,
                                         size=size, background=bgs, feather=feather,
                                         renderer=renderer, region=region, samples=samples,
                                         progress=rep.sub(0.15, end).step, cancel=cancel)))
    utt = Utterance(res, frames, Path(audio) if audio else None, source, label, sid,
                    gamma=float(cb.gamma), workdir=workdir, codebook=codebook,
                    backdrop=backdrop)
    if sid:
        utt.original = np.asarray(codebook.trajectories[sid](res.times))
        if video:
            from core.media.video import VideoReader

            sub = rep.sub(end, 1.0)
            with VideoReader(video) as reader:
                vfps = reader.info.fps or fps
                idx = np.clip(np.round(res.times * vfps).astype(int), 0, len(reader) - 1)
                stop = int(idx.max()) + 1
                if bd is not None and bd.sentence == sid and len(bd.frames) >= stop:
                    got = bd.frames[:stop]          # the backdrop is this video, already read
                else:
                    got = []
                    for i, fr in enumerate(reader.iter_frames(0, stop)):
                        sub.step(i / stop, f"original frame {i + 1}/{stop}")
                        got.append(fr)
            utt.original_frames, utt.original_index = np.stack(got), idx
    rep.step(1.0, f"{len(res)} frames")
    return utt
