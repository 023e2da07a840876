"""Viewing tests (paper Section 5): designs (paired DSCQS, naturalness), stimuli rendered into
the project, viewers' sessions with every rating committed at once, and the analysis -- Table 2
(per-viewer Wilcoxon signed-rank tests of paired ratings), Tables 3-5 (Kruskal-Wallis over
conditions with each condition's standardised mean rank), Dunn's pairwise comparisons with
Holm's correction, the distribution plot and a one-page report.

Takes a project store with a codebook and held-out sentences, and viewers' ratings (1-50);
gives stimuli, the order each viewer sees, the tables and the report.
"""
from core._lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "statistics": ["WilcoxonResult", "wilcoxon_paired", "ConditionRanks", "KruskalResult",
                   "kruskal_conditions", "mean_rank_z", "DunnPair", "dunn_holm", "holm"],
    "ratings": ["Rating", "RatingsError", "read_ratings_csv", "paired_table", "condition_table",
                "COLUMNS", "RATING_RANGE"],
    "design": ["TestDesign", "DesignError", "StimulusSpec", "DESIGN_CONDITIONS", "AUDIO",
               "FACES", "plan_stimuli", "viewer_seed", "presentation_order",
               "held_out_sentences", "QUALITY_WORDS"],
    "stimuli": ["StimulusError", "warp_times", "random_lips", "condition_trajectory", "create_test",
                "render_stimuli", "stimulus_path", "file_sha256", "test_folder"],
    "session": ["ViewingSession", "Trial", "SessionError"],
    "report": ["ConditionTable", "TestReport", "import_ratings",
               "build_report", "write_ratings_csv", "write_html", "paper_text",
               "PAPER_TABLES"],
    "distribution": ["BoxStats", "box_stats", "distribution_svg"],
})
