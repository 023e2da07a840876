"""The avatar's checks and figures (issue 15, item 7): at zero pose through an orthographic
camera the rendered constrained vertices land on the 2D synthesis landmarks and the rendered
face matches the 2D render; Eq. 7's product equals a direct evaluation of the sum; and the
effect of Eq. 7's length scale.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import binary_erosion

from core.avatar.deform import PIGHIN_LENGTH, RBFDeformer
from core.shape.align import Similarity

__all__ = ["ZeroPoseCheck", "zero_pose_check", "eq7_check", "scale_effect", "psnr",
           "draw_scale_plot"]


def psnr(a: np.ndarray, b: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Peak signal-to-noise ratio, dB, of uint8 images ``a`` and ``b`` (inside ``mask``)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if mask is not None:
        a, b = a[mask], b[mask]
    mse = float(np.mean((a - b) ** 2))
    return float("inf") if mse == 0 else 10.0 * np.log10(255.0 ** 2 / mse)


@dataclass
class ZeroPoseCheck:
    """Per-frame figures: ``psnr`` (n,) dB inside the face (the 2D face mask eroded by
    ``erode`` px); ``projection_error`` (n,) px, the largest distance between a constrained
    vertex as the GPU projects it and its 2D synthesis landmark."""

    psnr: np.ndarray
    projection_error: np.ndarray
    erode: int

    def summary(self) -> dict:
        return {"frames": int(len(self.psnr)), "psnr_db_min": round(float(self.psnr.min()), 2),
                "psnr_db_median": round(float(np.median(self.psnr)), 2),
                "projection_error_px_max": float(self.projection_error.max()),
                "mask_erosion_px": self.erode}


def zero_pose_check(model, params, pose, size, *, n_shape: int | None = None, erode: int = 2,
                    avatar=None, frames2d=None) -> ZeroPoseCheck:
    """Render ``params`` (n, K) with the avatar (orthographic, zero head pose, placed by the 2D
    ``pose`` (a Similarity, model frame -> image)) and with the 2D synthesis
    (``core.synthesis.render_frames``, or ``frames2d`` if given) in ``size`` (H, W) frames."""
    from core.avatar.animation import Avatar
    from core.synthesis.evaluation import landmark_track
    from core.synthesis.render import pose_track, render_frames

    P = np.atleast_2d(np.asarray(params, float))
    k = model.shape.n_modes if n_shape is None else int(n_shape)
    if not isinstance(pose, Similarity):
        pose = Similarity.from_params(np.asarray(pose, float).reshape(-1)[:4])
    place = pose.compose(model.reference.inverse())
    H, W = int(size[0]), int(size[1])
    own = avatar is None
    av = Avatar(model, size=(H, W), kind="orthographic", placement=place) if own else avatar
    try:
        if frames2d is None:
            frames2d = render_frames(model, P, n_shape=k, pose=pose, size=(H, W))
        lm = landmark_track(model, P[:, :k], pose_track(pose, len(P)))
        warp, ones = model.appearance.warp, np.ones(model.appearance.warp.n_pixels, np.float32)
        ps, errs = [], []
        for i, (row, ref) in enumerate(zip(P, frames2d)):
            img = av.frame(row)
            mask = binary_erosion(warp.from_base(ones, lm[i], (H, W))[1], iterations=erode)
            ps.append(psnr(img, ref, mask))
            got = av.renderer.project(av.camera)[av.mesh.constrained]
            errs.append(float(np.linalg.norm(got - lm[i], axis=1).max()))
    finally:
        if own:
            av.release()
    return ZeroPoseCheck(np.array(ps), np.array(errs), erode)


def eq7_check(deformer: RBFDeformer, U) -> dict:
    """Largest differences (px) between the per-frame product ``W u`` and Eq. 7 summed
    directly (``sum_i c_i phi(||p - p_i||)``, ``c = Phi^-1 u``) over the unconstrained
    vertices, and between ``W u`` and ``u`` at the constrained ones, over frames ``U``
    (n, n_points, d)."""
    free = np.setdiff1d(np.arange(len(deformer.rest)), deformer.constrained)
    worst_free = worst_fixed = 0.0
    for u in np.asarray(U, float):
        D = deformer.displacements(u)
        direct = deformer.evaluate(deformer.rest[free], deformer.coefficients(u))
        worst_free = max(worst_free, float(np.abs(D[free] - direct).max()))
        worst_fixed = max(worst_fixed, float(np.abs(D[deformer.constrained] - u).max()))
    return {"unconstrained_vs_direct_px": worst_free, "constrained_vs_u_px": worst_fixed,
            "frames": int(len(U))}


def scale_effect(adapted, U, lengths=(8, 16, 32, 64, 128, 256, 512)) -> list[dict]:
    """How Eq. 7's length scale shapes the deformation, over frames ``U`` (n, n_points, 2):

    * ``loo_rms_px``: leave-one-out error, each constrained vertex's displacement predicted
      from the others' (Rippa's shortcut ``c_i / (Phi^-1)_ii``): how well the field
      interpolates between landmarks;
    * ``reach_px``: median over landmarks of the radius (3-D, reference px) beyond which a
      landmark's own influence (its column of ``W``) stays under 10 %: how far one landmark
      drags the face; ``reach_face``: the same over the mean shape's width;
    * ``condition``: of Phi (the numerical price of long scales).
    """
    rest, idx = adapted.rest, adapted.constrained
    U = np.asarray(U, float)
    width = float(np.ptp(adapted.mean_landmarks[:, 0]))
    out = []
    for L in lengths:
        d = RBFDeformer(rest, idx, float(L))
        inv = np.linalg.inv(np.exp(-_dist(rest[idx]) / float(L)))
        # Rippa (1999): leaving point i out of an interpolant errs by c_i / (Phi^-1)_ii there
        loo = np.einsum("pq,fqd->fpd", inv, U) / np.diag(inv)[None, :, None]
        r = np.linalg.norm(rest[:, None, :] - rest[idx][None], axis=2)      # (n_v, n_points)
        radius = np.where(np.abs(d.weights) > 0.1, r, 0.0).max(axis=0)
        reach = float(np.median(radius))
        out.append({"length_px": float(L), "loo_rms_px": float(np.sqrt((loo ** 2).sum(-1).mean())),
                    "reach_px": reach, "reach_face": reach / width, "condition": d.condition,
                    "pighin": bool(L == PIGHIN_LENGTH)})
    return out


def _dist(P):
    return np.linalg.norm(P[:, None] - P[None], axis=2)


def draw_scale_plot(rows: list[dict], path, *, title: str = "") -> None:
    """A PNG plot of :func:`scale_effect`: leave-one-out error (red) and reach as a share of
    the face width (blue) against the length scale (log axis); the paper's 64 px marked."""
    import cv2
    from PIL import Image

    W, H, l, r, t, b = 720, 420, 70, 70, 40, 60
    img = np.full((H, W, 3), 255, np.uint8)
    L = np.log2([row["length_px"] for row in rows])
    e = np.array([row["loo_rms_px"] for row in rows])
    f = np.array([row["reach_face"] for row in rows])
    fmax = max(1.0, float(np.ceil(f.max() * 4) / 4))
    X = l + (L - L.min()) / max(np.ptp(L), 1e-9) * (W - l - r)
    cv2.rectangle(img, (l, t), (W - r, H - b), (0, 0, 0), 1)
    font = cv2.FONT_HERSHEY_SIMPLEX
    emax = float(e.max()) * 1.1 or 1.0
    for x, row in zip(X, rows):
        cv2.line(img, (int(x), H - b), (int(x), H - b + 5), (0, 0, 0), 1)
        cv2.putText(img, f"{row['length_px']:g}", (int(x) - 12, H - b + 20), font, 0.45,
                    (0, 0, 0), 1)
        if row["pighin"]:
            cv2.line(img, (int(x), t), (int(x), H - b), (120, 120, 120), 1)
            cv2.putText(img, "paper: exp(-r/64)", (int(x) + 4, t + 15), font, 0.45,
                        (90, 90, 90), 1)
    ye = H - b - e / emax * (H - t - b)
    yf = H - b - f / fmax * (H - t - b)
    for ys, colour in ((ye, (200, 30, 30)), (yf, (30, 60, 200))):
        pts = np.c_[X, ys].astype(np.int32)
        cv2.polylines(img, [pts], False, colour, 2, cv2.LINE_AA)
        for p in pts:
            cv2.circle(img, tuple(int(v) for v in p), 4, colour, -1)
    for k in range(5):
        y = int(H - b - k / 4 * (H - t - b))
        cv2.putText(img, f"{emax * k / 4:.2f}", (8, y + 4), font, 0.4, (200, 30, 30), 1)
        cv2.putText(img, f"{fmax * k / 4:.2f}", (W - r + 8, y + 4), font, 0.4, (30, 60, 200), 1)
    cv2.putText(img, "length scale of phi(r) = exp(-r/L), reference-frame px (log)",
                (l, H - 15), font, 0.45, (0, 0, 0), 1)
    cv2.putText(img, "leave-one-out error, px", (l + 5, t - 10), font, 0.45, (200, 30, 30), 1)
    cv2.putText(img, "reach of one landmark / face width", (W - r - 290, t - 10), font, 0.45,
                (30, 60, 200), 1)
    if title:
        cv2.putText(img, title, (l + 5, H - b - 12), font, 0.45, (0, 0, 0), 1)
    Image.fromarray(img).save(path)
