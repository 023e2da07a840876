"""Independent shape and appearance models (paper Section 2, Eq. 1 and Eq. 2).

Frames of reference
-------------------
* image frame: pixels of a video frame or photo, ``(n_points, 2)`` x then y.
* model frame: Procrustes-aligned shapes, centred, the mean with unit Frobenius norm. The
  shape model (Eq. 1) lives here: ``s = s0 + sum_i s_i p_i``. A :class:`~core.shape.Similarity`
  ``pose`` maps the model frame to the image frame (scale in pixels per model unit).
* reference frame: the base shape ``s0`` scaled to pixels (``FaceModel.reference``), where the
  appearance (Eq. 2, ``A = A0 + sum_i A_i q_i``, RGB in [0, 1]) is sampled, pixel by pixel inside
  the base-shape mask.

The face model keeps shape and appearance **independent** (not Cootes' combined model): the
paper finds independent models the most dynamically realistic.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from core.media.progress import CancelFn, ProgressFn, Reporter
from core.model.model_file import read_model_file, save_model
from core.model.pca import PCA
from core.model.warp import PiecewiseAffineWarp, triangulate
from core.shape.align import Similarity, generalised_procrustes, procrustes
from core.shape.landmarks import Scheme

__all__ = ["ShapeModel", "AppearanceModel", "FaceModel", "ModelError", "check_shapes", "load_model"]


class ModelError(ValueError):
    """Training data or parameters the model cannot accept (message says what and where)."""


def check_shapes(shapes: Sequence[np.ndarray], n_points: int | None = None,
                 names: Sequence[str] | None = None) -> np.ndarray:
    """Stack shapes into ``(n_shapes, n_points, 2)``, refusing mismatched point counts or NaN."""
    if len(shapes) == 0:
        raise ModelError("no annotated shapes to train on")
    out = []
    for i, s in enumerate(shapes):
        s = np.asarray(s, dtype=float)
        who = names[i] if names is not None else f"shape {i}"
        if s.ndim != 2 or s.shape[1] != 2:
            raise ModelError(f"{who}: expected (n_points, 2) landmarks, got shape {s.shape}")
        n_points = s.shape[0] if n_points is None else n_points
        if s.shape[0] != n_points:
            raise ModelError(f"{who} has {s.shape[0]} points, expected {n_points}")
        if not np.isfinite(s).all():
            raise ModelError(f"{who} has missing (NaN) points; a model needs every point")
        out.append(s)
    return np.stack(out)


def _to_tangent(aligned: np.ndarray, mean: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Project aligned shapes (n, n_points, 2) into the tangent space of the unit-norm ``mean``.

    Each shape is scaled so that its dot product with the mean is 1 (Cootes & Taylor): this
    removes the non-linearity Procrustes scaling adds, so linear deformations stay linear.
    Returns the tangent-space shapes and the scale factors removed (n,).
    """
    c = np.einsum("ijk,jk->i", aligned, mean)
    return aligned / c[:, None, None], c


