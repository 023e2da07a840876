"""Which tracked frames are worth a look: :func:`suggest_frames` ranks them by how close their
measures come to the failure bounds (the Track view's "Worth review" list, ``workbench track
--suggest``)."""
from __future__ import annotations

from typing import Mapping

import numpy as np

from core.tracking.settings import FAILED, HIGH_ERROR, JUMP, OUTLIER, REINIT, RETRIED, Thresholds

__all__ = ["suggest_frames"]

_REASONS = ((FAILED, "failed"), (HIGH_ERROR, "high error"), (OUTLIER, "outlier shape"),
            (JUMP, "jump"), (REINIT, "re-initialised"), (RETRIED, "retried"))


def suggest_frames(track_arrays: Mapping[str, np.ndarray], k: int = 20, *,
                   thresholds: Thresholds | None = None, include_annotated: bool = False,
                   min_gap: int = 0) -> list[tuple[int, str, float]]:
    """Frames worth review, most suspicious first: ``[(frame, reason, score)]``.

    ``score`` = the largest ratio value / threshold over ``error``, ``mahalanobis`` and
    ``jump`` (bounds from ``thresholds``, else the track's ``thresholds`` array, else robust
    ones from the track itself: median + 5 x 1.4826 MAD), + 1 for a FAILED frame, inf for a
    diverged fit (NaN error). ``reason`` names the frame's flags, or for an unflagged frame the
    measure nearest its bound. Annotated frames are left out unless ``include_annotated``;
    ``min_gap`` > 0 keeps the suggestions at least that many frames apart. Frames scoring 0
    are never suggested.
    """
    frames = np.asarray(track_arrays["frames"], np.int64)
    n = len(frames)
    flags = np.asarray(track_arrays.get("flags", np.zeros(n)), np.int64)
    annotated = np.asarray(track_arrays.get("annotated", np.zeros(n)), bool)
    names = ("error", "mahalanobis", "jump")
    bounds = thresholds.as_array() if thresholds is not None else np.asarray(
        track_arrays.get("thresholds", [np.nan] * 3), float)
    ratios = np.zeros((n, 3))
    for j, name in enumerate(names):
        v = np.asarray(track_arrays.get(name, np.full(n, np.nan)), float)
        t = bounds[j]
        if not (np.isfinite(t) and t > 0):
            fin = v[np.isfinite(v)]
            if len(fin) < 3:
                continue
            med = float(np.median(fin))
            t = med + 5 * 1.4826 * float(np.median(np.abs(fin - med))) + 1e-9
        ratios[:, j] = np.nan_to_num(v / t, nan=0.0)
        if name == "error":
            ratios[np.isnan(v) & ~annotated, j] = np.inf
    score = ratios.max(axis=1) + ((flags & FAILED) > 0)
    out: list[tuple[int, str, float]] = []
    for idx in np.argsort(-score, kind="stable"):
        if len(out) >= k or not score[idx] > 0:
            break
        if annotated[idx] and not include_annotated:
            continue
        if min_gap and any(abs(int(frames[idx]) - f) < min_gap for f, _, _ in out):
            continue
        why = [lab for bit, lab in _REASONS if flags[idx] & bit]
        if not why:
            j = int(np.argmax(ratios[idx]))
            why = [f"{names[j]} at {ratios[idx, j]:.0%} of its bound"]
        out.append((int(frames[idx]), ", ".join(why), float(score[idx])))
    return out
