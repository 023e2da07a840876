"""Similarity transforms and generalised Procrustes analysis.

Shapes are ``(n_points, 2) float`` arrays, x then y. A :class:`Similarity` maps points as
``y = s R(theta) x + t``; reflections are never produced.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Similarity", "procrustes", "generalised_procrustes", "GPAResult", "normalise_shape"]


@dataclass(frozen=True)
class Similarity:
    """A 2-D similarity transform ``x -> s R(theta) x + t``.

    Attributes
    ----------
    scale : float, > 0.
    rotation : float, radians, counter-clockwise in x-right / y-up terms (in image
        coordinates, with y pointing down, a positive angle turns clockwise on screen).
    tx, ty : float, translation in the target frame's units (pixels for image frames).
    """

    scale: float = 1.0
    rotation: float = 0.0
    tx: float = 0.0
    ty: float = 0.0

    @classmethod
    def identity(cls) -> "Similarity":
        return cls()

    @classmethod
    def from_matrix(cls, m: np.ndarray) -> "Similarity":
        """From a (2, 3) or (3, 3) matrix ``[[a, -b, tx], [b, a, ty]]`` (no shear, no flip)."""
        m = np.asarray(m, dtype=float)
        a, b = m[0, 0], m[1, 0]
        return cls(float(np.hypot(a, b)), float(np.arctan2(b, a)), float(m[0, 2]), float(m[1, 2]))

    @classmethod
    def from_params(cls, params: np.ndarray) -> "Similarity":
        """From Matthews & Baker's ``(a, b, tx, ty)``: ``a = s cos(theta) - 1``, ``b = s sin(theta)``."""
        a, b, tx, ty = (float(v) for v in params)
        return cls(float(np.hypot(1 + a, b)), float(np.arctan2(b, 1 + a)), tx, ty)

    def params(self) -> np.ndarray:
        """(4,) ``(a, b, tx, ty)`` with the identity at zero (Matthews & Baker 2004)."""
        c, s = np.cos(self.rotation), np.sin(self.rotation)
        return np.array([self.scale * c - 1.0, self.scale * s, self.tx, self.ty])

    def matrix(self) -> np.ndarray:
        """(3, 3) homogeneous matrix."""
        c, s = np.cos(self.rotation) * self.scale, np.sin(self.rotation) * self.scale
        return np.array([[c, -s, self.tx], [s, c, self.ty], [0.0, 0.0, 1.0]])

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Transform points ``(..., 2)``; returns the same shape."""
        m = self.matrix()
        pts = np.asarray(points, dtype=float)
        return pts @ m[:2, :2].T + m[:2, 2]

    def inverse(self) -> "Similarity":
        return Similarity.from_matrix(np.linalg.inv(self.matrix()))

    def compose(self, other: "Similarity") -> "Similarity":
        """``self`` after ``other``: ``(self.compose(other)).apply(x) == self.apply(other.apply(x))``."""
        return Similarity.from_matrix(self.matrix() @ other.matrix())

    def to_dict(self) -> dict:
        return {"scale": self.scale, "rotation": self.rotation, "tx": self.tx, "ty": self.ty}


def procrustes(source: np.ndarray, target: np.ndarray, weights: np.ndarray | None = None) -> Similarity:
    """The least-squares similarity mapping ``source`` onto ``target`` (no reflection).

    Parameters
    ----------
    source, target : (n_points, 2) float, corresponding points. NaN points are ignored.
    weights : optional (n_points,) non-negative weights.

    Returns
    -------
    Similarity ``T`` minimising ``sum w_i |T(source_i) - target_i|^2``.
    """
    src = np.asarray(source, dtype=float)
    dst = np.asarray(target, dtype=float)
    if src.shape != dst.shape or src.ndim != 2 or src.shape[1] != 2:
        raise ValueError(f"procrustes needs two (n, 2) arrays of equal shape, got {src.shape} "
                         f"and {dst.shape}")
    w = np.ones(len(src)) if weights is None else np.asarray(weights, dtype=float).copy()
    w[~(np.isfinite(src).all(1) & np.isfinite(dst).all(1))] = 0.0
    if w.sum() <= 0 or np.count_nonzero(w) < 2:
        raise ValueError("procrustes needs at least two finite, weighted point pairs")
    w = w / w.sum()
    src0 = np.where(np.isfinite(src), src, 0.0)
    dst0 = np.where(np.isfinite(dst), dst, 0.0)
    mu_s = w @ src0
    mu_d = w @ dst0
    xs = src0 - mu_s
    xd = dst0 - mu_d
    # Complex-number form: minimise |z_d - c z_s|^2 with c = s e^{i theta} (no reflection).
    zs = xs[:, 0] + 1j * xs[:, 1]
    zd = xd[:, 0] + 1j * xd[:, 1]
    denom = float(np.sum(w * np.abs(zs) ** 2))
    if denom <= 1e-300:
        raise ValueError("procrustes source points are all coincident")
    c = np.sum(w * np.conj(zs) * zd) / denom
    scale, theta = float(np.abs(c)), float(np.angle(c))
    rot = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]]) * scale
    t = mu_d - rot @ mu_s
    return Similarity(scale, theta, float(t[0]), float(t[1]))


def normalise_shape(points: np.ndarray) -> tuple[np.ndarray, Similarity]:
    """Centre a shape at the origin and scale it to unit Frobenius norm.

    Returns the normalised (n_points, 2) shape and the similarity mapping it back onto ``points``.
    """
    pts = np.asarray(points, dtype=float)
    centre = pts.mean(axis=0)
    norm = float(np.linalg.norm(pts - centre))
    if norm == 0:
        raise ValueError("cannot normalise a shape whose points all coincide")
    return (pts - centre) / norm, Similarity(norm, 0.0, float(centre[0]), float(centre[1]))


@dataclass
class GPAResult:
    """Result of :func:`generalised_procrustes`.

    Attributes
    ----------
    mean : (n_points, 2) float, the mean shape: centred, unit Frobenius norm.
    aligned : (n_shapes, n_points, 2) float, every shape in the mean's frame.
    poses : list of Similarity, ``poses[i].apply(aligned[i]) == shapes[i]`` (up to float error).
    n_iter : iterations used.
    converged : whether the mean moved less than ``tol`` in the last iteration.
    """

    mean: np.ndarray
    aligned: np.ndarray
    poses: list[Similarity]
    n_iter: int
    converged: bool


def generalised_procrustes(shapes: np.ndarray, tol: float = 1e-8, max_iter: int = 100) -> GPAResult:
    """Generalised Procrustes analysis: align shapes to their iteratively estimated mean.

    Parameters
    ----------
    shapes : (n_shapes, n_points, 2) float, x then y, any units (pixels).
    tol : stop when the mean shape changes by less than this (Frobenius norm; mean has norm 1).
    max_iter : iteration cap.

    Notes
    -----
    Similarity alignment without reflections (as menpo). The mean is kept centred with unit norm
    and its orientation is pinned to the first shape's, so the result does not drift.
    """
    X = np.asarray(shapes, dtype=float)
    if X.ndim != 3 or X.shape[2] != 2:
        raise ValueError(f"shapes must be (n_shapes, n_points, 2), got {X.shape}")
    if len(X) == 0:
        raise ValueError("generalised Procrustes needs at least one shape")
    reference, _ = normalise_shape(X[0])
    mean = reference
    converged = False
    n_iter = 0
    aligned = np.empty_like(X)
    for n_iter in range(1, max_iter + 1):
        for i, s in enumerate(X):
            aligned[i] = procrustes(s, mean).apply(s)
        new_mean = aligned.mean(axis=0)
        new_mean = procrustes(new_mean, reference).apply(new_mean)
        new_mean, _ = normalise_shape(new_mean)
        delta = float(np.linalg.norm(new_mean - mean))
        mean = new_mean
        if delta < tol:
            converged = True
            break
    poses = []
    for i, s in enumerate(X):
        to_mean = procrustes(s, mean)
        aligned[i] = to_mean.apply(s)
        poses.append(to_mean.inverse())
    return GPAResult(mean=mean, aligned=aligned, poses=poses, n_iter=n_iter, converged=converged)
