"""Each mode's share of speech for the Model view (issue 21): from the project's codebook when
it was built on the model shown.

The codebook's speech space (:class:`core.synthesis.speech_space.SpeechSpace`) splits the
parameters into the directions the phone context predicts (speech) and the rest (head turn and
nod, blinks, brows, lighting); ``speech.mode_share()`` is each model parameter's share of
variance in the speech directions, shape modes first. A plain function without Qt.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["speech_shares", "SHARE_TOOLTIP", "UNUSED_TOOLTIP", "UNUSED_VARIANCE"]

SHARE_TOOLTIP = ("Share of this mode's variance in the directions the phone context predicts "
                 "(the speech part, from the codebook built on this model); head turn, nod, "
                 "blinks and lighting are the rest")
#: a mode whose variance over the codebook's frames is below this share of the model's own
#: (sd below 0.1 of the model's) hardly moves in the tracks: its share of speech is not shown
UNUSED_VARIANCE = 0.01
UNUSED_TOOLTIP = ("The codebook's tracked frames hardly vary along this mode (sd under 0.1 of "
                  "the model's: the tracker fits fewer modes than the model has), so its share "
                  "of speech is unknown")


def speech_shares(directory, model, row) -> tuple[np.ndarray | None, np.ndarray | None, str]:
    """``(shape shares, appearance shares, note)`` for ``model`` (stored as ``row``, a
    ``ModelRow`` or None) from ``directory/codebook.npz``; the shares are None (and ``note``
    says why) when there is no codebook, it has no speech split, or it was built on another
    model; a share is NaN for a mode the tracked frames hardly vary along
    (:data:`UNUSED_VARIANCE`)."""
    from workbench.views.synthesis.loading import NotReady, read_codebook

    if directory is None or model is None:
        return None, None, ""
    try:
        cb = read_codebook(Path(directory))
    except NotReady:
        return None, None, "no codebook yet: build one to see each mode's share of speech"
    s = cb.settings
    k, K = model.shape.n_modes, model.shape.n_modes + model.appearance.n_modes
    built_on = s.get("model_id")
    same = (row is not None and built_on is not None and int(built_on) == row.id
            and s.get("model_file", f"arrays/{row.file_hash}.npz")
            == f"arrays/{row.file_hash}.npz")
    if not same or cb.n_shape != k or len(cb.scale) != K:
        name = s.get("model_name") or s.get("model_file") or "another model"
        return None, None, (f"the codebook was built on {name}"
                            + (f" (id {built_on})" if built_on is not None else "")
                            + ", not this model: build it again to see each mode's share of "
                            "speech")
    if cb.speech is None:
        return None, None, ("the codebook was built without a speech split: build it again "
                            "to see each mode's share of speech")
    share = np.asarray(cb.speech.mode_share(), float)
    unused = cb.speech.mode_variance() < UNUSED_VARIANCE
    share[unused] = np.nan                        # shown as "speech -" (set_speech)
    note = (f"speech %: each mode's share in the {cb.speech.n_speech} of {K} directions the "
            "phone context predicts (codebook.npz)")
    if unused.any():
        note += (f"; {int(unused.sum())} modes hardly vary in the tracked frames (-: the "
                 "tracker fits fewer modes)")
    return share[:k], share[k:], note
