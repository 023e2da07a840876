"""Articulation of the synthetic talker: phone targets and Cohen-Massaro coarticulation.

Each phone has a target on six articulatory controls (``CONTROLS``) and a dominance per control.
A control's value over time is the dominance-weighted average of the targets of all phones
(Cohen & Massaro 1993):

    D_i(t) = alpha_i * exp(-theta_i * |t - c_i|)           (theta differs before / after c_i)
    F(t)   = sum_i D_i(t) T_i / sum_i D_i(t)

so context changes how each phone is realised: an alveolar /t/ with weak lip dominance takes its
lip shape from its neighbours, anticipatory rounding spreads forward over consonants before /uw/,
while a bilabial's strong closure dominance closes the lips whatever surrounds it. Diphthongs
have an onset and an offset target. Per-sentence variability: articulation strength (scales the
excursion from neutral) and per-token target jitter; the speaking rate varies through Festival.

Controls (dimensionless):
    jaw      0 closed .. 1 wide open
    spread   -1 narrowed .. 1 spread (smile)
    round    0 .. 1 rounded, protruded lips
    closure  0 lips apart .. 1 lips pressed together (p b m)
    tuck     0 .. 1 lower lip tucked under the upper teeth (f v)
    tongue   0 .. 1 tongue tip visible between the teeth (th dh)
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from core.speech.alignment import Segment
from core.speech.phones import PHONES, SILENCE

__all__ = ["CONTROLS", "NEUTRAL", "TARGETS", "Style", "controls_at", "phone_target",
           "dominance", "rate_scale"]

CONTROLS = ("jaw", "spread", "round", "closure", "tuck", "tongue")
_IDX = {c: i for i, c in enumerate(CONTROLS)}
NEUTRAL = np.array([0.05, 0.0, 0.0, 0.55, 0.0, 0.0])


def _t(**kw) -> np.ndarray:
    v = np.zeros(len(CONTROLS))
    for k, val in kw.items():
        v[_IDX[k]] = val
    return v


# Targets; a tuple is a diphthong (onset, offset).
TARGETS: dict[str, np.ndarray | tuple[np.ndarray, np.ndarray]] = {
    "AA": _t(jaw=0.9, spread=0.1), "AE": _t(jaw=0.75, spread=0.45), "AH": _t(jaw=0.5, spread=0.1),
    "AO": _t(jaw=0.7, round=0.55), "EH": _t(jaw=0.55, spread=0.35),
    "ER": _t(jaw=0.35, round=0.4, spread=-0.1), "IH": _t(jaw=0.35, spread=0.45),
    "IY": _t(jaw=0.2, spread=0.7), "UH": _t(jaw=0.3, round=0.6), "UW": _t(jaw=0.2, round=0.95),
    "AW": (_t(jaw=0.8, spread=0.1), _t(jaw=0.3, round=0.7)),
    "AY": (_t(jaw=0.85, spread=0.1), _t(jaw=0.35, spread=0.45)),
    "EY": (_t(jaw=0.5, spread=0.35), _t(jaw=0.3, spread=0.5)),
    "OW": (_t(jaw=0.55, round=0.55), _t(jaw=0.3, round=0.85)),
    "OY": (_t(jaw=0.6, round=0.6), _t(jaw=0.3, spread=0.4)),
    "P": _t(jaw=0.1, closure=1.0), "B": _t(jaw=0.1, closure=1.0), "M": _t(jaw=0.08, closure=1.0),
    "F": _t(jaw=0.15, tuck=1.0), "V": _t(jaw=0.15, tuck=1.0),
    "TH": _t(jaw=0.25, spread=0.1, tongue=1.0), "DH": _t(jaw=0.25, spread=0.1, tongue=1.0),
    "T": _t(jaw=0.25, spread=0.15), "D": _t(jaw=0.25, spread=0.15), "N": _t(jaw=0.25, spread=0.1),
    "S": _t(jaw=0.12, spread=0.35), "Z": _t(jaw=0.12, spread=0.35),
    "SH": _t(jaw=0.2, round=0.55, spread=-0.2), "ZH": _t(jaw=0.2, round=0.55, spread=-0.2),
    "CH": _t(jaw=0.2, round=0.5, spread=-0.2), "JH": _t(jaw=0.2, round=0.5, spread=-0.2),
    "K": _t(jaw=0.35), "G": _t(jaw=0.35), "NG": _t(jaw=0.3), "HH": _t(jaw=0.4),
    "L": _t(jaw=0.3, spread=0.1), "R": _t(jaw=0.25, round=0.5), "W": _t(jaw=0.15, round=1.0),
    "Y": _t(jaw=0.2, spread=0.55),
    SILENCE: NEUTRAL.copy(),
}

_VOWELS = {"AA", "AE", "AH", "AO", "AW", "AY", "EH", "ER", "EY", "IH", "IY", "OW", "OY", "UH", "UW"}
# Dominance magnitude per control, by phone class: jaw spread round closure tuck tongue
_ALPHA = {
    "vowel": _t(jaw=1.0, spread=0.9, round=0.9, closure=1.5, tuck=0.6, tongue=0.3),
    "bilabial": _t(jaw=0.3, spread=0.2, round=0.2, closure=6.0, tuck=0.8, tongue=0.5),
    "labiodental": _t(jaw=0.4, spread=0.2, round=0.3, closure=0.8, tuck=6.0, tongue=0.5),
    "dental": _t(jaw=0.5, spread=0.2, round=0.2, closure=0.8, tuck=0.5, tongue=4.0),
    "alveolar": _t(jaw=0.5, spread=0.3, round=0.15, closure=0.6, tuck=0.5, tongue=0.5),
    "sibilant": _t(jaw=0.7, spread=0.6, round=0.2, closure=0.6, tuck=0.5, tongue=0.5),
    "postalveolar": _t(jaw=0.6, spread=1.0, round=1.2, closure=0.6, tuck=0.5, tongue=0.5),
    "velar": _t(jaw=0.3, spread=0.15, round=0.15, closure=0.4, tuck=0.3, tongue=0.3),
    "glide": _t(jaw=0.4, spread=0.9, round=1.5, closure=0.6, tuck=0.3, tongue=0.3),
    "silence": _t(jaw=0.3, spread=0.3, round=0.3, closure=0.3, tuck=0.3, tongue=0.3),
}
_CLASS = {**{v: "vowel" for v in _VOWELS}, "P": "bilabial", "B": "bilabial", "M": "bilabial",
          "F": "labiodental", "V": "labiodental", "TH": "dental", "DH": "dental",
          "T": "alveolar", "D": "alveolar", "N": "alveolar", "L": "alveolar",
          "S": "sibilant", "Z": "sibilant", "SH": "postalveolar", "ZH": "postalveolar",
          "CH": "postalveolar", "JH": "postalveolar", "K": "velar", "G": "velar", "NG": "velar",
          "HH": "velar", "R": "glide", "W": "glide", "Y": "glide", SILENCE: "silence"}
# Dominance rates (1/s) before and after the centre, per control. Rounding anticipates early.
_THETA_BEFORE = _t(jaw=14, spread=12, round=6, closure=22, tuck=22, tongue=22)
_THETA_AFTER = _t(jaw=16, spread=14, round=10, closure=26, tuck=26, tongue=26)

# Rounded vowels dominate lip rounding (anticipated across preceding consonants).
_ROUNDED = {"UW": 2.5, "UH": 1.8, "OW": 2.0, "AO": 1.6, "OY": 1.6, "AW": 1.4, "ER": 1.4}
# Sharper gestures: lip closure, lip tuck and the tongue tip are brief and precise.
_THETA_SCALE = {"bilabial": 1.8, "labiodental": 1.8, "dental": 1.6}

assert set(TARGETS) == set(PHONES) == set(_CLASS)


def phone_target(phone: str) -> tuple[np.ndarray, ...]:
    """The phone's target(s): one (6,) array, or two for a diphthong (onset, offset)."""
    t = TARGETS[phone]
    return t if isinstance(t, tuple) else (t,)


