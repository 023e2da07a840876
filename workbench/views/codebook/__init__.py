"""The Codebook view: inspect the synthesis codebook a project's talking face is synthesised
from (paper Sections 3-3.1) -- the phoneme similarity matrix ``S`` as a heatmap (ARPAbet order
or grouped by viseme), each phoneme's most similar phonemes (Table 1), one phoneme's
observations, and a sentence's trajectory over its word and phone tiers, a click on a phone
taking the session to its frames -- and build it in the background. The view
(:class:`CodebookView`) holds the state and wires small panels that own their widgets and emit
signals.
"""
from workbench.views.codebook.view import CodebookView

__all__ = ["CodebookView"]
