"""The dynamic texture map: each frame's appearance image (Eq. 2, in the shape-normalised
reference frame) as the mesh's texture.

The appearance model has values only inside the mean shape's mesh (``warp.mask``); texels
outside it take the value of the nearest texel inside (precomputed once), so a triangle that
straddles the mean shape's outline never samples black. Vertices farther out fade to the skin
tone in the renderer (``AdaptedMesh.inside``).
"""
from __future__ import annotations

import numpy as np
from scipy.ndimage import distance_transform_edt

__all__ = ["DynamicTexture"]


class DynamicTexture:
    """Texture images of appearance parameters for one face model.

    Parameters
    ----------
    model : :class:`core.model.FaceModel`.

    Attributes
    ----------
    size : (h, w) of the reference frame (the texture). nearest : (h * w,) intp, for each
    texel the index (mask order) of the nearest appearance pixel.
    """

    def __init__(self, model):
        warp = model.appearance.warp
        self.size = tuple(int(v) for v in warp.shape)
        pca = model.appearance.pca
        self.n_modes = int(pca.n_modes)
        # float32 C-contiguous copies: the per-frame product is ~7x faster than float64
        self._mean = np.ascontiguousarray(pca.mean, np.float32)
        self._basis = np.ascontiguousarray(pca.components, np.float32)
        h, w = self.size
        index = np.full(h * w, -1, np.intp)
        flat = (warp.pixels[:, 1].astype(np.intp) * w + warp.pixels[:, 0].astype(np.intp))
        index[flat] = np.arange(len(flat))
        _, (iy, ix) = distance_transform_edt(~warp.mask, return_indices=True)
        self.nearest = index[(iy * w + ix).ravel()]
        if (self.nearest < 0).any():
            raise ValueError("the appearance mask is empty")

    def image(self, q=None) -> np.ndarray:
        """(h, w, 3) float32 RGB in [0, 1] for appearance parameters ``q`` (l,) (None: mean)."""
        return self.from_values(self.values(q))

    def values(self, q=None) -> np.ndarray:
        """Appearance pixels (n_pix, 3) float32 of ``q`` (Eq. 2), in mask order."""
        if q is None:
            return self._mean.reshape(-1, 3)
        q = np.asarray(q, np.float32)
        if q.shape != (self.n_modes,):
            raise ValueError(f"expected {self.n_modes} appearance parameters, got {q.shape}")
        return (self._mean + q @ self._basis).reshape(-1, 3)

    def from_values(self, values: np.ndarray) -> np.ndarray:
        """(h, w, 3) float32 from appearance pixels ``values`` (n_pix, 3), clipped to [0, 1]."""
        out = np.asarray(values, np.float32)[self.nearest].reshape(self.size + (3,))
        return np.clip(out, 0.0, 1.0, out=out)

    def images(self, Q) -> np.ndarray:
        """(n, h, w, 3) float32 for appearance parameters ``Q`` (n, l) (one product)."""
        Q = np.atleast_2d(np.asarray(Q, np.float32))
        vals = (self._mean + Q @ self._basis).reshape(len(Q), -1, 3)
        return np.clip(vals[:, self.nearest].reshape((len(vals),) + self.size + (3,)), 0.0, 1.0)
