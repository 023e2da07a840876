"""Automatic iBUG-68 landmark proposals: dlib's frontal face detector and its 68-point shape
predictor (Kazemi & Sullivan 2014, an ensemble of regression trees), to start annotation from.

The predictor file is ``shape_predictor_68_face_landmarks.dat`` from the
``face-recognition-models`` package; dlib comes from ``dlib-bin`` (a wheel, no compiler). Both
are optional (``pip install 'talking-face-workbench[proposals]'``): without them
:func:`proposals_available` says why and the workbench works on without proposals.

**Licence.** The predictor was trained on the iBUG 300-W data set, whose licence excludes
commercial use: proposals made with it are for research. Its 68 points are iBUG-68 in the usual
order, so they are stored under the ``ibug68`` scheme as they are.

Proposals are stored with their own provenance (``detected``, :mod:`core.store`) until the user
accepts them (``accepted``) or corrects them, so they never pass for hand annotation.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

__all__ = ["LandmarkProposer", "Proposal", "proposals_available", "PROPOSAL_LICENCE",
           "INSTALL_PROPOSALS"]

INSTALL_PROPOSALS = "pip install dlib-bin face-recognition-models"
PROPOSAL_LICENCE = ("dlib's 68-point predictor was trained on iBUG 300-W, whose licence "
                    "excludes commercial use")


def proposals_available() -> tuple[bool, str]:
    """``(True, "")`` if dlib and the predictor file are installed, else ``(False, why)``."""
    try:
        import dlib  # noqa: F401
        import face_recognition_models  # noqa: F401
    except ImportError as exc:
        return False, f"automatic proposals need dlib and its predictor ({exc.name} is not " \
                      f"installed; {INSTALL_PROPOSALS})"
    return True, ""


@dataclass(frozen=True)
class Proposal:
    """One face's proposal: ``points`` (68, 2) float, x then y, 0-based pixels; ``box``
    (left, top, right, bottom) pixels of the detection; ``score`` the detector's confidence;
    ``ms`` the time it took (detection and prediction)."""

    points: np.ndarray
    box: tuple[int, int, int, int]
    score: float
    ms: float


class LandmarkProposer:
    """dlib's detector and predictor, loaded once (~0.5 s); :meth:`propose` per frame.

    Parameters
    ----------
    upsample : how many times the detector upsamples the image (1 finds faces down to ~40 px
        wide; each step costs ~4x).
    """

    def __init__(self, upsample: int = 1):
        ok, why = proposals_available()
        if not ok:
            raise RuntimeError(why)
        import dlib
        import face_recognition_models

        self.upsample = int(upsample)
        self._detect = dlib.get_frontal_face_detector()
        self._predict = dlib.shape_predictor(
            face_recognition_models.pose_predictor_model_location())
        self._rect = dlib.rectangle

    def propose(self, image: np.ndarray) -> list[Proposal]:
        """The faces in ``image`` ((H, W, 3) uint8 RGB or (H, W) grey), largest first."""
        t0 = time.perf_counter()
        img = np.ascontiguousarray(image, dtype=np.uint8)
        boxes, scores, _ = self._detect.run(img, self.upsample, 0.0)
        out = []
        for box, score in zip(boxes, scores):
            shape = self._predict(img, box)
            pts = np.array([(p.x, p.y) for p in shape.parts()], dtype=np.float64)
            out.append((box, float(score), pts))
        ms = (time.perf_counter() - t0) * 1e3
        out.sort(key=lambda b: -(b[0].width() * b[0].height()))
        return [Proposal(pts, (b.left(), b.top(), b.right(), b.bottom()), s, ms)
                for b, s, pts in out]

    def best(self, image: np.ndarray) -> Proposal | None:
        """The largest face's proposal, or None if no face is found."""
        found = self.propose(image)
        return found[0] if found else None
