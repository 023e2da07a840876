"""Displacing the mean (the paper's Section 7): the talker's synthesised offsets applied to a
new person's mean shape and mean appearance.

The animation parameters are offsets from the talker's means (Eq. 1-2): ``s = s0 + S p``,
``A = A0 + A q``. For a target face with means ``t0`` and ``A0'`` (:mod:`core.faces.target`):

* **shape**: the offsets ``S p`` live in the model's normalised frame; they are carried into
  the target's by the linear part ``L`` of the least-squares similarity mapping ``s0`` onto
  ``t0`` (rotation and scale), ``t = t0 + L S p``. Optionally (``mouth_scale``) the offsets of
  the lip points are scaled by the ratio of the mouth widths ``|t0| / |L s0|`` (corner to
  corner), so a wider mouth opens and spreads in proportion.
* **appearance**, in the shape-normalised (reference) frame, where the target's mean was
  sampled: ``full`` adds every appearance offset, ``A' = A0' + A q`` (teeth, tongue, the shading
  of the mouth, and anything else the talker's appearance does: blinks, lighting);
  ``mouth`` adds them only inside the mouth region (:func:`mouth_weights`: the outer-lip
  polygon grown by ``margin`` mouth widths, fading out over ``fade`` more), keeping the
  target's own skin elsewhere; ``none`` keeps the target's mean appearance (shape motion only).

* **opening matched** (``match_opening``, off by default): the offsets are offsets from the
  talker's mean mouth, half open over speech; a target whose frames show a more closed mouth
  then crosses its lips on every closure (the lower inner lip drawn above the upper). The
  option moves the target's mean first by the talker's own most probable articulation that
  gives it the talker's mean opening: the minimum-Mahalanobis shape parameters ``p_m`` with
  ``opening(t0 + L S p_m) = opening(s0)`` (``p_m = d Lambda c / c' Lambda c``, ``c`` the
  gradient of the opening, three Newton steps), so ``t = t0 + L S (p_m + p)``. Zero offsets
  then give the target at the talker's mean mouth, not its own.

Both are linear in ``(p, q)``, so the displaced face is itself a :class:`FaceModel` whose
means are the target's and whose bases are the carried ones: :func:`displaced_model`. Every
renderer of :mod:`core.synthesis.render` then draws the new person unchanged.
"""
from __future__ import annotations

import cv2
import numpy as np

from core.faces.target import FaceError
from core.model.face_model import AppearanceModel, FaceModel, ShapeModel
from core.model.pca import PCA
from core.shape.align import procrustes

__all__ = ["displaced_model", "carried_similarity", "mouth_weights", "mouth_indices",
           "opening_match", "APPEARANCE_TRANSFERS"]

#: how the appearance offsets reach the target (module docstring).
APPEARANCE_TRANSFERS = ("full", "mouth", "none")


def mouth_indices(model) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    """``(outer lip, all lip points, (right corner, left corner))`` indices of the model's
    scheme; :class:`FaceError` if the scheme names no lips."""
    sch = model.scheme
    if sch is not None and "outer_lip" in sch.groups:
        names = list(sch.point_names)
        outer = np.array(sch.groups["outer_lip"])
        lips = np.array(sorted(set(sch.groups["outer_lip"])
                               | set(sch.groups.get("inner_lip", ()))))
        return outer, lips, (names.index("mouth_corner_right"), names.index("mouth_corner_left"))
    if model.n_points == 68:
        return np.arange(48, 60), np.arange(48, 68), (48, 54)
    raise FaceError("the model's scheme names no lips: the mouth region is unknown")


def carried_similarity(model, mean_shape: np.ndarray) -> np.ndarray:
    """(2, 2) linear part of the similarity taking the talker's mean ``s0`` onto the target's
    ``t0`` (both model frame): offsets ``d`` (n_points, 2) are carried as ``d @ L.T``."""
    T = procrustes(model.shape.mean_shape, np.asarray(mean_shape, float))
    return T.matrix()[:2, :2]


def mouth_weights(model, *, margin: float = 0.15, fade: float = 0.25) -> np.ndarray:
    """(n_pixels,) float32 in [0, 1] over the reference frame's pixels: 1 inside the outer-lip
    polygon grown by ``margin`` mouth widths, falling linearly to 0 over ``fade`` more."""
    outer, _, (r, l) = mouth_indices(model)
    ref = model.reference_points
    width = float(np.linalg.norm(ref[l] - ref[r]))
    mask = model.appearance.warp.mask
    poly = np.zeros(mask.shape, np.uint8)
    cv2.fillPoly(poly, [np.round(ref[outer] * 16).astype(np.int32)], 1, shift=4)
    dist = cv2.distanceTransform((1 - poly).astype(np.uint8), cv2.DIST_L2, 5)
    w = np.clip(1.0 - (dist - margin * width) / max(fade * width, 1e-6), 0.0, 1.0)
    return w[mask].astype(np.float32)


