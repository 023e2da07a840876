"""The Model view: train the project's face model (shape and appearance PCA, Cootes' active
appearance model) from its annotated frames in the background, see the variance each mode
explains, and browse the modes -- one slider per shape or appearance mode, in standard
deviations, the synthesised face following -- animate one, and export the face as a PNG or a
mode's sweep as a GIF or mp4. The training panel is shared with the Track view's retraining.
"""
from workbench.views.model.view import ModelView

__all__ = ["ModelView"]
