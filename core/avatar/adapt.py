"""The generic mesh adapted to a talker's face model: the default position p(0) of Eq. 6, the
Eq. 7 deformer, and each vertex's texture coordinates in the appearance frame.

Adapting (:func:`adapt_mesh`):

1. the generic mesh (x, y up, z to the viewer) is turned to image orientation (y down) and,
   because a frontal generic face need not match the talker's camera height, tilted by the
   pitch (within +-30 degrees) that best fits the next step;
2. a similarity from the constrained vertices' x, y to the model's mean shape in the
   reference frame (``FaceModel.reference_points``, pixels) places and scales it; depth is
   scaled alike (2.5D: the shape model has none, so depth stays the generic mesh's);
3. Eq. 7 moves the constrained vertices exactly onto the mean landmarks (the residual of the
   similarity), dragging the rest along: that is p(0), the mesh "adapted to the mean shape".

Animating: a frame's shape parameters ``p`` give landmarks ``L(p)`` in the reference frame
(Eq. 1); the constrained displacements are ``u = L(p) - L(mean)`` (Eq. 6, z = 0) and every
vertex moves by ``W u`` (Eq. 7, :class:`core.avatar.deform.RBFDeformer`).

Texture (dynamic texture map): a vertex's texture coordinate is its p(0) position in the
reference frame, i.e. where it falls on the mean shape, so the appearance image of each frame
(Eq. 2, shape-normalised) is that frame's texture. ``inside`` weights fade from 1 inside the
mean shape's mesh (``FADE_IN_PX`` from its outline) to 0 just outside it (``FADE_OUT_PX``);
there the renderer shows a skin tone (the median of the mean appearance's outermost 3 px), so
the sides of the face, which the 2D model never saw, are skin and not smeared border texels.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import distance_transform_edt, map_coordinates
from scipy.optimize import minimize_scalar

from core.avatar.correspondence import (Correspondence, CorrespondenceError,
                                        check_correspondence, correspondence_for)
from core.avatar.deform import PIGHIN_LENGTH, RBFDeformer
from core.avatar.mesh import FaceMesh, canonical_mesh
from core.shape.align import Similarity, procrustes
from core.shape.landmarks import scheme_for_point_count

__all__ = ["AdaptedMesh", "adapt_mesh", "model_scheme", "FADE_IN_PX", "FADE_OUT_PX"]

#: the texture fades into the skin tone from this far inside the mean shape's outline (px)...
FADE_IN_PX = 2.0
#: ... to this far outside it (px); texels outside are the nearest inside texel's.
FADE_OUT_PX = 2.0


def model_scheme(model):
    """The model's landmark scheme (its own, else the built-in one with as many points)."""
    scheme = model.scheme or scheme_for_point_count(model.n_points)
    if scheme is None:
        raise ValueError(f"the model has {model.n_points} points and no scheme: the avatar needs "
                         "a scheme with a mesh correspondence (ibug68 or mouth38)")
    return scheme


@dataclass(eq=False)
class AdaptedMesh:
    """The mesh of one talker.

    Attributes
    ----------
    rest : (n_vertices, 3) float64, p(0) in reference-frame pixels (x right, y down, z to the
        viewer). generic : (n_vertices, 3) the similarity-aligned generic mesh before Eq. 7.
    triangles : (n_tri, 3) intp. constrained : (n_points,) intp.
    texcoords : (n_vertices, 2) float64, reference-frame pixels (x, y) of each vertex's texel.
    inside : (n_vertices,) float32 in [0, 1], 1 on the mean shape, 0 outside it.
    mean_landmarks : (n_points, 2) the mean shape in reference pixels.
    deformer : the Eq. 7 deformer built on p(0). similarity, pitch : the fit of step 1-2
    (pitch in degrees), residual : its RMS residual, pixels. skin : (3,) float RGB in [0, 1].
    """

    rest: np.ndarray
    generic: np.ndarray
    triangles: np.ndarray
    constrained: np.ndarray
    texcoords: np.ndarray
    inside: np.ndarray
    mean_landmarks: np.ndarray
    deformer: RBFDeformer
    similarity: Similarity
    pitch: float
    residual: float
    skin: np.ndarray
    texture_size: tuple[int, int]
    correspondence: Correspondence
    mesh: FaceMesh
    reference: Similarity

    @property
    def n_vertices(self) -> int:
        return int(len(self.rest))

    @property
    def pivot(self) -> np.ndarray:
        """(3,) a natural centre to turn the head about: the constrained vertices' centroid in
        x, y, and the mesh's mean depth."""
        c = self.rest[self.constrained].mean(axis=0)
        return np.array([c[0], c[1], float(self.rest[:, 2].mean())])

    def landmarks(self, shape_params) -> np.ndarray:
        """Reference-frame landmarks (n_frames, n_points, 2) of shape parameters (n_frames, k)."""
        P = np.atleast_2d(np.asarray(shape_params, float))
        return self._mean_model + np.einsum("fk,kpd->fpd", P, self._modes)

    def vertices(self, shape_params) -> np.ndarray:
        """Deformed meshes (n_frames, n_vertices, 3) float32 for ``shape_params`` (n_frames, k)
        (Eq. 6-7; one matrix product for all frames)."""
        L = self.landmarks(shape_params)
        return self.deformer.deform_many(L - self.mean_landmarks[None])

    def _bind(self, model) -> None:
        ref = model.reference
        M = ref.matrix()[:2, :2]
        self._mean_model = ref.apply(model.shape.mean_shape)[None]
        self._modes = np.einsum("kpd,ed->kpe", model.shape.modes, M)


