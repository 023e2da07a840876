"""Principal component analysis for shape (Eq. 1) and appearance (Eq. 2) models.

``x = mean + components.T @ b``: ``components`` are orthonormal rows (the paper's basis shapes
``s_i`` or basis images ``A_i``), ``b`` the parameters (``p`` or ``q``), ``eigenvalues`` the
variance of each parameter over the training set.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PCA"]


@dataclass
class PCA:
    """A linear model ``x = mean + b @ components``.

    Attributes
    ----------
    mean : (d,) float, the mean sample.
    components : (k, d) float, orthonormal rows, most variance first.
    eigenvalues : (k,) float, variance of each parameter (unbiased, over the training samples).
    total_variance : float, the training data's total variance (sum of all eigenvalues).
    n_samples : number of training samples.
    """

    mean: np.ndarray
    components: np.ndarray
    eigenvalues: np.ndarray
    total_variance: float
    n_samples: int

    @property
    def n_modes(self) -> int:
        return int(self.components.shape[0])

    @property
    def dim(self) -> int:
        return int(self.mean.shape[0])

    @property
    def sd(self) -> np.ndarray:
        """(k,) standard deviation of each parameter."""
        return np.sqrt(np.maximum(self.eigenvalues, 0.0))

    @property
    def explained_variance_ratio(self) -> np.ndarray:
        """(k,) fraction of the total variance explained by each mode."""
        if self.total_variance <= 0:
            return np.zeros(self.n_modes)
        return self.eigenvalues / self.total_variance

    @classmethod
    def fit(cls, X: np.ndarray, variance: float = 0.95, max_modes: int | None = None,
            dtype=None) -> "PCA":
        """Fit to samples ``X`` (n_samples, d), keeping modes up to a variance fraction.

        Parameters
        ----------
        X : (n_samples, d) float.
        variance : fraction of the total variance to keep, in (0, 1]. With 1.0 every mode of
            non-negligible variance is kept, so training samples reconstruct exactly.
        max_modes : optional cap on the number of modes.
        dtype : working precision; default float64 for small problems and float32 when
            ``n_samples * d`` is large (appearance models), where the Gram-matrix route keeps
            training on thousands of frames to seconds.

        Notes
        -----
        When ``d > n_samples`` the eigenvectors come from the ``n x n`` Gram matrix (the
        "snapshot" method), otherwise from the ``d x d`` covariance; both are exact.
        """
        X = np.asarray(X)
        if X.ndim != 2 or X.shape[0] < 1:
            raise ValueError(f"PCA needs a (n_samples, d) array, got shape {X.shape}")
        if not 0.0 < variance <= 1.0:
            raise ValueError(f"variance fraction must be in (0, 1], got {variance}")
        if not np.isfinite(X).all():
            raise ValueError("PCA input contains NaN or infinite values")
        n, d = X.shape
        if dtype is None:
            dtype = np.float32 if n * d > 4_000_000 else np.float64
        mean = X.mean(axis=0, dtype=np.float64)
        Xc = (X - mean).astype(dtype, copy=False)
        denom = max(n - 1, 1)
        if d > n:
            gram = Xc @ Xc.T
            evals, evecs = np.linalg.eigh(gram.astype(np.float64))
            evals, evecs = evals[::-1], evecs[:, ::-1]
        else:
            cov = Xc.T @ Xc
            evals, evecs = np.linalg.eigh(cov.astype(np.float64))
            evals, evecs = evals[::-1], evecs[:, ::-1]
        evals = np.maximum(evals, 0.0)
        total = float(evals.sum()) / denom
        tiny = max(evals[0] if len(evals) else 0.0, 1e-300) * 1e-10
        rank = int(np.count_nonzero(evals > tiny))
        k = cls._modes_for(evals[:rank], variance)
        if max_modes is not None:
            k = min(k, int(max_modes))
        k = max(min(k, rank), 0)
        if d > n:
            # Basis images from snapshots: components_i = U_i^T Xc / |.|
            comps = (evecs[:, :k].T.astype(dtype) @ Xc).astype(np.float64)
            comps /= np.linalg.norm(comps, axis=1, keepdims=True)
        else:
            comps = evecs[:, :k].T.copy()
        comps = comps.astype(dtype if dtype == np.float32 else np.float64, copy=False)
        return cls(mean=mean.astype(comps.dtype), components=comps,
                   eigenvalues=(evals[:k] / denom).astype(np.float64), total_variance=total,
                   n_samples=n)

    @staticmethod
    def _modes_for(evals: np.ndarray, variance: float) -> int:
        if len(evals) == 0:
            return 0
        if variance >= 1.0:
            return len(evals)
        cum = np.cumsum(evals) / evals.sum()
        return int(np.searchsorted(cum, variance - 1e-12) + 1)

    def project(self, x: np.ndarray) -> np.ndarray:
        """Parameters of sample(s) ``x`` (..., d) -> (..., k)."""
        return (np.asarray(x) - self.mean) @ self.components.T

    def reconstruct(self, b: np.ndarray) -> np.ndarray:
        """Sample(s) from parameters ``b`` (..., k) -> (..., d)."""
        b = np.asarray(b, dtype=self.components.dtype)
        if b.shape[-1] != self.n_modes:
            raise ValueError(f"expected {self.n_modes} parameters, got {b.shape[-1]}")
        return self.mean + b @ self.components

    def clamp(self, b: np.ndarray, k_sd: float = 2.0) -> np.ndarray:
        """Clip each parameter to ``+-k_sd`` standard deviations (the paper's legal range)."""
        lim = k_sd * self.sd
        return np.clip(np.asarray(b, dtype=float), -lim, lim)

    def truncated(self, n_modes: int) -> "PCA":
        """A copy keeping the first ``n_modes`` modes."""
        n_modes = max(0, min(int(n_modes), self.n_modes))
        return PCA(self.mean, self.components[:n_modes].copy(), self.eigenvalues[:n_modes].copy(),
                   self.total_variance, self.n_samples)
