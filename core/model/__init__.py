"""Models (paper Section 2, Eq. 1-2): PCA, piecewise-affine warps, the independent shape and
appearance models, and their ``.npz`` file (no pickle).

Takes annotated images (:mod:`core.shape`); gives a :class:`FaceModel` that projects a frame
to ``(pose, p, q)``, renders ``(pose, p, q)`` back to pixels, and saves itself.
"""
from core.model.pca import PCA
from core.model.warp import (DegenerateMeshError, PiecewiseAffineWarp, triangle_areas, triangulate,
                             warp_points)
from core.model.model_file import (save_model, read_model_file, ModelFile, ModelFormatError,
                                   FORMAT, FORMAT_VERSION)
from core.model.face_model import (ShapeModel, AppearanceModel, FaceModel, ModelError,
                                   check_shapes, load_model)

__all__ = ["PCA", "DegenerateMeshError", "PiecewiseAffineWarp", "triangle_areas", "triangulate",
           "warp_points", "save_model", "read_model_file", "ModelFile", "ModelFormatError",
           "FORMAT", "FORMAT_VERSION", "ShapeModel", "AppearanceModel", "FaceModel", "ModelError",
           "check_shapes", "load_model"]
