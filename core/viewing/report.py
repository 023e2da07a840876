"""A viewing test's report: its ratings joined with the stimuli, the paper's tables, Dunn's
pairs, the distribution plot, as text, JSON, CSV of the raw ratings and a one-page HTML.

Tables, by design:

* ``dscqs``: Table 2, per viewer Wilcoxon's signed-rank test of the second condition
  (``smoothed``) against the first (``unsmoothed``) over the sentences, ``N`` pairs, ``n``
  non-zero differences (zero differences dropped), ``W`` the smaller rank sum (SciPy's
  two-sided statistic; ``W+`` beside it), two-sided ``p`` (:mod:`core.viewing.statistics`).
* ``naturalness``: Table 3, Kruskal-Wallis over every condition (``n``, median, ``Z`` the
  standardised mean rank, ``H`` tie-corrected, ``p``); Table 4 without ``random``; Table 5
  the synthesiser's ``N=k`` conditions only (each when it has two or more conditions); and
  Dunn's pairwise tests with Holm's adjustment over Table 3's conditions.

:data:`PAPER_TABLES` holds the paper's own figures in the same layout, printed beside.
"""
from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass, field
from html import escape
from pathlib import Path

from core.viewing.ratings import Rating, RatingsError, read_ratings_csv
from core.viewing.statistics import KruskalResult, WilcoxonResult, dunn_holm

__all__ = ["ConditionTable", "TestReport", "import_ratings", "build_report",
           "write_ratings_csv", "write_html", "paper_text", "PAPER_TABLES"]

#: Theobald et al. (2004) Tables 2-5, for comparison: Table 2 rows (viewer, N, n, W, p <);
#: Tables 3-5 rows (condition, n, median, Z) and (H, p <).
PAPER_TABLES = {
    "Table 2": [(1, 20, 20, 0.0, 0.001), (2, 20, 20, 0.0, 0.001), (3, 20, 20, 0.0, 0.001),
                (4, 20, 20, 38.0, 0.01), (5, 20, 16, 23.5, 0.02), (6, 20, 18, 122.0, 0.12),
                (7, 20, 20, 67.5, 0.17), (8, 20, 20, 92.5, 0.65)],
    "Table 3": ([("random", 160, 6, -18.97), ("N=1", 160, 30, 1.20), ("N=3", 160, 33, 3.79),
                 ("N=5", 160, 32, 2.70), ("original", 160, 37, 11.27)], (408.04, 0.001)),
    "Table 4": ([("N=1", 160, 30, -4.48), ("N=3", 160, 33, -1.23), ("N=5", 160, 32, -2.60),
                 ("original", 160, 37, 8.32)], (73.18, 0.001)),
    "Table 5": ([("N=1", 160, 30, -1.92), ("N=3", 160, 33, 1.78), ("N=5", 160, 32, 0.14)],
                (4.60, 0.1)),
}


@dataclass
class ConditionTable:
    """One Kruskal-Wallis table: ``title`` (``Table 3``...), what it covers, the result."""

    title: str
    caption: str
    result: KruskalResult


