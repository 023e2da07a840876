"""The phones' synthesis together with what the recording's own sound says.

When an utterance comes with the talker's recorded speech (audio with its transcript, a phone
file with its audio, a held-out sentence), the sentence-level search knows the phones and their
timing but not how this utterance was said: how wide a stressed word opened, or the breath the
talker took before speaking (GRID s1 opens the mouth some 0.2-0.8 s before a sentence, at a
different moment each time; a third of the search's squared opening error on the held-out
sentences is in that leading silence). The acoustic predictor
(:mod:`core.synthesis.acoustic`) hears both. Per frame ``t``::

    z(t) = (1 - w(t)) z_search(t) + w(t) z_sound(t)
    w(t) = G_1.5 * (w_speech inside a phone, w_silence in silence)

``z`` are the speech coordinates (:mod:`core.synthesis.speech_space`, unit variance each),
``G_1.5`` a Gaussian of :data:`SPREAD` frames over time, so the weight changes smoothly at a
phone boundary; the non-speech part stays neutral (a backdrop gives its own later).

The two weights are chosen when the acoustic predictor is trained (:func:`choose_weights`):
on the sentences its early stopping held back (never the codebook's held-out ones), each
synthesised by the search without its own units, the pair of :data:`SPEECH_WEIGHTS` x
:data:`SILENCE_WEIGHTS` with the least mean squared error of ``z``, stored in the predictor's
``info["sound"]``. GRID s1 (GRID corpus, Cooke et al. 2006, CC BY 4.0): 0.25 / 0.25.

Only for the talker's own recorded speech: Festival's voice is not the talker's, so a text
request keeps the phones alone.
"""
from __future__ import annotations

import dataclasses

import numpy as np
from scipy.ndimage import gaussian_filter1d

__all__ = ["blend_with_sound", "with_recorded_sound", "blends_sound", "choose_weights",
           "sound_weights", "frame_in_silence", "SPEECH_WEIGHTS", "SILENCE_WEIGHTS", "SPREAD", "ROW", "RECORDED"]

#: candidate weights of the sound inside phones and in silence.
SPEECH_WEIGHTS = (0.0, 0.125, 0.25, 0.375, 0.5)
SILENCE_WEIGHTS = (0.0, 0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875, 1.0)
#: sd (frames) of the Gaussian that smooths the weight over time.
SPREAD = 1.5
#: the evaluation's row name.
ROW = "search + sound"


def frame_in_silence(segments, times: np.ndarray) -> np.ndarray:
    """(n,) bool: the frame at each of ``times`` (s) lies in a silence (or outside the
    segments)."""
    from core.speech.phones import SILENCE

    t = np.asarray(times, float)
    out = np.ones(len(t), bool)
    for seg in segments:
        if seg.phone != SILENCE:
            out[(t >= seg.start) & (t < seg.end)] = False
    return out


def _weights(silence: np.ndarray, w_speech: float, w_silence: float) -> np.ndarray:
    w = np.where(silence, float(w_silence), float(w_speech))
    return gaussian_filter1d(w, SPREAD, mode="nearest")[:, None] if len(w) > 1 else w[:, None]


def _blend(z_search, z_sound, silence, w_speech, w_silence) -> np.ndarray:
    w = _weights(silence, w_speech, w_silence)
    return (1.0 - w) * z_search + w * z_sound


def sound_weights(acoustic) -> tuple[float, float] | None:
    """``(w_speech, w_silence)`` stored with an acoustic predictor, or None (trained before
    the weights were chosen: retrain it)."""
    got = (getattr(acoustic, "info", None) or {}).get("sound")
    if not got:
        return None
    return float(got["speech"]), float(got["silence"])


def _sound_coords(acoustic, audio, times, rate=None) -> np.ndarray:
    from core.synthesis.acoustic_features import load_audio16k, predict_acoustic

    return predict_acoustic(acoustic, load_audio16k(audio, rate), np.asarray(times, float))


