"""A target face: a new person's mean shape and mean appearance, in the talker's model.

From one or a few frames of the new person, with their landmarks in the model's scheme:

* **mean shape** ``t0`` (n_points, 2), model frame: each frame's landmarks aligned onto the
  talker's mean shape ``s0`` by a similarity and averaged (generalised Procrustes with
  ``s0``'s position, orientation and scale as the reference, a few rounds), then placed on
  ``s0`` by the least-squares similarity: the person's own face shape, in Eq. 1's frame.
* **mean appearance** ``A0'`` (n_pixels, 3) float32 RGB in [0, 1]: each frame warped to the
  talker's reference shape (the shape-normalised frame of Eq. 2) and averaged, inside the
  reference mask (the hull of the landmarks: the face and nothing around it).
* **poses** (k, 4) ``(a, b, tx, ty)``: where ``t0`` sits in each frame (model frame -> image
  pixels), so the animated face is put back where the person's face is.

The frames and their landmarks are kept too (a face can be re-derived for another model of
the same scheme: :meth:`TargetFace.for_model`), and for a video the landmarks of every frame
(``track``), from which the per-frame head pose of a video backdrop is taken.

Stored arrays (:meth:`TargetFace.to_arrays`, :mod:`core.faces.storage`): ``images`` (k, H, W,
3) uint8, ``points`` (k, n_points, 2) float64 px, ``frames`` (k,) int64, ``track`` (m,
n_points, 2) float64 px (m = 0 for a still; NaN where no face was found), ``mean_shape``
(n_points, 2), ``mean_appearance`` (n_pixels, 3) float32, ``poses`` (k, 4).
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass, field, replace

import numpy as np

from core.shape.align import procrustes

__all__ = ["FaceError", "TargetFace", "build_face", "align_mean", "model_key", "ARRAY_NAMES"]

ARRAY_NAMES = ("images", "points", "frames", "track", "mean_shape", "mean_appearance", "poses")


class FaceError(ValueError):
    """A target face that cannot be made or used (the message names the source and the fix)."""


def model_key(model) -> str:
    """A short fingerprint of the model a face's means belong to (its mean shape, reference
    frame and mean appearance): 16 hex digits."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(model.shape.pca.mean, np.float64).tobytes())
    h.update(np.asarray(model.reference.params(), np.float64).tobytes())
    h.update(np.ascontiguousarray(model.appearance.pca.mean, np.float32).tobytes())
    return h.hexdigest()[:16]


