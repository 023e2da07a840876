"""The statistics of the paper's viewing tests (Section 5; Tables 2-5): per-viewer Wilcoxon
signed-rank tests of paired ratings, Kruskal-Wallis tests over conditions with each
condition's standardised mean rank, and Dunn's pairwise comparisons with Holm's correction.

Ratings are numbers on the 1-50 slider (ITU-R BT.500's continuous five-grade scale).

Wilcoxon (Table 2, DSCQS pairs): ``d = b - a`` per stimulus pair of one viewer; zero
differences are dropped before ranking (Wilcoxon's own treatment, ``zero_method="wilcox"`` in
SciPy), so ``n`` is the number of non-zero differences beside ``N`` pairs; tied absolute
differences get their average rank. ``W`` is the smaller of the positive and negative rank
sums (SciPy's two-sided statistic), ``W_plus`` is also given; ``p`` two-sided from
:func:`scipy.stats.wilcoxon` (exact for small n without ties, else the normal approximation
with the tie correction).

Kruskal-Wallis (Tables 3-5): all ratings ranked together (average ranks for ties); per
condition ``n``, median, mean rank ``R_i`` and ``Z_i = (R_i - (N + 1) / 2) / sqrt((N + 1)
(N / n_i - 1) / 12)``, the mean rank's deviation from the overall mean rank in units of its
standard deviation under H0 (Minitab's "Z"; positive: rated higher than the rest); ``H``
corrected for ties and ``p`` from the chi-square distribution with k - 1 degrees of freedom,
equal to :func:`scipy.stats.kruskal`.

Dunn (beyond the paper): ``z_ij = (R_i - R_j) / sqrt((N (N + 1) / 12 - T / (12 (N - 1)))
(1 / n_i + 1 / n_j))`` with ``T = sum(t^3 - t)`` over tie groups; two-sided normal p, Holm's
step-down adjustment over all pairs.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np
from scipy import stats

__all__ = ["WilcoxonResult", "wilcoxon_paired", "ConditionRanks", "KruskalResult",
           "kruskal_conditions", "mean_rank_z", "DunnPair", "dunn_holm", "holm"]


@dataclass(frozen=True)
class WilcoxonResult:
    """One viewer's paired test: ``N`` pairs, ``n`` non-zero differences, ``W`` (min rank
    sum), ``W_plus`` (rank sum of positive ``b - a``), two-sided ``p`` (NaN when n = 0)."""

    N: int
    n: int
    W: float
    W_plus: float
    p: float


def wilcoxon_paired(a: Sequence[float], b: Sequence[float]) -> WilcoxonResult:
    """The Wilcoxon signed-rank test of ``b - a`` (module docstring), e.g. ``a`` the ratings
    of the unsmoothed and ``b`` of the smoothed version of each sentence."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"paired ratings must be two equal 1-D sequences, got {a.shape} "
                         f"and {b.shape}")
    d = b - a
    nz = d[d != 0]
    if len(nz) == 0:
        return WilcoxonResult(len(d), 0, 0.0, 0.0, math.nan)
    r = stats.rankdata(np.abs(nz))
    w_plus, w_minus = float(r[nz > 0].sum()), float(r[nz < 0].sum())
    p = float(stats.wilcoxon(nz, zero_method="wilcox", alternative="two-sided").pvalue)
    return WilcoxonResult(len(d), len(nz), min(w_plus, w_minus), w_plus, p)


def mean_rank_z(mean_rank: float, n_i: int, N: int) -> float:
    """``Z`` of a condition from its mean rank (module docstring)."""
    if not 0 < n_i < N:
        return math.nan
    return (mean_rank - (N + 1) / 2) / math.sqrt((N + 1) * (N / n_i - 1) / 12)


@dataclass(frozen=True)
class ConditionRanks:
    """One condition of a Kruskal-Wallis test: ``n``, ``median`` rating, ``mean_rank``, ``z``."""

    condition: str
    n: int
    median: float
    mean_rank: float
    z: float


@dataclass(frozen=True)
class KruskalResult:
    """``conditions`` (in the order given), ``N``, ``H`` (tie-corrected), ``H_uncorrected``,
    ``df``, ``p``; ``ranks`` maps each condition to its ratings' ranks (for :func:`dunn_holm`)."""

    conditions: list[ConditionRanks]
    N: int
    H: float
    H_uncorrected: float
    df: int
    p: float
    tie_term: float = 0.0
    ranks: dict = field(default_factory=dict, repr=False)


def kruskal_conditions(groups: Mapping[str, Sequence[float]]) -> KruskalResult:
    """Kruskal-Wallis over ``groups`` (condition -> ratings), module docstring."""
    names = list(groups)
    data = [np.asarray(groups[k], float).ravel() for k in names]
    if len(data) < 2 or any(len(x) == 0 for x in data):
        raise ValueError("Kruskal-Wallis needs at least two conditions, each with ratings")
    allv = np.concatenate(data)
    N = len(allv)
    ranks = stats.rankdata(allv)
    _, counts = np.unique(allv, return_counts=True)
    tie = float(np.sum(counts ** 3 - counts))
    out, ranks_by, i = [], {}, 0
    h = 0.0
    for k, x in zip(names, data):
        r = ranks[i:i + len(x)]
        i += len(x)
        ranks_by[k] = r
        mr = float(r.mean())
        h += len(x) * (mr - (N + 1) / 2) ** 2
        out.append(ConditionRanks(k, len(x), float(np.median(x)), mr,
                                  mean_rank_z(mr, len(x), N)))
    H0 = 12.0 / (N * (N + 1)) * h
    corr = 1.0 - tie / (N ** 3 - N) if N > 1 else 1.0
    H = H0 / corr if corr > 0 else math.nan
    df = len(names) - 1
    return KruskalResult(out, N, H, H0, df, float(stats.chi2.sf(H, df)), tie, ranks_by)


@dataclass(frozen=True)
class DunnPair:
    """Dunn's comparison of conditions ``a`` and ``b``: ``z`` (a above b: positive), raw
    two-sided ``p`` and Holm-adjusted ``p_holm``."""

    a: str
    b: str
    z: float
    p: float
    p_holm: float


def holm(p: Sequence[float]) -> np.ndarray:
    """Holm's step-down adjusted p-values (same order as ``p``), capped at 1."""
    p = np.asarray(p, float)
    m = len(p)
    order = np.argsort(p, kind="stable")
    adj = np.empty(m)
    running = 0.0
    for k, j in enumerate(order):
        running = max(running, (m - k) * p[j])
        adj[j] = min(1.0, running)
    return adj


def dunn_holm(result: KruskalResult) -> list[DunnPair]:
    """Every pair of the conditions of a :func:`kruskal_conditions` result (module docstring)."""
    c, N = result.conditions, result.N
    var = N * (N + 1) / 12 - result.tie_term / (12 * (N - 1))
    pairs, zs, ps = [], [], []
    for i in range(len(c)):
        for j in range(i + 1, len(c)):
            z = (c[i].mean_rank - c[j].mean_rank) / math.sqrt(var * (1 / c[i].n + 1 / c[j].n))
            pairs.append((c[i].condition, c[j].condition))
            zs.append(z)
            ps.append(float(2 * stats.norm.sf(abs(z))))
    adj = holm(ps)
    return [DunnPair(a, b, z, p, float(q)) for (a, b), z, p, q in zip(pairs, zs, ps, adj)]
