"""The Avatar view: the 2.5D avatar of paper Section 6 (a generic 3D face mesh driven by the
synthesis through Eq. 6-7, textured with the synthesised appearance) speaking an utterance
with its audio, turned by sliders or the mouse, with wireframe, texture and constrained-vertex
switches, exported as mp4 along a pose path; and the landmark-to-vertex correspondence editor.
"""
from workbench.views.avatar.view import AvatarView

__all__ = ["AvatarView"]