def opening_match(model, mean_shape: np.ndarray, modes: np.ndarray, steps: int = 3
                  ) -> np.ndarray:
    """(k,) shape parameters ``p_m`` giving ``mean_shape + modes p_m`` (``modes`` (k, n_points,
    2), the carried bases) the talker's mean inner-lip opening (module docstring)."""
    from core.faces.measures import inner_opening

    want = float(inner_opening(model.shape.mean_shape, model)[0])
    lam = np.asarray(model.shape.pca.eigenvalues, float)
    p = np.zeros(len(modes))
    eps = 1e-4
    for _ in range(max(1, int(steps))):
        x = mean_shape + np.tensordot(p, modes, axes=1)
        g0 = float(inner_opening(x, model)[0])
        sd = np.sqrt(lam)
        c = np.array([(float(inner_opening(x + eps * sd[i] * modes[i], model)[0]) - g0)
                      / (eps * sd[i]) for i in range(len(modes))])
        den = float(c @ (lam * c))
        if den <= 0:
            break
        p = p + (want - g0) * lam * c / den
    return p


def displaced_model(model, face, *, appearance: str = "full", mouth_scale: bool = False,
                    match_opening: bool = False, margin: float = 0.15, fade: float = 0.25
                    ) -> FaceModel:
    """The talker's model with its means moved to ``face``'s (module docstring).

    Parameters
    ----------
    model : the talker's :class:`FaceModel`. face : a :class:`core.faces.TargetFace` made for
        it (re-derived with :meth:`~core.faces.TargetFace.for_model` if not).
    appearance : ``full`` | ``mouth`` | ``none``. mouth_scale : scale the lip offsets by the
        ratio of mouth widths. match_opening : start from the talker's mean mouth opening.
        margin, fade : the mouth region of ``appearance="mouth"``.

    Returns a :class:`FaceModel` with the talker's parameters: ``render``, ``landmarks`` and
    :func:`core.synthesis.render_frames` draw the target with the talker's ``(p, q)``.
    """
    if appearance not in APPEARANCE_TRANSFERS:
        raise FaceError(f"appearance transfer must be one of {', '.join(APPEARANCE_TRANSFERS)}, "
                        f"got {appearance!r}")
    face = face.for_model(model)
    t0 = np.asarray(face.mean_shape, float)
    L = carried_similarity(model, t0)
    sp = model.shape.pca
    modes = model.shape.modes @ L.T                                   # (k, n_points, 2)
    ratio = 1.0
    if mouth_scale:
        _, lips, (r, l) = mouth_indices(model)
        carried_s0 = model.shape.mean_shape @ L.T
        ratio = float(np.linalg.norm(t0[l] - t0[r]) /
                      max(np.linalg.norm(carried_s0[l] - carried_s0[r]), 1e-12))
        modes[:, lips] *= ratio
    p_m = np.zeros(sp.n_modes)
    if match_opening:
        p_m = opening_match(model, t0, modes)
        t0 = t0 + np.tensordot(p_m, modes, axes=1)
    shape = ShapeModel(PCA(t0.reshape(-1).astype(sp.mean.dtype),
                           modes.reshape(sp.n_modes, -1).astype(sp.components.dtype),
                           sp.eigenvalues.copy(), sp.total_variance, sp.n_samples))
    ap = model.appearance.pca
    comps = ap.components
    if appearance == "mouth":
        w = np.repeat(mouth_weights(model, margin=margin, fade=fade), 3)
        comps = comps * w[None, :].astype(comps.dtype)
    elif appearance == "none":
        comps = np.zeros_like(comps)
    app = AppearanceModel(PCA(np.asarray(face.mean_appearance, ap.mean.dtype).reshape(-1),
                              comps, ap.eigenvalues.copy(), ap.total_variance, ap.n_samples),
                          model.appearance.warp)
    meta = dict(model.metadata)
    meta["displaced"] = {"face": face.name, "appearance": appearance,
                         "mouth_scale": bool(mouth_scale), "mouth_ratio": ratio,
                         "match_opening": bool(match_opening),
                         "opening_offset_sd": float(np.sqrt(np.sum(p_m ** 2 / np.maximum(
                             sp.eigenvalues, 1e-300)))),
                         "carried_scale": float(np.sqrt(abs(np.linalg.det(L)))),
                         "carried_rotation": float(np.arctan2(L[1, 0], L[0, 0]))}
    return FaceModel(shape, app, model.reference, model.triangles, model.scheme, meta)
