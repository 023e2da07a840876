"""A talking-face video from speech audio alone (no transcript, no phones): ``workbench synth
PROJECT --audio FILE -o out.mp4 [--from acoustic|phones] [--grammar JSGF]``.

``route="acoustic"``: the project's acoustic predictor (:mod:`core.synthesis.acoustic`) maps
the sound to the talker's speech parameters frame by frame. ``route="phones"``: pocketsphinx
recognises the phones (:mod:`core.speech.phone_recognition`: free phone decoding, or the words
of a ``grammar`` then their forced alignment) and the existing synthesis
(:func:`core.synthesis.render.make_video` with those phones and ``method``) does the rest.
Measured on GRID s1's held-out sentences by ``bench/bench_audio_driven.py`` (README).
"""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

__all__ = ["make_audio_video", "ROUTES", "recognised_phones", "request_route_phones",
           "request_acoustic_result"]

ROUTES = ("acoustic", "phones")


def recognised_phones(audio, grammar=None):
    """The phone segments pocketsphinx hears in ``audio`` (a file): ``(segments, words)``."""
    from core.speech.phone_recognition import recognise

    rec = recognise(str(audio), grammar=grammar)
    return list(rec.phones), rec.words


def request_route_phones(request: dict):
    """``(segments, source, label)`` of an audio request without a transcript
    (:func:`core.synthesis.utterance.request_phones`): ``route`` ``phones`` recognises them
    (with ``grammar``); ``acoustic`` (the default) needs none (``source`` "acoustic
    predictor", :func:`request_acoustic_result` makes the parameters)."""
    audio, route = request["audio"], request.get("route") or "acoustic"
    if route not in ROUTES:
        raise ValueError(f"route must be one of {', '.join(ROUTES)}, got {route!r}")
    if route == "phones":
        segs, words = recognised_phones(audio, request.get("grammar"))
        return segs, ("pocketsphinx words of the grammar" if request.get("grammar") else
                      "pocketsphinx phone decoding"), words or Path(audio).name
    if request.get("acoustic") is None:
        raise ValueError(request.get("acoustic_why") or
                         "no acoustic predictor in the project: train one (Train acoustic "
                         "predictor, or workbench acoustic PROJECT), or choose 'phones "
                         "recognised'")
    return [], "acoustic predictor", Path(audio).name


def request_acoustic_result(request: dict, codebook, fps: float):
    """The :class:`core.synthesis.SynthResult` of ``request["audio"]`` by its ``"acoustic"``
    predictor (:func:`core.synthesis.acoustic.synthesize_acoustic`)."""
    from core.synthesis.acoustic import synthesize_acoustic

    return synthesize_acoustic(request["acoustic"], codebook, str(request["audio"]), fps=fps)


def make_audio_video(project_dir, out_mp4, audio, *, route: str = "acoustic", grammar=None,
                     method: str = "unit", selection: str = "search", n_best=None,
                     context=None, smoothing="gcv", csv_path=None, background=None,
                     backdrop=None, on_black: bool = False, feather: float = 3.0,
                     renderer: str = "mouth", progress=None, cancel=None) -> dict:
    """The video of ``audio`` by ``route`` (module docstring); the summary of
    :func:`core.synthesis.render.make_video`. ``renderer``: as there (the default replaces
    only the speech region in the talker's video, with recorded mouths)."""
    from core.media.progress import Reporter
    from core.synthesis.render import (RenderError, composite_video, make_video,
                                       open_background, write_trajectory_csv)

    if route not in ROUTES:
        raise RenderError(f"route must be one of {', '.join(ROUTES)}, got {route!r}")
    if not Path(audio).is_file():
        raise RenderError(f"{audio}: no such audio file")
    if route == "phones":
        from core.speech.alignment import Alignment
        from core.speech.alignment_files import write_alignment

        t0 = time.perf_counter()
        segs, words = recognised_phones(audio, grammar)
        with tempfile.TemporaryDirectory(prefix="recognised-") as tmp:
            lab = Path(tmp) / "recognised.TextGrid"
            write_alignment(lab, Alignment(tuple(segs), ()))
            summary = make_video(project_dir, out_mp4, phones=lab, audio=audio, n_best=n_best,
                                 context=context, smoothing=smoothing, csv_path=csv_path,
                                 background=background, backdrop=backdrop, on_black=on_black,
                                 feather=feather, method=method, selection=selection,
                                 renderer=renderer, progress=progress, cancel=cancel)
        summary["source"] = ("pocketsphinx words of the grammar" if grammar else
                             "pocketsphinx phone decoding")
        summary["words"] = words
        summary["ms"]["recognition"] = round((time.perf_counter() - t0) * 1e3, 1)
        return summary

    from core.synthesis.acoustic import project_acoustic, synthesize_acoustic
    from core.synthesis.sources import SourceError, synthesis_inputs

    rep, t = Reporter(progress, cancel), {"start": time.perf_counter()}
    try:
        inputs = synthesis_inputs(project_dir)
    except SourceError as exc:
        raise RenderError(str(exc)) from None
    cb, model = inputs.codebook, inputs.model
    pred, why = project_acoustic(project_dir, cb)
    if pred is None:
        raise RenderError(why)
    t["load"] = time.perf_counter()
    rep.step(0.0, "speech features")
    res = synthesize_acoustic(pred, cb, str(audio))
    t["synth"] = time.perf_counter()
    bg = None if background is None or on_black else open_background(background)
    info, res, used, how, extra_notes = composite_video(
        project_dir, inputs, model, res, out_mp4, str(audio), bg=bg, backdrop=backdrop,
        on_black=on_black, feather=feather, renderer=renderer, rep=rep, t=t,
        progress=progress, cancel=cancel)
    if csv_path is not None:
        write_trajectory_csv(csv_path, res)
    ms = lambda a, b: round((t[b] - t[a]) * 1e3, 1)
    where = (f"the talker's video ({used})" if used else "background " + str(background)
             if bg is not None else "black")
    return {"output": str(out_mp4), "source": "acoustic predictor", "frames": info.n_frames,
            "fps": info.fps, "duration": round(res.duration, 3), "audio": info.has_audio,
            "phones": "", "words": "", "notes": inputs.notes + res.notes + extra_notes,
            "renderer": how, "fallbacks": [],
            "settings": res.settings, "csv": None if csv_path is None else str(csv_path),
            "background": None if background is None else str(background), "backdrop": used,
            "composited_into": where, "model": inputs.model_source,
            "ms": {"input": 0.0, "load": ms("start", "load"), "synthesis": ms("load", "synth"),
                   "samples": ms("synth", "samples"), "render_and_encode": ms("samples", "video")}}
