"""Ratings of a viewing test as a table, read from CSV (ratings collected elsewhere) and
analysed into the paper's tables (:mod:`core.viewing.statistics`).

CSV columns (header row required; extra columns are kept but unused):

``viewer``     the viewer's ID;
``stimulus``   the stimulus ID (one rendered sequence);
``condition``  what the stimulus shows: e.g. ``original``, ``smoothed``, ``unsmoothed``,
               ``random``, ``N=1``, ``N=3``, ``N=5``;
``sentence``   the held-out sentence it says;
``rating``     the score on the 1-50 slider (ITU-R BT.500 continuous scale: 1 bad ... 50
               excellent).

Paired (DSCQS) designs: the two conditions of a pair are named by :func:`paired_table`'s
``a`` and ``b`` (the paper: unsmoothed and smoothed); a viewer's pairs are matched by sentence.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

from core.viewing.statistics import (KruskalResult, WilcoxonResult, kruskal_conditions,
                                     wilcoxon_paired)

__all__ = ["Rating", "RatingsError", "read_ratings_csv", "paired_table", "condition_table",
           "COLUMNS", "RATING_RANGE"]

COLUMNS = ("viewer", "stimulus", "condition", "sentence", "rating")
RATING_RANGE = (1.0, 50.0)


class RatingsError(ValueError):
    """A ratings file that cannot be read (the message names the file and the line)."""


@dataclass(frozen=True)
class Rating:
    """One rating: ``viewer``, ``stimulus``, ``condition``, ``sentence``, ``rating`` (1-50)."""

    viewer: str
    stimulus: str
    condition: str
    sentence: str
    rating: float


def read_ratings_csv(path) -> list[Rating]:
    """The ratings of ``path`` (module docstring); :class:`RatingsError` naming the file and
    line for a missing column, a rating outside 1-50 or not a number, or the same viewer
    rating the same stimulus twice."""
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            reader = csv.DictReader(fh)
            missing = [c for c in COLUMNS if c not in (reader.fieldnames or [])]
            if missing:
                raise RatingsError(f"{path}: missing column{'s' if len(missing) > 1 else ''} "
                                   f"{', '.join(missing)} (needs {', '.join(COLUMNS)})")
            out, seen = [], {}
            for line, row in enumerate(reader, start=2):
                try:
                    value = float(row["rating"])
                except (TypeError, ValueError):
                    raise RatingsError(f"{path}:{line}: rating {row['rating']!r} is not a "
                                       "number") from None
                lo, hi = RATING_RANGE
                if not (lo <= value <= hi) or math.isnan(value):
                    raise RatingsError(f"{path}:{line}: rating {value:g} is outside {lo:g}-"
                                       f"{hi:g}")
                r = Rating(*(str(row[c]).strip() for c in COLUMNS[:4]), value)
                if not r.viewer or not r.stimulus or not r.condition:
                    raise RatingsError(f"{path}:{line}: empty viewer, stimulus or condition")
                key = (r.viewer, r.stimulus)
                if key in seen:
                    raise RatingsError(f"{path}:{line}: viewer {r.viewer} rated stimulus "
                                       f"{r.stimulus} twice (first on line {seen[key]})")
                seen[key] = line
                out.append(r)
    except OSError as exc:
        raise RatingsError(f"{path}: cannot read it ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise RatingsError(f"{path}: not a UTF-8 text file") from None
    return out


def paired_table(ratings: list[Rating], a: str = "unsmoothed", b: str = "smoothed"
                 ) -> dict[str, WilcoxonResult]:
    """Table 2: per viewer, the Wilcoxon signed-rank test of ``b`` against ``a`` over the
    sentences the viewer rated in both conditions (viewers in first-seen order)."""
    by: dict[str, dict[str, dict[str, float]]] = {}
    for r in ratings:
        if r.condition in (a, b):
            by.setdefault(r.viewer, {}).setdefault(r.sentence, {})[r.condition] = r.rating
    out = {}
    for viewer, sentences in by.items():
        both = [s for s, d in sentences.items() if a in d and b in d]
        out[viewer] = wilcoxon_paired([sentences[s][a] for s in both],
                                      [sentences[s][b] for s in both])
    return out


def condition_table(ratings: list[Rating], conditions: list[str] | None = None
                    ) -> KruskalResult:
    """Tables 3-5: Kruskal-Wallis over ``conditions`` (default every condition, first-seen
    order; a subset gives the paper's Tables 4 and 5), all viewers' ratings pooled."""
    groups: dict[str, list[float]] = {}
    for r in ratings:
        groups.setdefault(r.condition, []).append(r.rating)
    if conditions is not None:
        unknown = [c for c in conditions if c not in groups]
        if unknown:
            raise RatingsError(f"no ratings of condition{'s' if len(unknown) > 1 else ''} "
                               f"{', '.join(unknown)} (have {', '.join(groups)})")
        groups = {c: groups[c] for c in conditions}
    return kruskal_conditions(groups)
