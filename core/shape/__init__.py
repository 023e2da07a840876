"""Shapes: landmark schemes (``ibug68``, ``mouth38``), landmark files (iBUG ``.pts``, LJSON,
CSV), similarity transforms and Procrustes alignment, annotated image folders, and a first
shape without a model (Haar face boxes, the scheme's template placed in a box).

Takes landmark files and images; gives ``points : (n_points, 2) float, x then y, pixels`` with
the scheme that names them. Stands on :mod:`core.media`.
"""
from core._lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "landmarks": ["Contour", "Scheme", "SchemeError", "ibug68", "mouth38", "get_scheme",
                  "load_scheme", "BUILTIN_SCHEMES", "scheme_for_point_count"],
    "formats": ["LANDMARK_EXTENSIONS", "LandmarkFormatError", "LandmarkGroup",
                "check_point_count", "read_csv", "read_landmarks", "read_ljson", "read_pts",
                "write_csv", "write_landmarks", "write_ljson", "write_pts"],
    "align": ["Similarity", "procrustes", "generalised_procrustes", "GPAResult",
              "normalise_shape"],
    "dataset": ["AnnotatedSet", "DatasetError", "load_annotated_folder", "read_image",
                "IMAGE_EXTENSIONS", "to_scheme", "project_training_data", "media_source",
                "default_training_source"],
    "placement": ["FaceTemplate", "detect_faces", "load_template", "place_template",
                  "build_template", "calibrate_template", "make_template", "write_template",
                  "upright_sample", "level_angle", "TEMPLATE_PATH", "DETECTOR", "BOX_KINDS"],
    "proposals": ["LandmarkProposer", "Proposal", "proposals_available", "PROPOSAL_LICENCE",
                  "INSTALL_PROPOSALS"],
})
