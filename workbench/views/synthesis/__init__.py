"""The Synthesis view: type a sentence (or give a phone file, audio with its transcript, or a
held-out sentence of the codebook), synthesise the talking face by unit selection from the
project's codebook (paper Section 4), watch it with its sound, compare its parameter
trajectories (Fig. 3) and the units chosen, and export it as mp4, PNG frames or CSV. The view
(:class:`SynthView`) holds the state and wires small panels that own their widgets and emit
signals.
"""
from workbench.views.synthesis.view import SynthView

__all__ = ["SynthView"]
