"""The Codebook view flags phonemes with too few observations for their nearest neighbours to
mean much (issue 25, point 10; GRID's /m/ had 13): starred in the Table-1 list, in orange,
and on the heatmap's axes, the tooltips saying how many."""
from __future__ import annotations

from workbench.views.codebook.heatmap import FEW_OBSERVATIONS
from workbench.views.codebook.phoneme_panel import PHONE_ROLE


def test_few_observations_are_starred_with_their_counts(qtbot, open_window, sample_store,
                                                        tmp_path):
    win = open_window(sample_store, (1200, 800))
    win.show_view("Codebook")
    view = win.views["Codebook"]
    cb = view.codebook
    counts = {p: len(cb.observations.of(p)) for p in cb.phonemes}
    few = sorted(p for p, n in counts.items() if n < FEW_OBSERVATIONS)
    many = sorted(p for p, n in counts.items() if n >= FEW_OBSERVATIONS)
    assert few and many                      # the 12-sentence sample has both
    table = view.rank_table
    rows = {table.item(r, 0).data(PHONE_ROLE): table.item(r, 0) for r in range(table.rowCount())}
    for p in few:
        item = rows[p]
        assert item.text().endswith(" *")
        assert f"only {counts[p]} observations" in item.toolTip()
    for p in many:
        assert not rows[p].text().endswith("*") and not rows[p].toolTip()
    labels = _tick_labels(view)
    for p in few:
        assert f"{p.lower()}*" in labels
    for p in many:
        assert p.lower() in labels
    tip = view.heatmap.glw.toolTip()
    assert all(f"{p.lower()} ({counts[p]})" in tip for p in few)
    view.heatmap.grab().save(str(tmp_path / "heatmap.png"))


def _tick_labels(view) -> set[str]:
    """The phoneme labels the heatmap's four axes show (set by ``AxisItem.setTicks``)."""
    out = set()
    for name in ("left", "right", "top", "bottom"):
        ax = view.heatmap.plot.getAxis(name)
        for level in ax._tickLevels or []:
            out |= {lab for _pos, lab in level}
    return out