@dataclass
class TestReport:
    """Everything the report shows (module docstring)."""

    name: str
    design: str
    version: int
    viewers: list[str]
    ratings: list[Rating]
    conditions: list[str]
    paired: dict[str, WilcoxonResult] = field(default_factory=dict)
    tables: list[ConditionTable] = field(default_factory=list)
    dunn: list = field(default_factory=list)
    expected: int = 0

    def groups(self) -> dict[str, list[float]]:
        """Ratings per condition, in the design's order."""
        g = {c: [] for c in self.conditions}
        for r in self.ratings:
            g.setdefault(r.condition, []).append(r.rating)
        return g

    def to_dict(self) -> dict:
        num = lambda v: None if isinstance(v, float) and not math.isfinite(v) else v
        return {
            "name": self.name, "design": self.design, "version": self.version,
            "viewers": self.viewers, "ratings": len(self.ratings), "expected": self.expected,
            "table_2": {v: {"N": w.N, "n": w.n, "W": num(w.W), "W_plus": num(w.W_plus),
                            "p": num(w.p)} for v, w in self.paired.items()},
            "kruskal": [{"title": t.title, "caption": t.caption, "H": num(t.result.H),
                         "H_uncorrected": num(t.result.H_uncorrected), "df": t.result.df,
                         "p": num(t.result.p), "N": t.result.N,
                         "conditions": [{"condition": c.condition, "n": c.n,
                                         "median": num(c.median), "mean_rank": num(c.mean_rank),
                                         "z": num(c.z)} for c in t.result.conditions]}
                        for t in self.tables],
            "dunn_holm": [{"a": d.a, "b": d.b, "z": num(d.z), "p": num(d.p),
                           "p_holm": num(d.p_holm)} for d in self.dunn]}

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1)

    def text(self) -> str:
        """The tables as plain text, the paper's layout."""
        out = [f"Viewing test {self.name!r} ({self.design}, version {self.version}): "
               f"{len(self.ratings)} of {self.expected} ratings from {len(self.viewers)} "
               f"viewer{'s' if len(self.viewers) != 1 else ''}"]
        if self.design == "dscqs":
            a, b = self.conditions
            out += ["", f"Table 2: per-viewer Wilcoxon signed-rank test, {b} vs {a}",
                    f"{'Viewer':<12}{'N':>5}{'n':>5}{'W':>8}{'W+':>8}{'p':>9}"]
            for v, w in self.paired.items():
                out.append(f"{v:<12}{w.N:>5}{w.n:>5}{_f(w.W, 1):>8}{_f(w.W_plus, 1):>8}"
                           f"{_f(w.p, 4):>9}")
        for t in self.tables:
            out += ["", f"{t.title}: Kruskal-Wallis, {t.caption}",
                    f"{'Sequence type':<16}{'n':>6}{'Median':>8}{'Mean rank':>11}{'Z':>8}"]
            for c in t.result.conditions:
                out.append(f"{c.condition:<16}{c.n:>6}{_f(c.median, 1):>8}"
                           f"{_f(c.mean_rank, 1):>11}{_f(c.z, 2):>8}")
            out.append(f"H = {_f(t.result.H, 2)} (df {t.result.df}; {_f(t.result.H_uncorrected, 2)}"
                       f" without the tie correction)   {_p_is(t.result.p)}")
        if self.dunn:
            out += ["", "Dunn's pairwise tests (Holm-adjusted p), over Table 3's conditions",
                    f"{'pair':<24}{'z':>8}{'p':>9}{'p Holm':>9}"]
            for d in self.dunn:
                out.append(f"{d.a + ' vs ' + d.b:<24}{_f(d.z, 2):>8}{_p(d.p):>9}{_p(d.p_holm):>9}")
        return "\n".join(out)


def _f(v, d: int) -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{d}f}"


def _p(p) -> str:
    if p is None or not math.isfinite(p):
        return "-"
    return "< 0.001" if p < 0.001 else f"{p:.3f}"


def _p_is(p) -> str:
    """``p < 0.001`` or ``p = 0.012``."""
    s = _p(p)
    return f"p {s}" if s.startswith("<") else f"p = {s}"


def _join(rows, stimuli) -> list[Rating]:
    """Stored ratings (``RatingRow``) joined with their stimuli's condition and sentence."""
    stim = {s.stimulus: s for s in stimuli}
    return [Rating(r.viewer, r.stimulus, stim[r.stimulus].condition, stim[r.stimulus].sentence,
                   r.rating) for r in rows]