@dataclass
class ShapeModel:
    """Point distribution model, Eq. 1, on Procrustes-aligned shapes in the tangent space.

    Attributes
    ----------
    pca : PCA over flattened model-frame shapes ``(x1, y1, ..., xn, yn)``.
    mean_shape : (n_points, 2) float, ``s0`` in the model frame (centred, unit norm).
    """

    pca: PCA

    @property
    def mean_shape(self) -> np.ndarray:
        return self.pca.mean.reshape(-1, 2).astype(float)

    @property
    def n_points(self) -> int:
        return self.pca.dim // 2

    @property
    def n_modes(self) -> int:
        return self.pca.n_modes

    @property
    def modes(self) -> np.ndarray:
        """(k, n_points, 2) basis shapes ``s_i``."""
        return self.pca.components.reshape(self.n_modes, -1, 2)

    @classmethod
    def train(cls, shapes: np.ndarray, variance: float = 0.95,
              max_modes: int | None = None) -> tuple["ShapeModel", list[Similarity]]:
        """Align ``shapes`` (n_shapes, n_points, 2, pixels) by GPA and fit Eq. 1 in the tangent space.

        Returns the model and each training shape's pose (model frame -> image frame).
        """
        gpa = generalised_procrustes(shapes)
        tangent, scales = _to_tangent(gpa.aligned, gpa.mean)
        pca = PCA.fit(tangent.reshape(len(shapes), -1), variance=variance,
                      max_modes=max_modes, dtype=np.float64)
        poses = [pose.compose(Similarity(float(c))) for pose, c in zip(gpa.poses, scales)]
        return cls(pca), poses

    def project(self, points: np.ndarray) -> tuple[Similarity, np.ndarray]:
        """Image shape ``points`` (n_points, 2) -> (pose, p). ``pose`` maps model -> image."""
        points = np.asarray(points, dtype=float)
        if points.shape != (self.n_points, 2):
            raise ModelError(f"shape has {len(points)} points, the model has {self.n_points}")
        to_model = procrustes(points, self.mean_shape)
        tangent, scale = _to_tangent(to_model.apply(points)[None], self.mean_shape)
        p = self.pca.project(tangent[0].ravel())
        return to_model.inverse().compose(Similarity(float(scale[0]))), p

    def instance(self, p: np.ndarray | None = None) -> np.ndarray:
        """Model-frame shape (n_points, 2) for parameters ``p`` (k,) (the mean for None)."""
        if p is None:
            return self.mean_shape.copy()
        return self.pca.reconstruct(np.asarray(p, dtype=float)).reshape(-1, 2)


