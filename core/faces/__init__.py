"""New faces (the paper's future work, Section 7): a person the codebook never saw, animated
by displacing the model's mean shape and appearance to theirs.

Takes the talker's face model and one or a few frames of the new person with their landmarks
(dlib's proposals or the user's); gives a :class:`TargetFace` (its mean shape in the model
frame, its mean appearance in the reference frame, where it sits in its frames), the displaced
model that draws it with the talker's parameters, videos of it speaking in its own picture,
and the measures of motion transferred and identity kept. Faces are stored in the project by
name (:mod:`core.store.faces`); :mod:`core.faces.target` lists their arrays.
"""
from core._lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "target": ["FaceError", "TargetFace", "build_face", "align_mean", "model_key",
               "ARRAY_NAMES"],
    "from_file": ["face_from_file", "face_from_media", "read_frames", "default_frames",
                  "DEFAULT_N_FRAMES"],
    "displace": ["displaced_model", "carried_similarity", "mouth_weights", "mouth_indices",
                 "opening_match", "APPEARANCE_TRANSFERS"],
    "animate": ["FaceBackdrop", "face_backdrop", "rigid_weights", "animate_frames",
                "make_face_video", "BACKDROPS"],
    "measures": ["inner_opening", "motion_transfer", "identity_distances", "seen_opening",
                 "INNER_PAIRS"],
    "storage": ["save_face", "load_face", "face_summary"],
})