def import_ratings(project, name: str, path) -> int:
    """Import ratings collected elsewhere (:mod:`core.viewing.ratings`' CSV columns) into test
    ``name``: every stimulus must be the test's, with its condition and sentence; all rows or
    none are stored. Returns the count; :class:`RatingsError` naming the file and line."""
    import time

    from core.store.records import StoreError
    from core.store.viewing_tests import RatingRow

    path = Path(path)
    rows = read_ratings_csv(path)
    stim = {s.stimulus: s for s in project.stimuli(name)}
    now, out = time.time(), []
    for line, r in enumerate(rows, start=2):
        s = stim.get(r.stimulus)
        if s is None:
            raise RatingsError(f"{path}:{line}: test {name!r} has no stimulus {r.stimulus!r}")
        if (r.condition, r.sentence) != (s.condition, s.sentence) and r.sentence:
            raise RatingsError(f"{path}:{line}: stimulus {r.stimulus} is {s.condition} of "
                               f"{s.sentence} in test {name!r}, not {r.condition} of "
                               f"{r.sentence}")
        out.append(RatingRow(r.viewer, r.stimulus, r.rating, 0, now, f"import:{path.name}"))
    try:
        return project.add_ratings(name, out)
    except StoreError as exc:
        raise RatingsError(f"{path}: {exc}") from None


def build_report(project, name: str) -> TestReport:
    """The report of test ``name`` from the ratings stored so far (module docstring)."""
    from core.viewing.ratings import condition_table, paired_table

    test = project.get_viewing_test(name)
    conds = list(test.definition["design"]["conditions"])
    stimuli = project.stimuli(name)
    ratings = _join(project.ratings(name), stimuli)
    viewers = list(dict.fromkeys(r.viewer for r in ratings))
    rep = TestReport(name, test.design, test.version, viewers, ratings, conds,
                     expected=len(stimuli) * max(len(viewers), 1))
    have = {r.condition for r in ratings}
    if test.design == "dscqs":
        rep.paired = paired_table(ratings, conds[0], conds[1]) if ratings else {}
        return rep
    subsets = [("Table 3", "every condition", conds),
               ("Table 4", "without random lip movement", [c for c in conds if c != "random"]),
               ("Table 5", "the synthesiser's N only", [c for c in conds if c.startswith("N=")])]
    seen = []
    for title, caption, cs in subsets:
        cs = [c for c in cs if c in have]
        if len(cs) >= 2 and cs not in seen:
            seen.append(cs)
            rep.tables.append(ConditionTable(title, caption, condition_table(ratings, cs)))
    if rep.tables:
        rep.dunn = dunn_holm(rep.tables[0].result)
    return rep


def write_ratings_csv(path, ratings: list[Rating], sessions: dict | None = None) -> Path:
    """The raw ratings as CSV (the import's columns, so it reads back), atomically."""
    from core.media.atomic import atomic_write_bytes

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["viewer", "stimulus", "condition", "sentence", "rating"])
    for r in ratings:
        w.writerow([r.viewer, r.stimulus, r.condition, r.sentence, f"{r.rating:g}"])
    atomic_write_bytes(Path(path), buf.getvalue().encode("utf-8"))
    return Path(path)


