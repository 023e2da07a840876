"""Fitting a model to an image: inverse-compositional AAM search (project-out, simultaneous,
alternating; Matthews & Baker 2004) with its precomputation per pyramid level, and BLAS
pinned to one thread for per-frame code.

Takes a :class:`core.model.FaceModel`, an image and a start shape; gives a :class:`FitResult`
(landmarks, parameters, residual).
"""
from core._lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "blas": ["single_threaded_blas", "pin_process"],
    "basis": ["LUMA", "FitLevel", "similarity_basis", "extend_outside", "pyramid_images", "mv",
              "vm"],
    "fitter": ["AAMFitter", "FitResult", "fit_error", "ALGORITHMS"],
})
