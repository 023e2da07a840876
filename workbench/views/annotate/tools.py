"""Tools of the Annotate view that make a frame's landmarks from elsewhere: copy the previous
annotated frame, propagate to the next by optical flow, fit the current model keeping the
fixed points. Functions of the view (its session, state, image and ``commit``); each result
is one undoable command.
"""
from __future__ import annotations

import numpy as np

from workbench.commands import LandmarkState, SetLandmarksCommand, state_of
from workbench.items import FIXED

__all__ = ["copy_previous", "propagate", "fit_model"]


def copy_previous(view) -> None:
    m = view.session.media
    if m is None:
        return
    frames = view.session.project.annotated_frames(m.id)
    prev = frames[frames < view.session.frame]
    if not len(prev):
        view.session.status.emit("No earlier annotated frame to copy from")
        return
    row = view.session.project.get_landmarks(m.id, int(prev[-1]), kind="user")
    st = state_of(row)
    st = LandmarkState(st.points, st.flags & ~np.uint8(FIXED), "manual", st.scheme)
    view.commit(st, f"Copy landmarks of frame {int(prev[-1]) + 1}")


def propagate(view) -> None:
    """Track the points to the next frame with pyramidal Lucas-Kanade; go there."""
    import cv2

    m, p = view.session.media, view.session.project
    if m is None or view.state is None or view.session.frame + 1 >= m.n_frames:
        return
    nxt = view.session.frame + 1
    a = cv2.cvtColor(p.read_frame(m, view.session.frame), cv2.COLOR_RGB2GRAY)
    b = cv2.cvtColor(p.read_frame(m, nxt), cv2.COLOR_RGB2GRAY)
    pts = view.state.points
    ok = np.isfinite(pts).all(axis=1)
    new = pts.copy()
    moved, status, _ = cv2.calcOpticalFlowPyrLK(a, b, pts[ok].astype(np.float32).reshape(-1, 1, 2),
                                                None, winSize=(21, 21), maxLevel=3)
    good = status.ravel() == 1
    tracked = moved.reshape(-1, 2)
    idx = np.flatnonzero(ok)
    new[idx[good]] = tracked[good]
    st = LandmarkState(new, view.state.flags & ~np.uint8(FIXED), "manual", view.state.scheme)
    before = state_of(p.get_landmarks(m.id, nxt, kind="user"))
    view.session.undo_stack.push(SetLandmarksCommand(view.session, m.id, nxt, before, st,
                                                     f"Propagate to frame {nxt + 1}"))
    view.session.set_frame(nxt)


def fit_model(view) -> None:
    """Fit the current model from the current points; user-fixed points stay put."""
    model = view.session.model
    grey = view.state is None and view.predicted is not None \
        and getattr(view, "predicted_kind", "") in ("template", "detected")
    if model is None or (view.state is None and not grey) or view.image is None:
        view.session.status.emit("Fitting needs a model (Model view) and placed points")
        return
    st = (view.predicted if grey else view.state).copy()
    pts = st.points
    if not np.isfinite(pts).all() or model.n_points != len(pts):
        view.session.status.emit("Fitting needs every point placed with the model's scheme")
        return
    fixed = (st.flags & FIXED).astype(bool)
    res = view.session.fitter().fit(view.image, pts,
                                    fixed=(fixed, pts.copy()) if fixed.any() else None)
    new = np.where(fixed[:, None], pts, res.landmarks)
    if grey:        # a fit of a grey shape stays grey: still not checked by the user
        from workbench.views.annotate.review import GreyShapeCommand

        m = view.session.media
        source = view.session.project.get_landmarks(m.id, view.session.frame, "detected").source
        view.session.undo_stack.push(GreyShapeCommand(
            view.session, m.id, view.session.frame,
            LandmarkState(new, st.flags, "detected", st.scheme),
            source if source.endswith("+fit") else source + "+fit", "Fit model"))
        return
    view.commit(LandmarkState(new, st.flags, st.provenance, st.scheme), "Fit model")