def write_html(path, report: TestReport, *, project_name: str = "") -> Path:
    """A one-page HTML report: the tables, the distribution plot (SVG), Dunn's pairs and the
    paper's tables in the same layout, atomically."""
    from core.media.atomic import atomic_write_bytes
    from core.viewing.distribution import distribution_svg

    css = ("body{font-family:sans-serif;max-width:860px;margin:2em auto;color:#222}"
           "table{border-collapse:collapse;margin:.5em 0 1.2em}td,th{padding:2px 10px;"
           "border-bottom:1px solid #ddd;text-align:right}th:first-child,td:first-child"
           "{text-align:left}caption{text-align:left;font-weight:bold;padding:4px 0}"
           ".paper{color:#667}pre{background:#f6f6f6;padding:8px}")
    h = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>Viewing test "
         f"{escape(report.name)}</title><style>{css}</style></head><body>",
         f"<h1>Viewing test {escape(report.name)}</h1><p>{escape(project_name)} design "
         f"<b>{report.design}</b>, version {report.version}; {len(report.ratings)} of "
         f"{report.expected} ratings from {len(report.viewers)} viewers; ratings 1-50 "
         "(ITU-R BT.500 continuous scale, bad to excellent).</p>"]
    if report.design == "dscqs":
        a, b = report.conditions
        rows = "".join(f"<tr><td>{escape(v)}</td><td>{w.N}</td><td>{w.n}</td><td>{_f(w.W, 1)}"
                       f"</td><td>{_f(w.W_plus, 1)}</td><td>{_f(w.p, 4)}</td></tr>"
                       for v, w in report.paired.items())
        h.append(f"<table><caption>Table 2: per-viewer Wilcoxon signed-rank test, {b} vs {a}"
                 "</caption><tr><th>Viewer</th><th>N</th><th>n</th><th>W</th><th>W+</th>"
                 f"<th>p</th></tr>{rows}</table>")
    for t in report.tables:
        rows = "".join(f"<tr><td>{escape(c.condition)}</td><td>{c.n}</td><td>{_f(c.median, 1)}"
                       f"</td><td>{_f(c.mean_rank, 1)}</td><td>{_f(c.z, 2)}</td></tr>"
                       for c in t.result.conditions)
        h.append(f"<table><caption>{t.title}: Kruskal-Wallis, {escape(t.caption)}</caption>"
                 "<tr><th>Sequence type</th><th>n</th><th>Median</th><th>Mean rank</th>"
                 f"<th>Z</th></tr>{rows}<tr><td>H = {_f(t.result.H, 2)}</td><td></td><td>"
                 f"</td><td></td><td>{escape(_p_is(t.result.p))}</td></tr></table>")
    h.append(distribution_svg(report.groups(), title="Ratings per condition"))
    if report.dunn:
        rows = "".join(f"<tr><td>{escape(d.a)} vs {escape(d.b)}</td><td>{_f(d.z, 2)}</td>"
                       f"<td>{escape(_p(d.p))}</td><td>{escape(_p(d.p_holm))}</td></tr>"
                       for d in report.dunn)
        h.append("<table><caption>Dunn's pairwise tests, Holm-adjusted</caption><tr><th>Pair"
                 f"</th><th>z</th><th>p</th><th>p (Holm)</th></tr>{rows}</table>")
    h.append("<h2 class='paper'>The paper's tables (Theobald et al. 2004), same layout</h2>"
             f"<pre class='paper'>{escape(paper_text(report.design))}</pre>")
    h.append("<p class='paper'>Z: the condition's mean rank minus the overall mean rank, over "
             "its standard deviation under the null hypothesis (Minitab's Z). W: the smaller "
             "signed-rank sum, zero differences dropped.</p></body></html>")
    atomic_write_bytes(Path(path), "\n".join(h).encode("utf-8"))
    return Path(path)


def paper_text(design: str) -> str:
    """The paper's tables for ``design`` as text, in the report's layout."""
    if design == "dscqs":
        lines = ["Table 2", f"{'Viewer':<12}{'N':>5}{'n':>5}{'W':>8}{'p <':>9}"]
        lines += [f"{v:<12}{N:>5}{n:>5}{W:>8.1f}{p:>9}" for v, N, n, W, p in
                  PAPER_TABLES["Table 2"]]
        return "\n".join(lines)
    lines = []
    for t in ("Table 3", "Table 4", "Table 5"):
        rows, (H, p) = PAPER_TABLES[t]
        lines += [t, f"{'Sequence type':<16}{'n':>6}{'Median':>8}{'Z':>8}"]
        lines += [f"{c:<16}{n:>6}{m:>8}{z:>8.2f}" for c, n, m, z in rows]
        lines += [f"H = {H:.2f}   p < {p}", ""]
    return "\n".join(lines)
