"""Designs of the paper's viewing tests (Section 5): which sentences, which conditions, how the
stimuli are made and in which order each viewer sees them.

Two designs:

``dscqs`` (Section 5.1, ITU-R BT.500's double stimulus continuous quality scale): every
    sentence as the original projected into the model space, ``unsmoothed`` and ``smoothed``
    (the same parameters through the synthesiser's smoothing spline); a trial shows the pair,
    A then B in an order drawn per viewer and trial, and takes both ratings.
``naturalness`` (Section 5.2): ``random`` lip movement, the synthesiser with ``N=1``, ``N=3``
    and ``N=5`` examples blended, and the ``original`` (smoothed); every sentence in every
    condition, one stimulus per trial, the order randomised over all stimuli per viewer.

Options the paper discusses: ``audio`` ``original`` (the sentence's own recording, as the
paper) or ``festival`` (Festival speaks the sentence's words; every condition follows
Festival's phone timings, the original trajectories warped phone by phone onto them: the
"synthetic audio" the paper proposes to try); ``face`` ``black`` (the face patch on black, as
the paper's tests) or ``video`` (composited into the talker's recorded video).

Stimulus IDs are opaque (``v01``, ``v02``...), assigned in an order shuffled by the design's
seed, so neither the ID nor the file name shows the condition. A viewer's order comes from
:func:`viewer_seed` (the design seed and the viewer ID), recorded with the session, so it is
reproducible and different for every viewer.
"""
from __future__ import annotations

import hashlib
from dataclasses import asdict, dataclass, field

import numpy as np

__all__ = ["TestDesign", "DesignError", "StimulusSpec", "DESIGN_CONDITIONS", "AUDIO", "FACES",
           "plan_stimuli", "viewer_seed", "presentation_order", "held_out_sentences",
           "QUALITY_WORDS"]

#: the conditions of each design, in the paper's table order.
DESIGN_CONDITIONS = {"dscqs": ("unsmoothed", "smoothed"),
                     "naturalness": ("random", "N=1", "N=3", "N=5", "original")}
#: conditions a naturalness test may add: the sentence-level search and the learned predictor.
EXTRA_CONDITIONS = ("search", "learned")
AUDIO = ("original", "festival")
FACES = ("black", "video")
#: ITU-R BT.500's five quality words, bottom (1) to top (50) of the slider.
QUALITY_WORDS = ("Bad", "Poor", "Fair", "Good", "Excellent")


class DesignError(ValueError):
    """A design that cannot be made (unknown design or condition, no sentences...)."""


@dataclass(frozen=True)
class StimulusSpec:
    """One stimulus to render: opaque ``stimulus`` ID, its ``condition`` and ``sentence``."""

    stimulus: str
    condition: str
    sentence: str


@dataclass
class TestDesign:
    """A viewing test's definition (stored as JSON with the test, versioned by the store).

    Attributes
    ----------
    design : ``dscqs`` or ``naturalness``. sentences : held-out sentence IDs.
    conditions : the design's conditions (default :data:`DESIGN_CONDITIONS`).
    audio : :data:`AUDIO`. face : :data:`FACES`. replays : plays allowed after the first.
    break_every : a break screen after every K trials (0: none). seed : the design's seed
    (stimulus IDs and, with the viewer ID, each viewer's order). smoothing : the spline's
    setting (``gcv``). context : unit selection's context width. fps : frames per second.
    """

    __test__ = False      # not a pytest test class, whatever its name

    design: str
    sentences: list[str]
    conditions: list[str] = field(default_factory=list)
    audio: str = "original"
    face: str = "black"
    replays: int = 1
    break_every: int = 10
    seed: int = 0
    smoothing: str = "gcv"
    context: int = 1
    fps: float = 25.0

    def __post_init__(self):
        if self.design not in DESIGN_CONDITIONS:
            raise DesignError(f"unknown design {self.design!r} (have "
                              f"{', '.join(DESIGN_CONDITIONS)})")
        if not self.conditions:
            self.conditions = list(DESIGN_CONDITIONS[self.design])
        self.conditions = [str(c) for c in self.conditions]
        bad = [c for c in self.conditions if not _known(self.design, c)]
        if bad:
            raise DesignError(f"{self.design}: unknown condition{'s' if len(bad) > 1 else ''} "
                              f"{', '.join(bad)} (have {', '.join(DESIGN_CONDITIONS[self.design])}"
                              f"{', or N=k for any k' if self.design == 'naturalness' else ''})")
        if self.design == "dscqs" and len(self.conditions) != 2:
            raise DesignError("dscqs: a pair of conditions is shown per trial; give two")
        if len(set(self.conditions)) != len(self.conditions):
            raise DesignError(f"{self.design}: a condition is given twice")
        if not self.sentences:
            raise DesignError(f"{self.design}: no sentences to show")
        if len(set(self.sentences)) != len(self.sentences):
            raise DesignError(f"{self.design}: a sentence is given twice")
        if self.audio not in AUDIO:
            raise DesignError(f"audio {self.audio!r}: choose {' or '.join(AUDIO)}")
        if self.face not in FACES:
            raise DesignError(f"face {self.face!r}: choose {' or '.join(FACES)}")
        if int(self.replays) < 0 or int(self.break_every) < 0:
            raise DesignError("replays and break_every must be >= 0")
        self.replays, self.break_every, self.seed = (int(self.replays), int(self.break_every),
                                                     int(self.seed))

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "TestDesign":
        known = set(cls.__dataclass_fields__)
        return cls(**{k: v for k, v in d.items() if k in known})


