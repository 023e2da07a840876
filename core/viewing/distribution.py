"""The distribution of ratings per condition, as numbers (box-plot statistics) and as an SVG
picture for the report (the Evaluate view draws the same numbers with pyqtgraph).

Box: the quartiles (linear interpolation, NumPy's default), the median, whiskers to the most
extreme ratings within 1.5 IQR of the box (at least to the box's edge, as matplotlib draws); each rating drawn as a dot, spread sideways by a
fixed-seed jitter so ties stay visible.
"""
from __future__ import annotations

from dataclasses import dataclass
from html import escape
from typing import Mapping, Sequence

import numpy as np

__all__ = ["BoxStats", "box_stats", "distribution_svg"]


@dataclass(frozen=True)
class BoxStats:
    """``n``, ``q1``, ``median``, ``q3``, whisker ends ``lo``/``hi`` (ratings 1-50)."""

    n: int
    q1: float
    median: float
    q3: float
    lo: float
    hi: float


def box_stats(values: Sequence[float]) -> BoxStats:
    """Box-plot statistics of ``values`` (module docstring); NaNs when empty."""
    x = np.sort(np.asarray(values, float))
    if x.size == 0:
        nan = float("nan")
        return BoxStats(0, nan, nan, nan, nan, nan)
    q1, med, q3 = np.percentile(x, [25, 50, 75])
    iqr = q3 - q1
    lo = float(x[x >= q1 - 1.5 * iqr].min())
    hi = float(x[x <= q3 + 1.5 * iqr].max())
    lo, hi = min(lo, float(q1)), max(hi, float(q3))   # every rating beyond a quartile an outlier
    return BoxStats(int(x.size), float(q1), float(med), float(q3), lo, hi)


def distribution_svg(groups: Mapping[str, Sequence[float]], *, width: int = 640,
                     height: int = 300, title: str = "") -> str:
    """An SVG of the ratings per condition: box, whiskers and jittered dots, the 1-50 axis
    labelled with ITU-R BT.500's five quality words."""
    from core.viewing.design import QUALITY_WORDS

    ml, mr, mt, mb = 70, 15, 28 if title else 12, 40
    pw, ph = width - ml - mr, height - mt - mb
    y = lambda v: mt + ph * (50.0 - v) / 49.0
    k = max(len(groups), 1)
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
           f'viewBox="0 0 {width} {height}" font-family="sans-serif" font-size="12">',
           f'<rect width="{width}" height="{height}" fill="white"/>']
    if title:
        out.append(f'<text x="{width / 2:.0f}" y="17" text-anchor="middle" font-weight="bold">'
                   f'{escape(title)}</text>')
    for i, word in enumerate(QUALITY_WORDS):   # the five grades: 1-10.8 ... 40.2-50
        v = 1 + 49 * (i + 0.5) / 5
        out.append(f'<text x="{ml - 8}" y="{y(v) + 4:.1f}" text-anchor="end" fill="#444">'
                   f'{word}</text>')
        out.append(f'<line x1="{ml}" x2="{ml + pw}" y1="{y(1 + 49 * i / 5):.1f}" '
                   f'y2="{y(1 + 49 * i / 5):.1f}" stroke="#ddd"/>')
    out.append(f'<rect x="{ml}" y="{mt}" width="{pw}" height="{ph}" fill="none" stroke="#888"/>')
    rng = np.random.default_rng(0)
    for j, (name, vals) in enumerate(groups.items()):
        cx, bw = ml + pw * (j + 0.5) / k, min(60.0, pw / k * 0.5)
        b = box_stats(vals)
        out.append(f'<text x="{cx:.1f}" y="{mt + ph + 18}" text-anchor="middle">{escape(name)}'
                   f'</text><text x="{cx:.1f}" y="{mt + ph + 32}" text-anchor="middle" '
                   f'fill="#666" font-size="10">n = {b.n}</text>')
        if b.n == 0:
            continue
        out.append(f'<line x1="{cx:.1f}" x2="{cx:.1f}" y1="{y(b.hi):.1f}" y2="{y(b.lo):.1f}" '
                   'stroke="#333"/>')
        out.append(f'<rect x="{cx - bw / 2:.1f}" y="{y(b.q3):.1f}" width="{bw:.1f}" '
                   f'height="{max(y(b.q1) - y(b.q3), 0.5):.1f}" fill="#cfe0f3" stroke="#333"/>')
        out.append(f'<line x1="{cx - bw / 2:.1f}" x2="{cx + bw / 2:.1f}" y1="{y(b.median):.1f}"'
                   f' y2="{y(b.median):.1f}" stroke="#c03" stroke-width="2"/>')
        for v in vals:
            dx = (rng.random() - 0.5) * bw * 0.8
            out.append(f'<circle cx="{cx + dx:.1f}" cy="{y(float(v)):.1f}" r="2" '
                       'fill="#124" fill-opacity="0.45"/>')
    out.append("</svg>")
    return "\n".join(out)
