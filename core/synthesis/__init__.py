"""Synthesis (paper Sections 3-4): parameter trajectories, the codebook with its phoneme
similarity matrix (Eq. 3-4), unit selection with temporal warping, blending, concatenation and
smoothing (Eq. 5), rendering and export, objective evaluation against baselines, and utterances
from text, phone files or audio.

Takes a model, a codebook and target phones with durations; gives parameter trajectories,
frames and video files.
"""
from core.synthesis.trajectory import Trajectory, finite_difference_slopes
from core.synthesis.codebook import (Codebook, CodebookError, Observations, build_codebook,
                                     truth_landmarks, parameter_weights, observation_areas,
                                     context_weights, eq3_distances, eq4_similarities,
                                     default_gamma, FORMAT, FORMAT_VERSION, CONTEXT_WIDTH)
from core.synthesis.unit_selection import (SynthError, Example, Choice, SynthResult,
                                           synthesize_parameters, context_similarity,
                                           smooth_trajectory, gcv_lambda, resolve_phone,
                                           LAMBDA_GRID)
from core.synthesis.render import (RenderError, pose_track, render_frames, render_video,
                                   write_png_frames, write_trajectory_csv, background_frames,
                                   utterance_phones, make_video, open_background)
from core.synthesis.evaluate import (EvaluationError, Evaluation, evaluate, evaluate_project,
                                     score, random_baseline, viseme_baseline, dominance_baseline,
                                     dtw_cost, landmark_track, join_velocity_jumps,
                                     DOMINANCE_ALPHA, DOMINANCE_THETA, METRICS)
from core.synthesis.utterance import Utterance, compute_utterance, reweight_codebook

__all__ = ["Trajectory", "finite_difference_slopes", "Codebook", "CodebookError", "Observations",
           "build_codebook", "truth_landmarks", "parameter_weights", "observation_areas",
           "context_weights", "eq3_distances", "eq4_similarities", "default_gamma", "FORMAT",
           "FORMAT_VERSION", "CONTEXT_WIDTH", "SynthError", "Example", "Choice", "SynthResult",
           "synthesize_parameters", "context_similarity", "smooth_trajectory", "gcv_lambda",
           "resolve_phone", "LAMBDA_GRID", "RenderError", "pose_track", "render_frames",
           "render_video", "write_png_frames", "write_trajectory_csv", "background_frames",
           "utterance_phones", "make_video", "open_background", "EvaluationError", "Evaluation",
           "evaluate", "evaluate_project", "score", "random_baseline", "viseme_baseline",
           "dominance_baseline", "dtw_cost", "landmark_track", "join_velocity_jumps",
           "DOMINANCE_ALPHA", "DOMINANCE_THETA", "METRICS", "Utterance", "compute_utterance",
           "reweight_codebook"]
