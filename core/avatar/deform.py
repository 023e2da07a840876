"""Scattered-data interpolation of landmark displacements over the mesh (paper Eq. 6-7).

The constrained vertices ``p_i`` (one per landmark) move by known displacements
``u_i = p_i - p_i(0)`` (Eq. 6); every vertex ``p`` moves by the radial basis function
interpolant ``f(p) = sum_i c_i phi(||p - p_i(0)||)`` (Eq. 7) with ``phi(r) = exp(-r / 64)``
(Pighin et al. 1998) and ``c = Phi^-1 u``, ``Phi_ik = phi(||p_i(0) - p_k(0)||)``.

Units of r
----------
Pighin et al. measured r in the units of their face model, whose face spans a few hundred
units, so that the fall-off length of 64 is a fraction (~1/4) of the face: a displaced landmark
pulls the vertices around it (a mouth corner drags the cheek beside it) but not the far side of
the face. Here r is measured in **the shape model's reference-frame pixels**: the mesh,
adapted to the talker, is scaled to the model's pixels (``FaceModel.reference``, whose face is
``metadata["resolution"]`` px wide, the talker's native face width) and distances are 3-D
(x, y and the generic depth, all in those pixels). ``length`` changes the 64;
``bench/bench_avatar.py --plot`` measures its effect (``docs/screenshots/avatar/rbf_scale_*.png``).

Cost: ``Phi`` is factorised once (Cholesky: the exponential kernel is positive definite for
distinct points) and folded into ``W = Phi(vertices, p(0)) Phi^-1`` (n_vertices, n_points),
so a frame is one product ``W @ u`` (``(468, 68) @ (68, 3)``), and a batch of frames one
``(468, 68) @ (68, 3 n_frames)`` product.
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import cho_factor, cho_solve

__all__ = ["RBFDeformer", "phi", "PIGHIN_LENGTH"]

#: the fall-off length of phi(r) = exp(-r / 64) (Pighin et al. 1998), reference-frame pixels.
PIGHIN_LENGTH = 64.0


def phi(r: np.ndarray, length: float = PIGHIN_LENGTH) -> np.ndarray:
    """The basis function ``exp(-r / length)`` of distances ``r`` (any shape, pixels)."""
    return np.exp(-np.asarray(r, float) / float(length))


def _distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = a[:, None, :] - b[None, :, :]
    return np.sqrt(np.einsum("ijk,ijk->ij", d, d))


class RBFDeformer:
    """Eq. 7 precomputed for one mesh and its constrained vertices.

    Parameters
    ----------
    vertices : (n_vertices, 3) float, the mesh at rest p(0), pixels.
    constrained : (n_points,) int, the vertex of each landmark (distinct).
    length : the fall-off length of phi, pixels (default 64).

    Attributes
    ----------
    centres : (n_points, 3) float64, p_i(0). weights : (n_vertices, n_points) float64, ``W``;
    its rows at the constrained vertices are exactly the identity's.
    """

    def __init__(self, vertices, constrained, length: float = PIGHIN_LENGTH):
        V = np.asarray(vertices, dtype=np.float64)
        idx = np.asarray(constrained, dtype=np.intp)
        if V.ndim != 2 or V.shape[1] != 3:
            raise ValueError(f"vertices must be (n, 3); got {V.shape}")
        if len(np.unique(idx)) != len(idx):
            raise ValueError("constrained vertices must be distinct (one vertex per landmark)")
        if not length > 0:
            raise ValueError(f"length must be > 0, got {length}")
        self.length = float(length)
        self.constrained = idx
        self.centres = V[idx].copy()
        self.rest = V.copy()
        Phi = phi(_distances(self.centres, self.centres), self.length)
        self._factor = cho_factor(Phi, lower=True)
        self.condition = float(np.linalg.cond(Phi))
        K = phi(_distances(V, self.centres), self.length)             # (n_vertices, n_points)
        W = cho_solve(self._factor, K.T).T                              # K Phi^-1 (Phi symmetric)
        W[idx] = np.eye(len(idx))                                       # exact at the p_i
        self.weights = np.ascontiguousarray(W)
        self._w32 = self.weights.astype(np.float32)

    @property
    def n_points(self) -> int:
        return int(len(self.constrained))

    def coefficients(self, u) -> np.ndarray:
        """``c = Phi^-1 u``: (n_points, d) for displacements ``u`` (n_points, d)."""
        return cho_solve(self._factor, np.asarray(u, float))

    def evaluate(self, points, c) -> np.ndarray:
        """Eq. 7 evaluated directly: ``f(p) = sum_i c_i phi(||p - p_i(0)||)`` at ``points``
        (m, 3) for coefficients ``c`` (n_points, d): (m, d)."""
        return phi(_distances(np.asarray(points, float), self.centres), self.length) @ c

    def displacements(self, u) -> np.ndarray:
        """Every vertex's displacement (n_vertices, d) for ``u`` (n_points, d): ``W @ u``."""
        return self.weights @ np.asarray(u, dtype=np.float64)

    def deform(self, u, out: np.ndarray | None = None) -> np.ndarray:
        """The mesh ``p(0) + W u`` (n_vertices, 3) float32 for landmark displacements ``u``
        ((n_points, 2) x, y or (n_points, 3), pixels); the per-frame call (one product)."""
        u = np.asarray(u, dtype=np.float32)
        d = self._w32 @ u
        if out is None:
            out = self.rest.astype(np.float32)
        else:
            out[:] = self.rest
        out[:, : d.shape[1]] += d
        return out

    def deform_many(self, U) -> np.ndarray:
        """Meshes (n_frames, n_vertices, 3) float32 for ``U`` (n_frames, n_points, d)."""
        U = np.asarray(U, dtype=np.float32)
        n, k, d = U.shape
        D = (self._w32 @ U.transpose(1, 0, 2).reshape(k, n * d)).reshape(-1, n, d)
        out = np.repeat(self.rest.astype(np.float32)[None], n, axis=0)
        out[:, :, :d] += D.transpose(1, 0, 2)
        return out