@dataclass
class AppearanceModel:
    """Shape-free appearance model, Eq. 2, over RGB pixels inside the base-shape mask.

    Attributes
    ----------
    pca : PCA over flattened ``(n_pixels, 3)`` RGB samples in [0, 1].
    warp : PiecewiseAffineWarp of the reference frame (base shape in pixels).
    """

    pca: PCA
    warp: PiecewiseAffineWarp

    @property
    def n_modes(self) -> int:
        return self.pca.n_modes

    @property
    def n_pixels(self) -> int:
        return self.warp.n_pixels

    def sample(self, image: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Shape-free patch of ``image`` (H, W, 3) uint8 under ``points``: (n_pixels * 3,) in [0, 1]."""
        vals = self.warp.to_base(_rgb(image), points)
        return (vals.reshape(-1) * np.float32(1.0 / 255.0)).astype(np.float32, copy=False)

    def project(self, image: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Appearance parameters ``q`` (l,) of ``image`` under the image shape ``points``."""
        return self.pca.project(self.sample(image, points)).astype(float)

    def instance(self, q: np.ndarray | None = None) -> np.ndarray:
        """(n_pixels, 3) float32 RGB in [0, 1] for parameters ``q`` (the mean for None)."""
        vals = self.pca.mean if q is None else self.pca.reconstruct(q)
        return vals.reshape(-1, 3)

    def instance_image(self, q: np.ndarray | None = None) -> np.ndarray:
        """Reference-frame image (h, w, 3) float32, zero outside the mask."""
        img = np.zeros(self.warp.mask.shape + (3,), np.float32)
        img[self.warp.mask] = self.instance(q)
        return img


@dataclass
class FaceModel:
    """Shape and appearance models trained on the same frames, combined independently.

    Attributes
    ----------
    shape : ShapeModel (Eq. 1).
    appearance : AppearanceModel (Eq. 2).
    reference : Similarity mapping the model frame to the reference frame (pixels).
    triangles : (n_tri, 3) int triangulation of the base shape.
    scheme : the landmark scheme, or None.
    metadata : provenance and settings (JSON-serialisable).
    """

    shape: ShapeModel
    appearance: AppearanceModel
    reference: Similarity
    triangles: np.ndarray
    scheme: Scheme | None = None
    metadata: dict = field(default_factory=dict)

    @property
    def n_points(self) -> int:
        return self.shape.n_points

    @property
    def reference_points(self) -> np.ndarray:
        """(n_points, 2) base shape in reference-frame pixels."""
        return self.reference.apply(self.shape.mean_shape)

    @classmethod
    def train(cls, images: Sequence[np.ndarray], shapes: Sequence[np.ndarray], *,
              scheme: Scheme | None = None, shape_variance: float = 0.95,
              appearance_variance: float = 0.95, max_shape_modes: int | None = None,
              max_appearance_modes: int | None = None, resolution: float | None = None,
              margin: int = 2, names: Sequence[str] | None = None,
              progress: ProgressFn | None = None, cancel: CancelFn | None = None,
              provenance: dict | None = None) -> "FaceModel":
        """Train from images (H, W, 3) uint8 RGB (or grey) and their image-frame shapes.

        Parameters
        ----------
        resolution : width in pixels of the base shape in the reference frame; default the
            median width of the training shapes, so appearance keeps the native resolution.
        progress, cancel : see :mod:`core.media.progress`; cancelling raises ``Cancelled``.
        """
        rep = Reporter(progress, cancel)
        if len(images) != len(shapes):
            raise ModelError(f"{len(images)} images but {len(shapes)} shapes")
        n_expected = scheme.n_points if scheme is not None else None
        X = check_shapes(shapes, n_expected, names)
        rep.step(0.0, "aligning shapes")
        shape_model, poses = ShapeModel.train(X, shape_variance, max_shape_modes)
        mean = shape_model.mean_shape
        if resolution is None:
            widths = [np.ptp(s[:, 0]) for s in X]
            resolution = float(np.median(widths))
        if not resolution or resolution <= 0:
            raise ModelError(f"reference resolution must be positive, got {resolution}")
        scale = resolution / float(np.ptp(mean[:, 0]))
        lo = mean.min(axis=0) * scale
        ref = Similarity(scale, 0.0, float(margin - lo[0]), float(margin - lo[1]))
        ref_pts = ref.apply(mean)
        given = None if scheme is None else scheme.triangles
        tris = triangulate(ref_pts, None if given is None else np.asarray(given))
        size = (int(np.ceil(ref_pts[:, 1].max())) + margin + 1,
                int(np.ceil(ref_pts[:, 0].max())) + margin + 1)
        warp = PiecewiseAffineWarp(ref_pts, tris, size)
        samples = np.empty((len(X), warp.n_pixels * 3), np.float32)
        app = AppearanceModel(PCA(np.zeros(1), np.zeros((0, 1)), np.zeros(0), 0.0, 0), warp)
        for i, (img, s) in enumerate(zip(images, X)):
            if i % 16 == 0:
                rep.step(0.05 + 0.75 * i / len(X), f"sampling appearance {i + 1}/{len(X)}")
            samples[i] = app.sample(img, s)
        rep.step(0.8, "appearance PCA")
        app.pca = PCA.fit(samples, variance=appearance_variance, max_modes=max_appearance_modes)
        meta = {
            "scheme": None if scheme is None else scheme.name,
            "n_frames": len(X),
            "shape_variance_fraction": shape_variance,
            "appearance_variance_fraction": appearance_variance,
            "shape_explained": shape_model.pca.explained_variance_ratio.tolist(),
            "appearance_explained": app.pca.explained_variance_ratio.tolist(),
            "resolution": resolution,
            "n_pixels": warp.n_pixels,
            "training_poses": [p.to_dict() for p in poses],
            "provenance": provenance or {},
        }
        if names is not None:
            meta["frames"] = list(names)
        rep.step(1.0, "done")
        return cls(shape_model, app, ref, tris, scheme, meta)

    # --- Eq. 1-2 in both directions ------------------------------------------------------
    def project(self, image: np.ndarray, points: np.ndarray) -> tuple[Similarity, np.ndarray, np.ndarray]:
        """Image and its image-frame shape -> (pose, p, q)."""
        pose, p = self.shape.project(points)
        q = self.appearance.project(image, points)
        return pose, p, q

    def instance(self, p: np.ndarray | None = None, q: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
        """(landmarks (n_points, 2) in reference-frame pixels, appearance (h, w, 3) float32)."""
        return (self.reference.apply(self.shape.instance(p)),
                self.appearance.instance_image(q))

    def landmarks(self, pose: Similarity, p: np.ndarray | None = None) -> np.ndarray:
        """Image-frame landmarks (n_points, 2) for ``pose`` and shape parameters ``p``."""
        return pose.apply(self.shape.instance(p))

    def render(self, pose: Similarity, p: np.ndarray | None = None, q: np.ndarray | None = None,
               background: np.ndarray | None = None, out_shape: tuple[int, int] | None = None
               ) -> np.ndarray:
        """Synthesise the face: warp appearance ``q`` onto the shape ``p`` placed by ``pose``.

        Returns an (H, W, 3) uint8 image: ``background`` (uint8 RGB) outside the face, black
        without one. ``out_shape`` (H, W) defaults to the background's or the shape's extent.
        """
        pts = self.landmarks(pose, p)
        if background is not None:
            out_shape = background.shape[:2]
            bg = _rgb(background).astype(np.float32) * np.float32(1 / 255)
        else:
            if out_shape is None:
                hi = np.nanmax(pts, axis=0) if np.isfinite(pts).any() else np.zeros(2)
                out_shape = (int(np.ceil(hi[1])) + 3, int(np.ceil(hi[0])) + 3)
            bg = None
        img, _ = self.appearance.warp.from_base(self.appearance.instance(q), pts, out_shape,
                                                background=bg)
        return (np.clip(img, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)

    def summary(self) -> dict:
        """Modes kept and variance explained per mode, for reports and ``--json``."""
        return {
            "scheme": self.metadata.get("scheme"),
            "n_points": self.n_points, "n_frames": self.metadata.get("n_frames"),
            "n_triangles": int(len(self.triangles)), "n_pixels": self.appearance.n_pixels,
            "shape_modes": self.shape.n_modes, "appearance_modes": self.appearance.n_modes,
            "shape_explained": [round(v, 6) for v in self.shape.pca.explained_variance_ratio],
            "appearance_explained": [round(v, 6) for v in
                                     self.appearance.pca.explained_variance_ratio],
        }

    def save(self, path) -> None:
        """Write the model to ``path`` (:mod:`core.model.model_file`, atomic, no pickle)."""
        save_model(self, path)

    @staticmethod
    def load(path) -> "FaceModel":
        """Read a model written by :meth:`save`; :class:`ModelFormatError` names the file."""
        f = read_model_file(path)
        return FaceModel(ShapeModel(f.shape), AppearanceModel(f.appearance, f.warp), f.reference,
                         f.triangles, f.scheme, f.metadata)


def load_model(path) -> FaceModel:
    """:meth:`FaceModel.load` as a function."""
    return FaceModel.load(path)


def _rgb(image: np.ndarray) -> np.ndarray:
    """(H, W, 3) view of a grey or RGB(A) image; float images are taken as [0, 1]."""
    image = np.asarray(image)
    if image.dtype.kind == "f":
        image = np.clip(image * 255.0, 0, 255).astype(np.float32)
    elif image.dtype != np.uint8:
        image = image.astype(np.float32)
    if image.ndim == 2:
        return np.repeat(image[:, :, None], 3, axis=2)
    if image.ndim == 3 and image.shape[2] == 4:
        return image[:, :, :3]
    if image.ndim == 3 and image.shape[2] == 3:
        return image
    raise ModelError(f"expected a grey, RGB or RGBA image, got an array of shape {image.shape}")