def dominance(phone: str) -> np.ndarray:
    """(6,) dominance magnitude alpha of ``phone`` on each control."""
    a = _ALPHA[_CLASS[phone]].copy()
    if phone in _ROUNDED:
        a[_IDX["round"]] = _ROUNDED[phone]
    return a


def rate_scale(phone: str) -> float:
    """How much faster than the default this phone's dominance decays."""
    return _THETA_SCALE.get(_CLASS[phone], 1.0)


@dataclass(frozen=True)
class Style:
    """Per-sentence articulation style.

    Attributes
    ----------
    strength : scales every target's excursion from NEUTRAL (1.0 = as tabulated).
    jitter : standard deviation of per-token target noise (control units).
    """

    strength: float = 1.0
    jitter: float = 0.04


def _gestures(segments: Sequence[Segment], style: Style, rng: np.random.Generator):
    """Expand segments into gestures: (centre s, target (6,), alpha (6,), half-duration s)."""
    centres, targets, alphas, halves, rates = [], [], [], [], []
    for seg in segments:
        parts = phone_target(seg.phone)
        n = len(parts)
        span = (seg.end - seg.start) / n
        for k, tgt in enumerate(parts):
            c = seg.start + span * (k + 0.5)
            t = NEUTRAL + style.strength * (tgt - NEUTRAL)
            if seg.phone != SILENCE:
                t = t + rng.normal(scale=style.jitter, size=t.shape)
            t = np.clip(t, [0, -1, 0, 0, 0, 0], [1, 1, 1, 1, 1, 1])
            centres.append(c)
            targets.append(t)
            alphas.append(dominance(seg.phone))
            halves.append(span / 2)
            rates.append(rate_scale(seg.phone))
    return (np.array(centres), np.array(targets), np.array(alphas), np.array(halves),
            np.array(rates))


def controls_at(segments: Sequence[Segment], times: np.ndarray, style: Style = Style(),
                rng: np.random.Generator | None = None) -> np.ndarray:
    """Control trajectories for a phone sequence.

    Parameters
    ----------
    segments : contiguous phone segments (seconds), phones from ``core.speech.phones.PHONES``.
    times : (n_frames,) float, seconds (e.g. ``np.arange(n) / fps``).
    style : per-sentence strength and jitter.
    rng : random generator for the jitter (deterministic for a seed).

    Returns
    -------
    (n_frames, 6) float, the controls of ``CONTROLS`` at each time.

    Notes
    -----
    Inside its own segment a gesture's dominance is held at ``alpha`` (a plateau over the
    middle half), then decays exponentially with the distance beyond it, so long phones reach
    their targets and short ones are pulled by their neighbours.
    """
    rng = rng or np.random.default_rng(0)
    if not segments:
        raise ValueError("no phone segments to articulate")
    c, T, A, half, rate = _gestures(segments, style, rng)
    t = np.asarray(times, dtype=float)[:, None, None]           # (n, 1, 1)
    d = t - c[None, :, None]                                     # (n, g, 1) signed distance
    plateau = half[None, :, None] * 0.5
    dist = np.maximum(np.abs(d) - plateau, 0.0)
    theta = np.where(d < 0, _THETA_BEFORE, _THETA_AFTER) * rate[None, :, None]  # (n, g, 6)
    D = A[None] * np.exp(-theta * dist)                          # (n, g, 6)
    F = np.sum(D * T[None], axis=1) / np.maximum(np.sum(D, axis=1), 1e-12)
    return F