def _image_oriented(v: np.ndarray, pitch_deg: float) -> np.ndarray:
    """Mesh (y up) -> (x, y down, z to the viewer), tilted by ``pitch_deg`` (nose up +)."""
    b = np.radians(pitch_deg)
    y, z = v[:, 1] * np.cos(b) - v[:, 2] * np.sin(b), v[:, 1] * np.sin(b) + v[:, 2] * np.cos(b)
    return np.c_[v[:, 0], -y, z]


def _fit(v: np.ndarray, idx: np.ndarray, target: np.ndarray, pitch: float):
    w = _image_oriented(v, pitch)
    sim = procrustes(w[idx, :2], target)
    res = sim.apply(w[idx, :2]) - target
    return sim, w, float(np.sqrt((res ** 2).sum(axis=1).mean()))


def adapt_mesh(model, correspondence: Correspondence | None = None, mesh: FaceMesh | None = None,
               *, length: float = PIGHIN_LENGTH, fit_pitch: bool = True,
               fade: tuple[float, float] = (FADE_IN_PX, FADE_OUT_PX)) -> AdaptedMesh:
    """Adapt ``mesh`` (default the canonical one) to ``model`` (a :class:`core.model.FaceModel`)
    through ``correspondence`` (default the shipped one of the model's scheme); see the module
    docstring. ``length``: Eq. 7's fall-off length in reference pixels."""
    mesh = canonical_mesh() if mesh is None else mesh
    scheme = model_scheme(model)
    if correspondence is None:
        corr = correspondence_for(scheme, mesh)
    else:
        corr = correspondence
        if corr.scheme != scheme.name:
            raise CorrespondenceError(f"the correspondence is for scheme {corr.scheme!r}, the "
                                      f"model uses {scheme.name!r}")
        check_correspondence(corr, mesh, scheme, origin="the given correspondence")
    idx = corr.vertices
    target = model.reference_points
    V = mesh.vertices
    pitch = 0.0
    if fit_pitch:
        r = minimize_scalar(lambda a: _fit(V, idx, target, a)[2], bounds=(-30.0, 30.0),
                            method="bounded", options={"xatol": 0.05})
        pitch = float(r.x)
    sim, w, resid = _fit(V, idx, target, pitch)
    generic = np.c_[sim.apply(w[:, :2]), w[:, 2] * sim.scale]
    generic[:, 2] -= generic[idx, 2].mean()
    fit = RBFDeformer(generic, idx, length)
    rest = generic.copy()
    rest[:, :2] += fit.displacements(target - generic[idx, :2])
    rest[idx, :2] = target
    deformer = RBFDeformer(rest, idx, length)
    # texture: where each vertex falls on the mean shape, and how far outside it
    warp = model.appearance.warp
    h, w_ = warp.shape
    tex = rest[:, :2].copy()
    signed = distance_transform_edt(warp.mask) - distance_transform_edt(~warp.mask)
    d = map_coordinates(signed, [tex[:, 1], tex[:, 0]], order=1, mode="nearest")
    outside = (tex[:, 0] < 0) | (tex[:, 1] < 0) | (tex[:, 0] > w_ - 1) | (tex[:, 1] > h - 1)
    d = np.where(outside, -np.inf, d)
    f_in, f_out = (float(v) for v in fade)
    inside = np.clip((d + f_out) / max(f_in + f_out, 1e-9), 0.0, 1.0).astype(np.float32)
    mean_app = model.appearance.instance(None)
    border = distance_transform_edt(warp.mask)[warp.mask] <= 3
    skin = np.median(mean_app[border], axis=0).astype(np.float32)
    out = AdaptedMesh(rest, generic, mesh.triangles, idx, tex, inside, target.copy(), deformer,
                      sim, pitch, resid, skin, (h, w_), corr, mesh, model.reference)
    out._bind(model)
    return out
