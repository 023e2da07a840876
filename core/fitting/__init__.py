"""Fitting a model to an image: inverse-compositional AAM search (project-out, simultaneous,
alternating; Matthews & Baker 2004) with its precomputation per pyramid level, and BLAS
pinned to one thread for per-frame code.

Takes a :class:`core.model.FaceModel`, an image and a start shape; gives a :class:`FitResult`
(landmarks, parameters, residual).
"""
from core.fitting.blas import single_threaded_blas, pin_process
from core.fitting.basis import (LUMA, FitLevel, similarity_basis, extend_outside, pyramid_images,
                                mv, vm)
from core.fitting.fitter import AAMFitter, FitResult, fit_error, ALGORITHMS

__all__ = ["single_threaded_blas", "pin_process", "LUMA", "FitLevel", "similarity_basis",
           "extend_outside", "pyramid_images", "mv", "vm", "AAMFitter", "FitResult", "fit_error",
           "ALGORITHMS"]
