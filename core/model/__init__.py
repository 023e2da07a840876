"""Models (paper Section 2, Eq. 1-2): PCA, piecewise-affine warps, the independent shape and
appearance models, and their ``.npz`` file (no pickle).

Takes annotated images (:mod:`core.shape`); gives a :class:`FaceModel` that projects a frame
to ``(pose, p, q)``, renders ``(pose, p, q)`` back to pixels, and saves itself.
"""
from core._lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "pca": ["PCA"],
    "warp": ["DegenerateMeshError", "PiecewiseAffineWarp", "triangle_areas", "triangulate",
             "warp_points"],
    "model_file": ["save_model", "read_model_file", "ModelFile", "ModelFormatError", "FORMAT",
                   "FORMAT_VERSION"],
    "face_model": ["ShapeModel", "AppearanceModel", "FaceModel", "ModelError", "check_shapes",
                   "load_model"],
})
