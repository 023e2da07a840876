"""Measures of a new face speaking (issue 16, item 4).

* **motion transferred**: the target's inner-lip opening (:func:`inner_opening`: the signed
  gap of the three upper/lower inner-lip point pairs, divided by the mouth width, so faces of
  any size compare)
  against the talker's synthesised opening over the same frames: Pearson's r and the ratio of
  amplitudes (standard deviations). The target's opening is either its rendered landmarks (the
  geometry the displaced model draws) or dlib's landmarks found on the rendered pixels
  (:func:`seen_opening`: what a viewer sees, independent of the renderer's own numbers).
* **identity kept**: per frame, the RMS distance (grey levels, 0-255) of the animated target's
  shape-normalised appearance to its own mean appearance and to the talker's mean
  (:func:`identity_distances`); the face keeps its identity where the first is the smaller.
"""
from __future__ import annotations

import numpy as np

__all__ = ["inner_opening", "motion_transfer", "identity_distances", "seen_opening",
           "INNER_PAIRS"]

#: upper and lower inner-lip points, by name, paired vertically.
INNER_PAIRS = (("inner_upper_right", "inner_lower_right"),
               ("inner_upper_centre", "inner_lower_centre"),
               ("inner_upper_left", "inner_lower_left"))


def _pairs(model_or_scheme) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    sch = getattr(model_or_scheme, "scheme", model_or_scheme)
    if sch is None:
        n = getattr(model_or_scheme, "n_points", 68)
        if n != 68:
            raise ValueError("the scheme names no inner lips")
        return np.array([61, 62, 63]), np.array([67, 66, 65]), (48, 54)
    names = list(sch.point_names)
    try:
        up = np.array([names.index(u) for u, _ in INNER_PAIRS])
        lo = np.array([names.index(v) for _, v in INNER_PAIRS])
        corners = (names.index("mouth_corner_right"), names.index("mouth_corner_left"))
    except ValueError:
        raise ValueError(f"the {sch.name} scheme names no inner lips or mouth corners") from None
    return up, lo, corners


def inner_opening(points: np.ndarray, model_or_scheme=None) -> np.ndarray:
    """(n,) signed inner-lip opening / mouth width of landmarks ``points`` (n, n_points, 2)
    (x then y, y down; any frame), in the scheme of ``model_or_scheme`` (a model or a
    :class:`core.shape.Scheme`; None: iBUG-68).

    The opening is the mean over the three upper/lower inner-lip pairs of (lower - upper)
    along the face's downward direction, perpendicular to the corner-to-corner line: it is
    negative where the lips cross (the lower inner lip drawn above the upper one), so a
    measure over it is not folded at zero. Similarity-invariant."""
    P = np.asarray(points, float)
    if P.ndim == 2:
        P = P[None]
    if model_or_scheme is None:
        from core.shape.landmarks import ibug68

        model_or_scheme = ibug68()
    up, lo, (r, l) = _pairs(model_or_scheme)
    v = P[:, l] - P[:, r]                                    # (n, 2) right corner -> left
    w = np.linalg.norm(v, axis=1)
    down = np.stack([-v[:, 1], v[:, 0]], axis=1) / w[:, None]
    gap = np.einsum("npk,nk->np", P[:, lo] - P[:, up], down).mean(axis=1)
    return gap / w


def motion_transfer(talker: np.ndarray, target: np.ndarray) -> dict:
    """``{"r": Pearson r, "amplitude_ratio": sd(target) / sd(talker), "n": frames}`` of two
    (n,) openings (NaN frames left out)."""
    a, b = np.asarray(talker, float), np.asarray(target, float)
    ok = np.isfinite(a) & np.isfinite(b)
    a, b = a[ok], b[ok]
    if len(a) < 3 or a.std() == 0 or b.std() == 0:
        return {"r": float("nan"), "amplitude_ratio": float("nan"), "n": int(len(a))}
    return {"r": float(np.corrcoef(a, b)[0, 1]), "amplitude_ratio": float(b.std() / a.std()),
            "n": int(len(a))}


def identity_distances(displaced, q: np.ndarray, talker_mean: np.ndarray) -> np.ndarray:
    """(n, 2) per frame: RMS distance (0-255 grey levels) of the animated appearance
    ``displaced.appearance.instance(q_i)`` to the target's own mean (column 0) and to the
    talker's mean ``talker_mean`` (n_pixels, 3) (column 1); ``q`` (n, l)."""
    pca = displaced.appearance.pca
    app = np.clip(pca.reconstruct(np.asarray(q, float)), 0.0, 1.0)       # (n, n_pixels * 3)
    own = np.asarray(pca.mean, np.float32)[None]
    tal = np.asarray(talker_mean, np.float32).reshape(1, -1)
    rms = lambda d: np.sqrt(np.mean(d * d, axis=1)) * 255.0
    return np.stack([rms(app - own), rms(app - tal)], axis=1)


def seen_opening(frames, proposer, scheme=None) -> np.ndarray:
    """(n,) inner-lip opening / mouth width of the face dlib finds on each frame (an iterable
    of (H, W, 3) uint8; NaN where it finds none); ``proposer`` a
    :class:`core.shape.LandmarkProposer`. dlib gives iBUG-68, so ``scheme`` defaults to it."""
    out = []
    for img in frames:
        prop = proposer.best(np.asarray(img))
        out.append(np.nan if prop is None else float(inner_opening(prop.points, scheme)[0]))
    return np.array(out)
