"""The viewing tests' statistics (core.viewing.statistics) against SciPy on the same data and
against a worked example's printed output (Minitab's Kruskal-Wallis example on plant growth:
N = 5, 5, 6; mean ranks 7.7, 4.3, 12.7; Z -0.45, -2.38, 2.71; H = 8.63, DF = 2, P = 0.013)."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from core.viewing import dunn_holm, holm, kruskal_conditions, mean_rank_z, wilcoxon_paired


def test_the_worked_example_to_its_printed_precision():
    # rank sums 38.5, 21.5 and 76 of N = 16 (the printed mean ranks 7.7, 4.3 and 12.7)
    N, n, R = 16, (5, 5, 6), (38.5, 21.5, 76.0)
    z = [mean_rank_z(r / k, k, N) for r, k in zip(R, n)]
    assert [round(v, 2) for v in z] == [-0.45, -2.38, 2.71]
    # ratings with those rank sums: the ranks themselves, one tie between treatments 1 and 2
    groups = {"1": [4, 7, 8, 9, 10.5], "2": [1, 2, 3, 5, 10.5], "3": [6, 12, 13, 14, 15, 16]}
    res = kruskal_conditions(groups)
    assert [round(c.mean_rank, 1) for c in res.conditions] == [7.7, 4.3, 12.7]
    assert [round(c.z, 2) for c in res.conditions] == [-0.45, -2.38, 2.71]
    assert round(res.H_uncorrected, 2) == 8.63 and round(res.H, 2) == 8.64   # adjusted for ties
    assert res.df == 2 and round(res.p, 3) == 0.013


def test_kruskal_equals_scipy_with_ties_and_gives_medians_and_z():
    rng = np.random.default_rng(1)
    groups = {"random": rng.integers(1, 30, 12), "N=1": rng.integers(10, 45, 12),
              "N=3": rng.integers(15, 50, 12), "original": rng.integers(20, 51, 10)}
    res = kruskal_conditions(groups)
    ref = stats.kruskal(*groups.values())
    assert res.H == pytest.approx(ref.statistic, rel=1e-12)
    assert res.p == pytest.approx(ref.pvalue, rel=1e-12) and res.df == 3
    assert res.H > res.H_uncorrected                     # ties raise H after the correction
    for c in res.conditions:
        assert c.median == np.median(groups[c.condition]) and c.n == len(groups[c.condition])
    # the Z are the standardised deviations of the mean ranks: weighted, they sum to zero
    assert sum(c.n * (c.mean_rank - (res.N + 1) / 2) for c in res.conditions) == \
        pytest.approx(0.0, abs=1e-9)
    zs = {c.condition: c.z for c in res.conditions}
    assert zs["random"] < 0 < zs["original"]


def test_wilcoxon_equals_scipy_and_drops_zero_differences():
    a = np.array([30, 25, 40, 22, 35, 28, 31, 45, 20, 33], float)
    b = np.array([35, 25, 44, 30, 35, 27, 38, 47, 29, 40], float)   # two zero differences
    res = wilcoxon_paired(a, b)
    ref = stats.wilcoxon(b - a, zero_method="wilcox")
    assert res.N == 10 and res.n == 8
    assert res.W == pytest.approx(ref.statistic) and res.p == pytest.approx(ref.pvalue)
    # W+ + W- = n (n + 1) / 2
    assert res.W_plus + (res.n * (res.n + 1) / 2 - res.W_plus) == 36
    assert res.W == min(res.W_plus, 36 - res.W_plus) == 1.0        # only one negative: rank 1
    assert np.isnan(wilcoxon_paired([3, 4], [3, 4]).p)
    with pytest.raises(ValueError):
        wilcoxon_paired([1, 2, 3], [1, 2])


def test_holm_and_dunn():
    np.testing.assert_allclose(holm([0.01, 0.04, 0.03]), [0.03, 0.06, 0.06])
    np.testing.assert_allclose(holm([0.5, 0.9]), [1.0, 1.0])
    groups = {"a": [1, 2, 3, 4, 5], "b": [6, 7, 8, 9, 10], "c": [11, 12, 13, 14, 15]}
    pairs = {(d.a, d.b): d for d in dunn_holm(kruskal_conditions(groups))}
    # no ties: var = N (N + 1) / 12 = 20; a vs c: (3 - 13) / sqrt(20 * 0.4) = -3.536
    assert pairs[("a", "c")].z == pytest.approx(-10 / np.sqrt(8))
    assert pairs[("a", "c")].p == pytest.approx(2 * stats.norm.sf(10 / np.sqrt(8)))
    assert pairs[("a", "b")].p_holm == pytest.approx(min(1, 2 * pairs[("a", "b")].p))
    assert pairs[("a", "c")].p_holm == pytest.approx(3 * pairs[("a", "c")].p)


def _write(path, rows, header="viewer,stimulus,condition,sentence,rating"):
    path.write_text(header + "\n" + "\n".join(",".join(map(str, r)) for r in rows) + "\n")
    return path


def test_ratings_from_csv_give_table_2_and_table_3(tmp_path):
    from core.viewing import condition_table, paired_table, read_ratings_csv

    rows, k = [], 0
    a = {"v1": [30, 25, 40, 22, 35], "v2": [20, 21, 22, 23, 24]}
    b = {"v1": [35, 25, 44, 30, 38], "v2": [30, 31, 20, 33, 34]}
    for v in ("v1", "v2"):
        for i in range(5):
            for cond, val in (("unsmoothed", a[v][i]), ("smoothed", b[v][i])):
                k += 1
                rows.append((v, f"st{k}", cond, f"s{i}", val))
    ratings = read_ratings_csv(_write(tmp_path / "r.csv", rows))
    assert len(ratings) == 20
    t2 = paired_table(ratings)
    ref = stats.wilcoxon(np.subtract(b["v1"], a["v1"]), zero_method="wilcox")
    assert t2["v1"].N == 5 and t2["v1"].n == 4 and t2["v1"].p == pytest.approx(ref.pvalue)
    assert t2["v2"].n == 5 and t2["v2"].W == 1.0    # one negative difference, the smallest: rank 1
    t3 = condition_table(ratings)
    assert [c.condition for c in t3.conditions] == ["unsmoothed", "smoothed"]
    ref = stats.kruskal(a["v1"] + a["v2"], b["v1"] + b["v2"])
    assert t3.H == pytest.approx(ref.statistic) and t3.p == pytest.approx(ref.pvalue)


@pytest.mark.parametrize("rows,header,message", [
    ([("v1", "s1", "N=1", "x", 51)], None, "r.csv:2: rating 51 is outside 1-50"),
    ([("v1", "s1", "N=1", "x", "good")], None, "r.csv:2: rating 'good' is not a number"),
    ([("v1", "s1", "N=1", "x", 3), ("v1", "s1", "N=1", "x", 4)], None,
     "r.csv:3: viewer v1 rated stimulus s1 twice (first on line 2)"),
    ([("v1", "s1", "x", 3)], "viewer,stimulus,sentence,rating", "missing column condition"),
])
def test_bad_ratings_files_are_named_with_the_line(tmp_path, rows, header, message):
    from core.viewing import RatingsError, read_ratings_csv

    path = _write(tmp_path / "r.csv", rows, *(() if header is None else (header,)))
    with pytest.raises(RatingsError, match=message.replace("(", r"\(").replace(")", r"\)")):
        read_ratings_csv(path)
