"""The sample project: a synthetic talker made from a public-domain photograph
(articulation with Cohen-Massaro coarticulation, the mouth interior, the warped face), its
corpus of sentences spoken by Festival with the ground truth of every frame, the example data
of tests and benchmarks, and a contact sheet.

Takes the shipped annotation and sentences (``sample_data/``); gives a sample folder
(``project.json``) that :mod:`core.store` imports.
"""
from core._lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "articulation": ["CONTROLS", "NEUTRAL", "TARGETS", "Style", "controls_at", "phone_target",
                     "dominance", "rate_scale"],
    "mouth": ["smooth_closed_curve", "draw_mouth_interior"],
    "talker": ["controls_to_shape", "SyntheticTalker", "head_motion", "inner_gap"],
    "examples": ["REPO_ROOT", "ASTRONAUT_PTS", "astronaut_face", "perturbed_set"],
    "corpus": ["build_sample", "SampleError", "carphone_path", "LAYOUT", "FPS", "FRAME_SIZE"],
    "contact": ["CATEGORIES", "contact_sheet"],
})
