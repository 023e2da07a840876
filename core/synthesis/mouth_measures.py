"""Measures that look at the mouth, whatever the parameters' split (issue "Speech, not pose").

All take landmark tracks ``(n, n_points, 2)`` float, x then y, image pixels, of the same
frames, and a model scheme that names the mouth corners and the inner lips; every distance is
divided by the original frame's mouth width ``|corner_left - corner_right|``.

``opening``     inner-lip opening per frame: the mean distance of the facing inner-lip points
                (upper right / centre / left to lower right / centre / left), over the mouth
                width.
``r_open``      Pearson correlation of the synthesised opening with the original's.
``open_err``    mean absolute difference of the two openings (mouth widths).
``lip_shape``   the lip points' error after aligning the synthesised lips to the original's
                by their own similarity (Procrustes, no reflection, per frame): where the mouth
                sits, which head turns move, does not count; mean over the lip points and frames,
                over the mouth width.
``lip_by_class``  the lip landmark error (no alignment) per phone class of the frame:
                ``bilabial`` (P B M: the lips must close), ``labiodental`` (F V), ``rounded``
                (W UW OW AO OY UH ER R SH ZH CH JH), ``open`` (the other vowels), ``other``.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["MouthPoints", "mouth_points", "inner_opening", "mouth_scores", "PHONE_CLASSES",
           "phone_class_of"]

PHONE_CLASSES = {
    "bilabial": ("P", "B", "M"),
    "labiodental": ("F", "V"),
    "rounded": ("W", "UW", "OW", "AO", "OY", "UH", "ER", "R", "SH", "ZH", "CH", "JH"),
    "open": ("AA", "AE", "AH", "AW", "AY", "EH", "EY", "IH", "IY"),
}
_CLASS_OF = {p: c for c, ps in PHONE_CLASSES.items() for p in ps}


def phone_class_of(phone: str) -> str:
    """The :data:`PHONE_CLASSES` name of an ARPAbet phone; ``other`` for the rest, ``sil``."""
    return "sil" if phone == "SIL" else _CLASS_OF.get(phone, "other")


class MouthPoints:
    """Indices of the lip points, the corners and the facing inner-lip pairs of a scheme."""

    def __init__(self, lips: np.ndarray, corners: tuple[int, int], upper: np.ndarray,
                 lower: np.ndarray):
        self.lips, self.corners, self.upper, self.lower = lips, corners, upper, lower


def mouth_points(scheme, n_points: int) -> MouthPoints:
    """The mouth's points of ``scheme`` (iBUG-68 names, or the 68-point layout)."""
    names = list(scheme.point_names) if scheme is not None else []
    if "mouth_corner_right" in names and "mouth_corner_left" in names:
        lips = [i for g in ("outer_lip", "inner_lip") for i in scheme.groups.get(g, ())]
        up = [n for n in names if n.startswith("inner_upper_")]
        pairs = [(names.index(u), names.index("inner_lower_" + u[len("inner_upper_"):]))
                 for u in up if "inner_lower_" + u[len("inner_upper_"):] in names]
        if not pairs:
            raise ValueError(f"scheme {scheme.name!r} names no facing inner-lip points")
        return MouthPoints(np.array(sorted(lips)), (names.index("mouth_corner_right"),
                                                     names.index("mouth_corner_left")),
                           np.array([a for a, _ in pairs]), np.array([b for _, b in pairs]))
    if n_points == 68:
        return MouthPoints(np.arange(48, 68), (48, 54), np.array([61, 62, 63]),
                           np.array([67, 66, 65]))
    raise ValueError("the model's scheme names no mouth corners (needed for the mouth width)")


def _width(lm: np.ndarray, mp: MouthPoints) -> np.ndarray:
    return np.maximum(np.linalg.norm(lm[:, mp.corners[1]] - lm[:, mp.corners[0]], axis=-1), 1e-9)


def inner_opening(lm: np.ndarray, mp: MouthPoints, width: np.ndarray | None = None
                  ) -> np.ndarray:
    """(n,) inner-lip opening over the mouth width (``width`` (n,) px: default ``lm``'s own)."""
    lm = np.asarray(lm, float)
    gap = np.linalg.norm(lm[:, mp.lower] - lm[:, mp.upper], axis=-1).mean(1)
    return gap / (_width(lm, mp) if width is None else width)


def _aligned_error(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n, m) distance of points ``a`` (n, m, 2) to ``b`` after the similarity mapping each
    frame of ``a`` best onto ``b`` (least squares, no reflection)."""
    ac, bc = a - a.mean(1, keepdims=True), b - b.mean(1, keepdims=True)
    za, zb = ac[..., 0] + 1j * ac[..., 1], bc[..., 0] + 1j * bc[..., 1]
    s = (np.conj(za) * zb).sum(1) / np.maximum((np.abs(za) ** 2).sum(1), 1e-300)
    return np.abs(s[:, None] * za - zb)


def mouth_scores(lm_synth: np.ndarray, lm_orig: np.ndarray, mp: MouthPoints,
                 frame_phones: np.ndarray | None = None) -> dict:
    """``r_open``, ``open_err``, ``lip_shape`` and ``lip_<class>`` of one sentence (see the
    module docstring); ``frame_phones`` (n,) str the phone of each frame, for the classes."""
    s, o = np.asarray(lm_synth, float), np.asarray(lm_orig, float)
    width = _width(o, mp)
    os_, oo = inner_opening(s, mp, width), inner_opening(o, mp, width)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = float(np.corrcoef(os_, oo)[0, 1]) if os_.std() > 0 and oo.std() > 0 else math.nan
    out = {"r_open": r, "open_err": float(np.mean(np.abs(os_ - oo))),
           "lip_shape": float(np.mean(_aligned_error(s[:, mp.lips], o[:, mp.lips]).mean(1)
                                      / width))}
    if frame_phones is not None:
        err = np.linalg.norm(s[:, mp.lips] - o[:, mp.lips], axis=-1).mean(1) / width
        cls = np.array([phone_class_of(str(p)) for p in frame_phones])
        for c in tuple(PHONE_CLASSES) + ("other",):
            sel = cls == c
            out[f"lip_{c}"] = float(err[sel].mean()) if sel.any() else math.nan
            out[f"n_{c}"] = int(sel.sum())
    return out
