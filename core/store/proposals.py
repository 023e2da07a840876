"""Automatic landmark proposals over a project's frames (``workbench propose``, the Annotate
view's Propose action): which frames, and storing what dlib proposes
(:class:`core.shape.proposals.LandmarkProposer`) as landmark sets of kind ``detected``, or, with
``accept``, as the user's (provenance ``accepted``, so training uses them).

A frame that already has a user annotation is never overwritten: its proposal is stored as
``detected`` beside it (to compare), or skipped when accepting.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Sequence

import numpy as np

from core.media.progress import CancelFn, ProgressFn, Reporter

__all__ = ["spanning_frames", "propose_frames", "ProposalReport", "accept_proposal",
           "training_media"]


def training_media(media: Sequence) -> list:
    """The media that may get proposals: all but the held-out ones (attribute ``split`` is
    ``test``: they never train the model, so they never get proposals)."""
    return [m for m in media if (getattr(m, "attributes", None) or {}).get("split") != "test"]


def spanning_frames(media: Sequence, n: int) -> list[tuple[object, int]]:
    """``n`` (media, frame) pairs spread evenly over the frames of ``media`` (rows with
    ``n_frames``) laid end to end, each at the middle of its share: every recording is visited
    in proportion to its length."""
    total = sum(int(m.n_frames) for m in media)
    if n <= 0 or total == 0:
        return []
    starts = np.cumsum([0] + [int(m.n_frames) for m in media])
    picks, seen = [], set()
    for k in range(min(n, total)):
        g = int((k + 0.5) * total / min(n, total))
        j = int(np.searchsorted(starts, g, side="right") - 1)
        key = (j, g - int(starts[j]))
        if key not in seen:
            seen.add(key)
            picks.append((media[j], key[1]))
    return picks


@dataclass
class ProposalReport:
    """What :func:`propose_frames` did: frames ``proposed``, ``no_face`` (no face found),
    ``kept_user`` (a user annotation there was left alone); ``ms_per_frame`` median."""

    proposed: list[tuple[str, int]] = field(default_factory=list)
    no_face: list[tuple[str, int]] = field(default_factory=list)
    kept_user: list[tuple[str, int]] = field(default_factory=list)
    ms_per_frame: float = 0.0
    accepted: bool = False

    def to_dict(self) -> dict:
        return asdict(self)


def propose_frames(project, frames: Sequence[tuple[object, int]], *, proposer=None,
                   accept: bool = False, progress: ProgressFn | None = None,
                   cancel: CancelFn | None = None) -> ProposalReport:
    """Propose iBUG-68 landmarks on ``frames`` ((media, frame) pairs) of ``project`` and store
    them (module docstring). Each frame is one transaction: a cancel keeps what was stored."""
    from core.shape.proposals import LandmarkProposer

    proposer = proposer or LandmarkProposer()
    rep = Reporter(progress, cancel)
    report = ProposalReport(accepted=accept)
    ms = []
    for k, (m, f) in enumerate(frames):
        rep.step(k / max(len(frames), 1), f"proposing {m.name} frame {f + 1}")
        user = project.get_landmarks(m, f, "user")
        if accept and user is not None:
            report.kept_user.append((m.name, f))
            continue
        p = proposer.best(project.read_frame(m, f))
        if p is None:
            report.no_face.append((m.name, f))
            continue
        ms.append(p.ms)
        source = f"dlib:box={','.join(map(str, p.box))}:score={p.score:.2f}"
        if accept:
            project.set_landmarks(m, f, p.points, provenance="accepted", scheme="ibug68",
                                  source=source)
        else:
            project.set_landmarks(m, f, p.points, provenance="detected", scheme="ibug68",
                                  source=source)
            if user is not None:
                report.kept_user.append((m.name, f))
        report.proposed.append((m.name, f))
    rep.step(1.0, f"{len(report.proposed)} frames proposed")
    report.ms_per_frame = float(np.median(ms)) if ms else 0.0
    return report


def accept_proposal(project, media, frame: int) -> bool:
    """Make the ``detected`` set of a frame the user's, as it is (provenance ``accepted``);
    False if the frame has no proposal."""
    d = project.get_landmarks(media, frame, "detected")
    if d is None:
        return False
    project.set_landmarks(media, frame, d.points, flags=d.flags, provenance="accepted",
                          scheme=d.scheme, source=d.source)
    return True

