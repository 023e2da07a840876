"""The Evaluate view: the paper's viewing tests (Section 5) -- design a test and render its
stimuli, run viewers' sessions (only the stimulus, a 1-50 slider, every rating committed at
once, resumable), and read the tables (Table 2, Tables 3-5, Dunn-Holm) with the distribution
plot. :class:`EvaluateView` wires small panels that own their widgets and emit signals.
"""
from workbench.views.evaluate.view import EvaluateView

__all__ = ["EvaluateView"]
