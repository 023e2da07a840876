"""The sample project: a synthetic talker made from a public-domain photograph
(articulation with Cohen-Massaro coarticulation, the mouth interior, the warped face), its
corpus of sentences spoken by Festival with the ground truth of every frame, the example data
of tests and benchmarks, and a contact sheet.

Takes the shipped annotation and sentences (``sample_data/``); gives a sample folder
(``project.json``) that :mod:`core.store` imports.
"""
from core.sample.articulation import (CONTROLS, NEUTRAL, TARGETS, Style, controls_at, phone_target,
                                      dominance, rate_scale)
from core.sample.mouth import smooth_closed_curve, draw_mouth_interior
from core.sample.talker import controls_to_shape, SyntheticTalker, head_motion, inner_gap
from core.sample.examples import REPO_ROOT, ASTRONAUT_PTS, astronaut_face, perturbed_set
from core.sample.corpus import build_sample, SampleError, carphone_path, LAYOUT, FPS, FRAME_SIZE
from core.sample.contact_sheet import CATEGORIES, contact_sheet

__all__ = ["CONTROLS", "NEUTRAL", "TARGETS", "Style", "controls_at", "phone_target", "dominance",
           "rate_scale", "smooth_closed_curve", "draw_mouth_interior", "controls_to_shape",
           "SyntheticTalker", "head_motion", "inner_gap", "REPO_ROOT", "ASTRONAUT_PTS",
           "astronaut_face", "perturbed_set", "build_sample", "SampleError", "carphone_path",
           "LAYOUT", "FPS", "FRAME_SIZE", "CATEGORIES", "contact_sheet"]
