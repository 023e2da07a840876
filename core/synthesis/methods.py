"""One entry point for every synthesiser: unit selection (the paper's per-phone choice or the
sentence-level search) and the learned sliding-window predictor, and the project's stored
predictor.

``method="unit"``   :func:`core.synthesis.synthesize_parameters` with ``selection``
                    ``"search"`` (the whole sentence planned, :mod:`core.synthesis.
                    sentence_search`; the default) or ``"paper"`` (Eq. 5 phone by phone).
``method="learned"`` :func:`core.synthesis.learned.synthesize_learned` with the project's
                    predictor (``PROJECT/predictor.npz``, :func:`project_predictor`).

Both give a :class:`core.synthesis.SynthResult` whose non-speech part rests at the talker's
neutral values; compositing into a recording gives it that recording's own
(:meth:`core.synthesis.composite.Backdrop.own_motion`).
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

__all__ = ["synthesize", "project_predictor", "train_project_predictor", "METHODS",
           "SELECTIONS", "PREDICTOR_FILE", "DEFAULTS"]

METHODS = ("unit", "learned")
SELECTIONS = ("search", "paper")
PREDICTOR_FILE = "predictor.npz"


#: ``(N, C)`` by selection when not given: the paper's N = 3 triphones; the search blends 5
#: paths with two phones of context each side (GRID s1 held out: r_open 0.880 -> 0.890).
DEFAULTS = {"paper": (3, 1), "search": (5, 2)}


def synthesize(codebook, segments, *, method: str = "unit", selection: str = "search",
               n_best: int | None = None, context: int | None = None, smoothing="gcv",
               fps: float = 25.0, exclude_sentences: Sequence[str] = (), predictor=None):
    """The parameter trajectory of an utterance by ``method`` (module docstring).
    ``n_best``, ``context``: :data:`DEFAULTS` of the selection when None.
    ``predictor``: the :class:`~core.synthesis.learned.Predictor` for ``"learned"``."""
    from core.synthesis.unit_selection import SynthError, synthesize_parameters

    if method not in METHODS:
        raise SynthError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if method == "learned":
        from core.synthesis.learned import synthesize_learned

        if predictor is None:
            raise SynthError("no learned predictor: train one first (workbench predictor "
                             "PROJECT, or Train predictor in the Synthesis view)")
        if getattr(codebook, "speech", None) is None:
            raise SynthError("the codebook has no speech space; rebuild it "
                             "(workbench codebook PROJECT)")
        return synthesize_learned(predictor, codebook, segments, fps=fps)
    if selection not in SELECTIONS:
        raise SynthError(f"selection must be one of {', '.join(SELECTIONS)}, got {selection!r}")
    if selection == "search" and getattr(codebook, "speech", None) is None:
        selection = "paper"            # a codebook from before the speech space
    n_best = DEFAULTS[selection][0] if n_best is None else int(n_best)
    context = DEFAULTS[selection][1] if context is None else int(context)
    return synthesize_parameters(codebook, segments, n_best=n_best, context=context,
                                 smoothing=smoothing, fps=fps,
                                 exclude_sentences=exclude_sentences,
                                 method="search" if selection == "search" else "paper")


def project_predictor(directory, codebook=None):
    """``(predictor or None, note or None)``: ``PROJECT/predictor.npz`` if it was trained on
    the project's current codebook (its SHA-256 is recorded at training); a note says why
    there is none or why it is out of date."""
    from core.synthesis.learned import load_current

    path = Path(directory) / PREDICTOR_FILE
    if not path.exists():
        return None, None
    return load_current(path, codebook, retrain="workbench predictor PROJECT")


def train_project_predictor(directory, *, progress=None, cancel=None, **kwargs):
    """Train the sliding-window predictor on ``PROJECT/codebook.npz``'s training sentences and
    save it as ``PROJECT/predictor.npz`` (atomically); returns ``(predictor, path)``."""
    from core.synthesis.codebook import Codebook, _sha256
    from core.synthesis.learned import train_predictor

    directory = Path(directory)
    cb_file = directory / "codebook.npz"
    codebook = Codebook.load(cb_file)
    pred = train_predictor(codebook, progress=progress, cancel=cancel, **kwargs)
    pred.info["codebook_sha256"] = _sha256(cb_file)
    path = directory / PREDICTOR_FILE
    pred.save(path)
    return pred, path
