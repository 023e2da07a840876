"""The held-out split of a talker's recordings: which sentences train the model and the
codebook, and which are kept for evaluation only (``workbench split``).

The split is stored in each media's attributes (``split``: ``train`` or ``test``, the sample
project's convention), so everything downstream reads one answer. :func:`assign_split` draws
the held-out recordings by a seeded shuffle of their names, so the same seed gives the same
split on any machine, and never moves a recording that already has a split unless asked
(``reset``): adding recordings later keeps what was held out held out.
"""
from __future__ import annotations

import math
import random
from dataclasses import dataclass

from core.shape.dataset import media_source

__all__ = ["assign_split", "SplitSummary", "SPLITS", "DEFAULT_HELD_OUT"]

SPLITS = ("train", "test")
#: the share of a talker's sentences held out by default
DEFAULT_HELD_OUT = 0.10


@dataclass(frozen=True)
class SplitSummary:
    """The talker's recordings by split after :func:`assign_split` (media names)."""

    talker: str
    train: tuple[str, ...]
    test: tuple[str, ...]
    newly_assigned: int

    def to_dict(self) -> dict:
        return {"talker": self.talker, "train": len(self.train), "test": len(self.test),
                "newly_assigned": self.newly_assigned, "held_out": list(self.test)}


def assign_split(project, talker: str, held_out: float = DEFAULT_HELD_OUT, *, seed: int = 0,
                 reset: bool = False) -> SplitSummary:
    """Give every recording of ``talker`` (media whose ``source`` is it) a split.

    Parameters
    ----------
    project : a :class:`core.store.Project`.
    held_out : the share of the talker's recordings to hold out, in [0, 1); at least one is
        held out when there are two or more and ``held_out > 0``.
    seed : the shuffle's seed (recorded in each media's ``split_seed``).
    reset : reassign recordings that already have a split (else they keep theirs, and only
        new ones are drawn, keeping the overall share as close to ``held_out`` as it can).

    Raises
    ------
    ValueError
        ``held_out`` outside [0, 1), or no media of that talker.
    """
    if not 0.0 <= held_out < 1.0:
        raise ValueError(f"the held-out share must be in [0, 1), got {held_out}")
    media = sorted((m for m in project.media() if media_source(m) == talker),
                   key=lambda m: m.name)
    if not media:
        raise ValueError(f"{project.directory}: no media of talker {talker!r}")
    have = {m.name: m.attributes.get("split") for m in media}
    fixed = {} if reset else {k: v for k, v in have.items() if v in SPLITS}
    todo = [m.name for m in media if m.name not in fixed]
    want = math.floor(held_out * len(media) + 0.5)
    if held_out > 0 and len(media) >= 2:
        want = max(want, 1)
    n_test = max(0, want - sum(v == "test" for v in fixed.values()))
    order = sorted(todo)
    random.Random(seed).shuffle(order)
    new = {name: ("test" if k < n_test else "train") for k, name in enumerate(order)}
    for m in media:
        if m.name in new:
            project.set_media_attributes(m, split=new[m.name], split_seed=seed)
    final = {**fixed, **new}
    return SplitSummary(talker, tuple(n for n in sorted(final) if final[n] == "train"),
                        tuple(n for n in sorted(final) if final[n] == "test"), len(new))