@dataclass(eq=False)
class TargetFace:
    """A new person as the model sees them (module docstring for the arrays).

    Attributes
    ----------
    name, source : the face's name and the image or video it came from.
    images : (k, H, W, 3) uint8. points : (k, n_points, 2) float px. frames : (k,) int.
    track : (m, n_points, 2) float px, every frame of a video source (m = 0 for a still).
    mean_shape : (n_points, 2) model frame. mean_appearance : (n_pixels, 3) float32.
    poses : (k, 4) ``(a, b, tx, ty)``. key : :func:`model_key` of the model of the means.
    settings : JSON-serialisable provenance (landmark source, fps, notes...).
    """

    name: str
    source: str
    images: np.ndarray
    points: np.ndarray
    frames: np.ndarray
    track: np.ndarray
    mean_shape: np.ndarray
    mean_appearance: np.ndarray
    poses: np.ndarray
    key: str
    settings: dict = field(default_factory=dict)

    @property
    def n_frames(self) -> int:
        return int(len(self.images))

    @property
    def frame_size(self) -> tuple[int, int]:
        """(H, W) of the person's frames."""
        return tuple(int(v) for v in self.images.shape[1:3])

    def for_model(self, model) -> "TargetFace":
        """This face with its means re-derived for ``model`` (itself if they already are)."""
        if self.key == model_key(model):
            return self
        if self.points.shape[1] != model.n_points:
            raise FaceError(f"face {self.name!r} has {self.points.shape[1]} landmarks, the model "
                            f"{model.n_points}: add the face again for this model's scheme")
        return build_face(model, self.images, self.points, name=self.name, source=self.source,
                          frames=self.frames, track=self.track, settings=self.settings)

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The arrays to store (module docstring)."""
        return {"images": np.asarray(self.images, np.uint8),
                "points": np.asarray(self.points, np.float64),
                "frames": np.asarray(self.frames, np.int64),
                "track": np.asarray(self.track, np.float64),
                "mean_shape": np.asarray(self.mean_shape, np.float64),
                "mean_appearance": np.asarray(self.mean_appearance, np.float32),
                "poses": np.asarray(self.poses, np.float64)}

    @classmethod
    def from_arrays(cls, name: str, arrays: dict, *, source: str = "",
                    settings: dict | None = None) -> "TargetFace":
        """A face from stored arrays; :class:`FaceError` naming what is missing or malformed."""
        missing = [a for a in ARRAY_NAMES if a not in arrays]
        if missing:
            raise FaceError(f"face {name!r}: stored arrays lack {', '.join(missing)}")
        a = {k: np.asarray(arrays[k]) for k in ARRAY_NAMES}
        k, n = a["points"].shape[:2] if a["points"].ndim == 3 else (0, 0)
        ok = (a["images"].ndim == 4 and len(a["images"]) == k > 0 and a["points"].shape[2] == 2
              and a["mean_shape"].shape == (n, 2) and a["poses"].shape == (k, 4)
              and a["mean_appearance"].ndim == 2 and a["mean_appearance"].shape[1] == 3)
        if not ok:
            raise FaceError(f"face {name!r}: stored arrays are malformed "
                            f"(images {a['images'].shape}, points {a['points'].shape})")
        settings = dict(settings or {})
        return cls(name, source, a["images"].astype(np.uint8), a["points"].astype(float),
                   a["frames"].astype(int), a["track"].astype(float).reshape(-1, n, 2),
                   a["mean_shape"].astype(float), a["mean_appearance"].astype(np.float32),
                   a["poses"].astype(float), str(settings.get("model_key", "")), settings)

    def renamed(self, name: str) -> "TargetFace":
        return replace(self, name=name)


def align_mean(reference: np.ndarray, points: np.ndarray, rounds: int = 5
               ) -> tuple[np.ndarray, np.ndarray]:
    """The mean of shapes ``points`` (k, n_points, 2) px in the frame of ``reference``.

    Generalised Procrustes with the talker's mean ``reference`` (n_points, 2, model frame)
    fixing position, orientation and scale: the shapes are aligned onto the current mean, the
    mean is re-placed on ``reference`` by a similarity, ``rounds`` times.

    Returns ``(t0 (n_points, 2) model frame, poses (k, 4) (a, b, tx, ty) t0 -> each frame)``.
    """
    X = np.asarray(points, float)
    ref = np.asarray(reference, float)
    mean = ref
    for _ in range(max(1, int(rounds))):
        aligned = np.stack([procrustes(x, mean).apply(x) for x in X])
        new = aligned.mean(axis=0)
        new = procrustes(new, ref).apply(new)
        done = np.abs(new - mean).max() < 1e-10
        mean = new
        if done:
            break
    poses = np.stack([procrustes(mean, x).params() for x in X])
    return mean, poses


def build_face(model, images, points, *, name: str = "face", source: str = "",
               frames=None, track=None, settings: dict | None = None) -> TargetFace:
    """A :class:`TargetFace` from ``images`` (k of (H, W, 3) uint8 RGB, one size) and their
    landmarks ``points`` (k, n_points, 2) px in the model's scheme.

    ``frames``: their indices in the source (default 0..k-1); ``track``: (m, n_points, 2)
    landmarks of every frame of a video source (default none, a still).
    """
    imgs = np.stack([np.asarray(i) for i in images]) if len(images) else np.zeros((0, 1, 1, 3))
    P = np.asarray(points, float)
    who = f"face {name!r}" + (f" ({source})" if source else "")
    if len(imgs) == 0:
        raise FaceError(f"{who}: no frame with landmarks to make the face from")
    if imgs.ndim != 4 or imgs.shape[3] != 3 or imgs.dtype != np.uint8:
        raise FaceError(f"{who}: frames must be (H, W, 3) uint8 RGB, got {imgs.shape} "
                        f"{imgs.dtype}")
    if P.shape != (len(imgs), model.n_points, 2):
        raise FaceError(f"{who}: expected ({len(imgs)}, {model.n_points}, 2) landmarks for the "
                        f"model's scheme, got {P.shape}")
    if not np.isfinite(P).all():
        raise FaceError(f"{who}: landmarks with missing (NaN) points; correct them first")
    t0, poses = align_mean(model.shape.mean_shape, P)
    app = np.zeros((model.appearance.n_pixels * 3,), np.float64)
    for img, x in zip(imgs, P):
        app += model.appearance.sample(img, x)
    app = (app / len(imgs)).astype(np.float32).reshape(-1, 3)
    n = model.n_points
    tr = np.zeros((0, n, 2)) if track is None else np.asarray(track, float).reshape(-1, n, 2)
    fr = np.arange(len(imgs)) if frames is None else np.asarray(frames, int)
    key = model_key(model)
    st = dict(settings or {})
    st.update(model_key=key, n_points=n, scheme=getattr(model.scheme, "name", None),
              frame_size=list(imgs.shape[1:3]), n_frames=int(len(imgs)))
    return TargetFace(name, str(source), imgs, P, fr, tr, t0, app, poses, key, st)
