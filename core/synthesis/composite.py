"""The synthesised face composited into the talker's own video (the re-compositing the paper's
conclusion proposes): head, hair and background from a recorded sentence, the face from the
synthesiser.

A :class:`Backdrop` is one of the talker's recorded sentences: its frames and the per-frame
head pose the codebook holds for it (the similarity of Eq. 1's model frame to the image, from
the tracked landmarks). Output frame ``i`` shows backdrop frame ``index[i]`` with the
synthesised face rendered at that frame's pose, so the face moves with the head. A backdrop
shorter than the utterance is played forward then backward (0, 1, ..., m-1, m-2, ..., 0, 1,
...): no jump, no frozen frame.

The face is blended with a feathered edge (:func:`feather_alpha`): the warped mask eroded by
``feather`` + 3 px and blurred with a Gaussian of sigma ``feather``, so the hull of the
landmarks does not show as a seam; ``feather=0`` pastes it hard, as the paper's face-on-black renders do.

Only the speech moves: with the codebook's speech space, the face's non-speech part (head
turn and nod that the similarity leaves in the shape, blinks, brows, the session's lighting)
is the backdrop frame's own, from its track (:meth:`Backdrop.own_motion`), so the face keeps
the recorded head's pose, blinks and colour.

Which sentence: the one asked for (e.g. a held-out sentence, to show the original and the
synthesis of the same words side by side), else the shortest training sentence at least as
long as the utterance, else the longest.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

__all__ = ["Backdrop", "talker_backdrop", "feather_alpha", "pingpong_index"]


def pingpong_index(m: int, n: int) -> np.ndarray:
    """``(n,)`` int: frames of an ``m``-frame clip played forward then backward, repeated."""
    if m <= 0:
        raise ValueError("the backdrop has no frames")
    if m == 1:
        return np.zeros(n, int)
    period = np.r_[np.arange(m), np.arange(m - 2, 0, -1)]
    return period[np.arange(n) % len(period)]


def feather_alpha(mask: np.ndarray, feather: float) -> np.ndarray:
    """``(H, W)`` float32 alpha in [0, 1] from the face ``mask`` (H, W) bool: eroded by
    ``round(feather) + 3`` px then blurred with sigma ``feather`` px (0: the mask as it is), so
    it is 0 outside the mask, under 0.05 on its edge, and reaches 1 about ``3 * feather + 3`` px
    inside it. The extra 3 px keep out the warp's outermost pixels, which mix in the reference
    frame's border: with an erosion of ``feather`` alone they drew a thin dark line along the
    top of the brows on GRID composites."""
    a = mask.astype(np.float32)
    if feather <= 0:
        return a
    r = max(1, int(round(feather))) + 3
    a = cv2.erode(a, np.ones((2 * r + 1, 2 * r + 1), np.uint8))
    return cv2.GaussianBlur(a, (0, 0), float(feather)) * mask    # nothing outside the face


@dataclass(eq=False)
class Backdrop:
    """The talker's video behind a synthesised face.

    Attributes
    ----------
    sentence : the recorded sentence (media name). path : its video file.
    frames : (m, H, W, 3) uint8, the sentence's frames (read once).
    poses : (m, 4) float, ``(a, b, tx, ty)`` of each frame (model frame -> image pixels).
    params : (m, K) float, each frame's own tracked raw ``(p, q)`` (None: unknown).
    """

    sentence: str
    path: Path
    frames: np.ndarray
    poses: np.ndarray
    params: np.ndarray | None = None

    def index(self, n: int) -> np.ndarray:
        """``(n,)`` the backdrop frame of each of ``n`` output frames (:func:`pingpong_index`)."""
        return pingpong_index(min(len(self.frames), len(self.poses)), n)

    def own_motion(self, codebook, params: np.ndarray) -> np.ndarray:
        """(n, K) raw: the speech part of ``params`` (n, K) with, at each output frame, the
        non-speech part of the backdrop frame it is drawn on (its head turn and nod, blinks,
        brows, lighting: :meth:`core.synthesis.speech_space.SpeechSpace.with_other`), so only
        the speech moves; ``params`` as they are without a speech space or tracked params."""
        speech = getattr(codebook, "speech", None)
        params = np.asarray(params, float)
        if speech is None or self.params is None or not len(params):
            return params
        own = self.params[self.index(len(params))]
        return speech.with_other(params, own)

    def for_frames(self, n: int) -> tuple[list[np.ndarray], np.ndarray]:
        """(``n`` background frames, ``(n, 4)`` poses) for an ``n``-frame utterance."""
        idx = self.index(n)
        return [self.frames[i] for i in idx], self.poses[idx]


def _choose(codebook, n: int, sentence: str | None) -> str:
    poses = codebook.poses
    if sentence is not None:
        if sentence not in poses:
            raise ValueError(f"no recorded sentence {sentence!r} in the codebook")
        return sentence
    train = [s for s, sp in zip(codebook.sentences, codebook.splits)
             if sp == "train" and s in poses]
    if not train:
        raise ValueError("the codebook has no recorded sentence to composite into")
    long = sorted((len(poses[s]), s) for s in train if len(poses[s]) >= n)
    return long[0][1] if long else max(train, key=lambda s: (len(poses[s]), s))


def talker_backdrop(directory, codebook, n: int, *, sentence: str | None = None) -> Backdrop:
    """The talker's recorded sentence to composite an ``n``-frame utterance into (module
    docstring), from the project store at ``directory``. ``ValueError`` naming the sentence
    if its video cannot be read."""
    from core.media.video import VideoError, VideoReader
    from core.store.project import Project

    sid = _choose(codebook, n, sentence)
    directory = Path(directory)
    if not Project.is_project(directory):
        raise ValueError(f"{directory}: not a project store; the talker's video is in one")
    with Project.open(directory) as p:
        try:
            path = Path(p.media_path(sid))
        except Exception as exc:
            raise ValueError(f"{directory}: no media {sid!r} for the backdrop ({exc})") from None
    poses = np.asarray(codebook.poses[sid], float)
    try:
        with VideoReader(path) as reader:
            frames = np.stack(list(reader.iter_frames(0, min(len(reader), len(poses)))))
    except VideoError as exc:
        raise ValueError(f"{path}: cannot read the backdrop video of {sid} ({exc})") from None
    own = codebook.trajectories[sid].values if sid in codebook.trajectories else None
    return Backdrop(sid, path, frames, poses[:len(frames)],
                    None if own is None else np.asarray(own, float)[:len(frames)])
