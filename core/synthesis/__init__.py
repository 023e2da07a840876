"""Synthesis (paper Sections 3-4): parameter trajectories, the codebook with its phoneme
similarity matrix (Eq. 3-4), unit selection with temporal warping, blending, concatenation and
smoothing (Eq. 5), rendering and export, objective evaluation against baselines, and utterances
from text, phone files or audio.

Takes a model, a codebook and target phones with durations; gives parameter trajectories,
frames and video files.
"""
from core._lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "trajectory": ["Trajectory", "finite_difference_slopes"],
    "codebook": ["Codebook", "CodebookError", "Observations", "build_codebook",
                 "truth_landmarks", "parameter_weights", "observation_areas", "context_weights",
                 "eq3_distances", "eq4_similarities", "default_gamma", "FORMAT",
                 "FORMAT_VERSION", "CONTEXT_WIDTH"],
    "talker_codebook": ["build_talker_codebook", "build_project_codebook", "LANDMARK_SOURCES"],
    "unit_selection": ["SynthError", "Example", "Choice", "SynthResult", "synthesize_parameters",
                       "context_similarity", "smooth_trajectory", "mean_pose", "gcv_lambda", "resolve_phone",
                       "LAMBDA_GRID"],
    "render": ["RenderError", "pose_track", "render_frames", "render_video", "write_png_frames",
               "write_trajectory_csv", "background_frames", "utterance_phones", "make_video",
               "open_background"],
    "evaluation": ["EvaluationError", "Evaluation", "evaluate", "evaluate_project", "score",
                   "random_baseline", "viseme_baseline", "dominance_baseline", "dtw_cost",
                   "landmark_track", "join_velocity_jumps", "DOMINANCE_ALPHA", "DOMINANCE_THETA",
                   "METRICS"],
    "utterance": ["Utterance", "compute_utterance", "reweight_codebook"],
    "sources": ["SynthesisInputs", "synthesis_inputs", "codebook_model", "talker_frame_size",
                "sentence_video", "sentence_text", "SourceError"],
    "composite": ["Backdrop", "talker_backdrop", "feather_alpha", "pingpong_index"],
})