def blend_with_sound(result, codebook, acoustic, audio, *, rate: int | None = None,
                     weights: tuple[float, float] | None = None):
    """``result`` (a :class:`core.synthesis.SynthResult` of the search, the non-speech part
    neutral) with its speech coordinates blended with the acoustic predictor's of ``audio``
    (a file, or samples with ``rate``) at ``result.times`` (module docstring). ``weights``
    default to the predictor's own (:func:`sound_weights`); ValueError if it has none."""
    w = weights if weights is not None else sound_weights(acoustic)
    if w is None:
        raise ValueError("the acoustic predictor has no sound weights: retrain it "
                         "(workbench acoustic PROJECT)")
    sp = codebook.speech
    if acoustic.n_speech != sp.n_speech:
        raise ValueError(f"the acoustic predictor gives {acoustic.n_speech} speech "
                         f"coordinates, the codebook has {sp.n_speech}: retrain it "
                         "(workbench acoustic PROJECT)")
    z_sound = _sound_coords(acoustic, audio, result.times, rate)
    sil = frame_in_silence(result.segments, result.times)
    params = sp.from_coords(_blend(sp.speech_coords(result.params), z_sound, sil, *w))
    unsm = sp.from_coords(_blend(sp.speech_coords(result.unsmoothed), z_sound, sil, *w))
    settings = dict(result.settings, sound={"speech": w[0], "silence": w[1]})
    return dataclasses.replace(result, params=params, unsmoothed=unsm, settings=settings)


def choose_weights(codebook, acoustic, audio_of, sentences, *, fps: float = 25.0,
                   progress=None) -> dict:
    """The sound weights of least speech-coordinate error on ``sentences`` (training
    sentences the acoustic predictor did not fit), each synthesised by the search without its
    own units. Returns ``{"speech", "silence", "mse", "mse_phones_only", "sentences"}``."""
    from core.synthesis.methods import synthesize
    from core.synthesis.unit_selection import _segments

    sp, data = codebook.speech, []
    for i, sid in enumerate(sentences):
        if progress is not None:
            progress(i / max(len(sentences), 1), f"sound weights: {sid}")
        segs = _segments(codebook.alignments[sid])
        res = synthesize(codebook, segs, selection="search", fps=fps, exclude_sentences=(sid,))
        orig = codebook.trajectories[sid].values
        m = min(len(orig), len(res))
        data.append((sp.speech_coords(res.params[:m]),
                     _sound_coords(acoustic, audio_of(sid), res.times[:m]),
                     frame_in_silence(segs, res.times[:m]), sp.speech_coords(orig[:m])))
    if not data:
        return {"speech": 0.0, "silence": 0.0, "mse": None, "mse_phones_only": None,
                "sentences": 0}

    def mse(ws, wl):
        return float(np.mean([np.mean((_blend(a, b, s, ws, wl) - o) ** 2)
                              for a, b, s, o in data]))

    table = {(ws, wl): mse(ws, wl) for ws in SPEECH_WEIGHTS for wl in SILENCE_WEIGHTS}
    ws, wl = min(table, key=table.get)
    return {"speech": ws, "silence": wl, "mse": round(table[ws, wl], 5),
            "mse_phones_only": round(table[0.0, 0.0], 5), "sentences": len(data)}


#: the utterance sources whose soundtrack is a recording (not Festival's voice).
RECORDED = ("forced alignment", "phone file", "held-out")


def blends_sound(audio, source: str, method: str = "unit", selection: str = "search") -> bool:
    """Whether a synthesis is blended with its soundtrack: the search's, of a recording
    (:data:`RECORDED` sources) whose ``audio`` is there."""
    return audio is not None and source in RECORDED and method == "unit" \
        and selection == "search"


def with_recorded_sound(result, codebook, acoustic, audio, source: str, *,
                        method: str = "unit", selection: str = "search",
                        acoustic_why: str | None = None):
    """``(result, note or None)``: the search's ``result`` blended with its recorded
    soundtrack ``audio`` (:func:`blend_with_sound`) when the utterance's phones came from a
    recording (:data:`RECORDED` sources) and ``acoustic`` has sound weights; otherwise
    ``result`` as it is, and a note when the blend was possible but could not be done."""
    if not blends_sound(audio, source, method, selection):
        return result, None
    if acoustic is None:
        return result, ("the face follows the phones only: " + (
            acoustic_why or "no acoustic predictor to hear the recording (workbench acoustic "
            "PROJECT trains one)"))
    w = sound_weights(acoustic)
    if w is None:
        return result, ("the face follows the phones only: the acoustic predictor was trained "
                        "before it chose its sound weights; retrain it (workbench acoustic "
                        "PROJECT)")
    try:
        out = blend_with_sound(result, codebook, acoustic, audio)
    except (OSError, ValueError) as exc:
        return result, f"the face follows the phones only: {exc}"
    return out, (f"blended with the recording's sound (the acoustic predictor, weight "
                 f"{w[0]:g} in phones and {w[1]:g} in silence)")
