"""Viewing tests (paper Section 5): the subjective experiments' statistics, Tables 2-5 --
Wilcoxon signed-rank tests of paired ratings, Kruskal-Wallis over conditions with each
condition's standardised mean rank, Dunn's pairwise comparisons with Holm's correction.

Takes ratings (1-50, per viewer, stimulus and condition); gives the tables' numbers.
"""
from core._lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "statistics": ["WilcoxonResult", "wilcoxon_paired", "ConditionRanks", "KruskalResult",
                   "kruskal_conditions", "mean_rank_z", "DunnPair", "dunn_holm", "holm"],
    "ratings": ["Rating", "RatingsError", "read_ratings_csv", "paired_table", "condition_table",
                "COLUMNS", "RATING_RANGE"],
})