def _known(design: str, c: str) -> bool:
    if c in DESIGN_CONDITIONS[design]:
        return True
    if design == "naturalness" and c.startswith("N="):
        return c[2:].isdigit() and int(c[2:]) >= 1
    return design == "naturalness" and c in EXTRA_CONDITIONS


def plan_stimuli(design: TestDesign) -> list[StimulusSpec]:
    """Every (sentence, condition) as a stimulus with an opaque ID (module docstring), in
    sentence then condition order."""
    pairs = [(s, c) for s in design.sentences for c in design.conditions]
    perm = np.random.default_rng(design.seed).permutation(len(pairs))
    width = max(2, len(str(len(pairs))))
    return [StimulusSpec(f"v{int(perm[i]) + 1:0{width}d}", c, s)
            for i, (s, c) in enumerate(pairs)]


def viewer_seed(seed: int, viewer: str) -> int:
    """The seed of a viewer's order: the first 8 bytes of SHA-256 of ``"seed:viewer"``."""
    h = hashlib.sha256(f"{int(seed)}:{viewer}".encode("utf-8")).digest()
    return int.from_bytes(h[:8], "little") >> 1


def presentation_order(design: TestDesign, stimuli: list[StimulusSpec], seed: int
                       ) -> list[list[str]]:
    """The trials a viewer sees, each a list of stimulus IDs: naturalness one stimulus per
    trial, all shuffled; DSCQS each sentence's pair, the sentences shuffled and each pair's
    A/B order drawn. Deterministic in ``seed``."""
    rng = np.random.default_rng(int(seed))
    if design.design == "naturalness":
        ids = [s.stimulus for s in stimuli]
        return [[ids[i]] for i in rng.permutation(len(ids))]
    by: dict[str, dict[str, str]] = {}
    for s in stimuli:
        by.setdefault(s.sentence, {})[s.condition] = s.stimulus
    a, b = design.conditions
    trials = []
    for i in rng.permutation(len(design.sentences)):
        pair = by[design.sentences[i]]
        trials.append([pair[a], pair[b]] if rng.random() < 0.5 else [pair[b], pair[a]])
    return trials


def held_out_sentences(codebook, count: int | None = None, seed: int = 0) -> list[str]:
    """The codebook's held-out (test) sentences, all or ``count`` drawn with ``seed`` (in
    codebook order)."""
    tests = [s for s, sp in zip(codebook.sentences, codebook.splits) if sp == "test"]
    if not tests:
        raise DesignError("the codebook has no held-out sentences (import with a held-out "
                          "split, then build the codebook)")
    if count is None or count >= len(tests):
        return tests
    if count < 1:
        raise DesignError("choose at least one sentence")
    pick = set(np.random.default_rng(seed).choice(len(tests), int(count), replace=False))
    return [s for i, s in enumerate(tests) if i in pick]
