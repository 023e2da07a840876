"""The avatar of one talker: the adapted mesh, its dynamic texture and a renderer, driven by
synthesis parameter trajectories (paper Section 6), with head pose per frame.

:class:`Avatar` renders frames of ``params`` (n, K) raw ``(p, q)`` (as
:func:`core.synthesis.render_frames` takes them): Eq. 1 gives each frame's landmarks, Eq. 6-7
deform the mesh, Eq. 2 gives its texture, and the head pose turns it. :func:`pose_path`
makes per-frame poses from key poses (``"0:-30,1.5:30"``: seconds to degrees), and
:func:`render_avatar_video` writes an mp4 with the utterance's audio.
"""
from __future__ import annotations

import numpy as np

from core.avatar.adapt import adapt_mesh
from core.avatar.camera import Camera, HeadPose
from core.avatar.deform import PIGHIN_LENGTH
from core.avatar.renderer import AvatarRenderer
from core.avatar.texture import DynamicTexture
from core.fitting.blas import single_threaded_blas
from core.media.progress import CancelFn, ProgressFn, Reporter
from core.shape.align import Similarity

__all__ = ["Avatar", "pose_path", "parse_key_poses", "read_pose_track", "render_avatar_video",
           "AvatarError", "POSE_COLUMNS"]

#: the columns of a head pose: degrees, then world pixels
POSE_COLUMNS = ("yaw", "pitch", "roll", "tx", "ty", "tz")


class AvatarError(ValueError):
    """Parameters, poses or paths the avatar cannot use (message says which)."""


def parse_key_poses(spec: str, what: str = "yaw") -> list[tuple[float, float]]:
    """``"t0:a0,t1:a1,..."`` (seconds: degrees) -> sorted [(t, a)]; a bare number is constant."""
    spec = (spec or "").strip()
    if not spec:
        return []
    keys = []
    for part in spec.split(","):
        part = part.strip()
        try:
            if ":" in part:
                t, a = part.split(":", 1)
                keys.append((float(t), float(a)))
            else:
                keys.append((0.0, float(part)))
        except ValueError:
            raise AvatarError(f"--{what}-path: {part!r} is not 'seconds:degrees' (e.g. "
                              f"'0:-30,2:30')") from None
    return sorted(keys)


def resolve_end(spec: str, end: float) -> str:
    """``END`` in a key-pose path (``0:-30,END:30``) -> ``end`` seconds (the utterance's)."""
    import re
    return re.sub(r"\bEND\b", f"{end:.3f}", spec or "", flags=re.IGNORECASE)


def pose_path(times, *, yaw: str | list = "", pitch: str | list = "", roll: str | list = ""
              ) -> np.ndarray:
    """(n, 6) head poses (yaw, pitch, roll, tx, ty, tz) at ``times`` (n,) seconds, each angle
    linearly interpolated between its key poses (held before the first and after the last);
    ``END`` in a path is the last time."""
    times = np.asarray(times, float)
    out = np.zeros((len(times), 6))
    end = float(times[-1]) if len(times) else 0.0
    for col, (name, spec) in enumerate((("yaw", yaw), ("pitch", pitch), ("roll", roll))):
        keys = parse_key_poses(resolve_end(spec, end), name) if isinstance(spec, str) \
            else list(spec)
        if keys:
            t, a = np.array(keys, float).T
            out[:, col] = np.interp(times, t, a)
    return out


def read_pose_track(path, times) -> np.ndarray:
    """(n, 6) head poses at ``times`` (n,) seconds from a CSV pose track: a header with
    ``time`` (seconds) and any of ``yaw, pitch, roll`` (degrees) and ``tx, ty, tz`` (world
    px), one row per key; linear between rows, held outside them; absent columns are 0."""
    import csv
    from pathlib import Path

    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
    except (OSError, UnicodeDecodeError) as exc:
        raise AvatarError(f"{path}: cannot read the pose track ({exc})") from None
    if not rows or "time" not in rows[0]:
        raise AvatarError(f"{path}: a pose track is a CSV with a 'time' column and any of "
                          f"{', '.join(POSE_COLUMNS)}")
    cols = [c for c in POSE_COLUMNS if c in rows[0]]
    try:
        t = np.array([float(r["time"]) for r in rows])
        vals = np.array([[float(r[c]) for c in cols] for r in rows]).reshape(len(rows), -1)
    except (TypeError, ValueError) as exc:
        raise AvatarError(f"{path}: not a number in the pose track ({exc})") from None
    order = np.argsort(t)
    out = np.zeros((len(np.atleast_1d(times)), 6))
    for j, c in enumerate(cols):
        out[:, POSE_COLUMNS.index(c)] = np.interp(times, t[order], vals[order, j])
    return out


class Avatar:
    """A talker's 2.5D avatar.

    Parameters
    ----------
    model : :class:`core.model.FaceModel`. correspondence, mesh : see
    :func:`core.avatar.adapt.adapt_mesh`. size : (H, W) of the images.
    kind : "perspective" or "orthographic". fov : perspective field of view, degrees.
    placement : world (reference px) -> image similarity; default: the mesh fitted into the
    image with a margin (:meth:`fit_placement`). length : Eq. 7's fall-off length.

    The per-frame products run on one BLAS thread
    (:func:`core.fitting.blas.single_threaded_blas`): on 2 cores OpenBLAS's spinning threads
    and llvmpipe's rendering threads otherwise slow each other down ~3x (16 ms -> 4.6 ms per
    512 x 512 frame, ``bench/bench_avatar.py``).
    """

    def __init__(self, model, *, correspondence=None, mesh=None, size=(512, 512),
                 kind: str = "perspective", fov: float = 20.0, placement=None,
                 length: float = PIGHIN_LENGTH, ctx=None):
        self.model = model
        self.mesh = adapt_mesh(model, correspondence, mesh, length=length)
        self.texture = DynamicTexture(model)
        self.k = model.shape.n_modes
        self.size = (int(size[0]), int(size[1]))
        self.renderer = AvatarRenderer(self.mesh.triangles, self.mesh.texcoords, self.mesh.inside,
                                       self.texture.size, self.mesh.skin, self.size, ctx=ctx)
        if placement is None:
            placement = self.fit_placement()
        elif isinstance(placement, Similarity):
            placement = (placement.scale, placement.rotation, placement.tx, placement.ty)
        self.camera = Camera(self.size[1], self.size[0], kind, tuple(float(v) for v in placement),
                             tuple(float(v) for v in self.mesh.pivot), fov)

    def fit_placement(self, margin: float = 0.06) -> tuple[float, float, float, float]:
        """(scale, 0, tx, ty) centring the rest mesh in the image with ``margin`` each side."""
        lo, hi = self.mesh.rest[:, :2].min(0), self.mesh.rest[:, :2].max(0)
        H, W = self.size
        s = min(W * (1 - 2 * margin) / (hi[0] - lo[0]), H * (1 - 2 * margin) / (hi[1] - lo[1]))
        c = (lo + hi) / 2
        return (float(s), 0.0, float((W - 1) / 2 - s * c[0]), float((H - 1) / 2 - s * c[1]))

    def set_camera(self, **kw) -> None:
        """Change the camera (kind, fov, placement...)."""
        self.camera = self.camera.with_(**kw)

    def release(self) -> None:
        self.renderer.release()

    # --- per frame -------------------------------------------------------------------------
    def _split(self, params):
        P = np.atleast_2d(np.asarray(params, float))
        K = self.k + self.model.appearance.n_modes
        if P.shape[1] != K:
            raise AvatarError(f"params must have {self.k} + {K - self.k} columns (p, q); "
                              f"got {P.shape[1]}")
        return P[:, : self.k], P[:, self.k:]

    def vertices(self, params) -> np.ndarray:
        """Deformed meshes (n, n_vertices, 3) of params (n, K) (Eq. 1, 6, 7)."""
        return self.mesh.vertices(self._split(params)[0])

    def frame(self, params_row=None, pose=None, *, vertices=None, texture=None,
              **draw) -> np.ndarray:
        """One (H, W, 3) uint8 image of one parameter row (None: the mean face) at ``pose``
        (a :class:`HeadPose`, an array (yaw, pitch, roll[, tx, ty, tz]) or None)."""
        if params_row is None:
            params_row = np.zeros(self.k + self.model.appearance.n_modes)
        p, q = self._split(params_row)
        with single_threaded_blas():       # llvmpipe's threads and OpenBLAS's would fight
            V = self.mesh.vertices(p)[0] if vertices is None else vertices
            tex = self.texture.image(q[0]) if texture is None else texture
        self.renderer.set_vertices(V, normals=draw.get("lighting", 0.0) > 0)
        self.renderer.set_texture(tex)
        if pose is not None and not isinstance(pose, HeadPose):
            pose = HeadPose.from_array(pose)
        return self.renderer.draw(self.camera, pose, **draw)

    def frames(self, params, poses=None, *, progress: ProgressFn | None = None,
               cancel: CancelFn | None = None, chunk: int = 32, **draw):
        """Yield one image per row of ``params`` (n, K); ``poses`` (n, 6) or None (zero)."""
        P = np.atleast_2d(np.asarray(params, float))
        n, rep = len(P), Reporter(progress, cancel)
        if poses is not None:
            poses = np.asarray(poses, float)
            if poses.ndim != 2 or len(poses) < n or poses.shape[1] not in (3, 6):
                raise AvatarError(f"poses must be ({n}, 3 or 6) (yaw, pitch, roll[, tx, ty, tz])"
                                  f"; got {poses.shape}")
        for c0 in range(0, n, chunk):
            c1 = min(c0 + chunk, n)
            with single_threaded_blas():
                V = self.vertices(P[c0:c1])
                T = self.texture.images(P[c0:c1, self.k:])
            for i in range(c0, c1):
                rep.step(i / max(n, 1), f"rendering frame {i + 1}/{n}")
                pose = None if poses is None else HeadPose.from_array(poses[i])
                yield self.frame(P[i], pose, vertices=V[i - c0], texture=T[i - c0], **draw)
        rep.step(1.0, "rendered")


def render_avatar_video(avatar: Avatar, params, fps: float, out_mp4, *, poses=None, audio=None,
                        crf: int = 18, progress: ProgressFn | None = None,
                        cancel: CancelFn | None = None, **draw):
    """Write the avatar's frames of ``params`` to an H.264 mp4 with ``audio`` (a wav path or
    None); returns the file's :class:`core.media.VideoInfo`."""
    from core.media.video import write_video

    n = len(np.atleast_2d(params))
    return write_video(out_mp4, avatar.frames(params, poses, **draw), fps, audio=audio, crf=crf,
                       n_frames=n, progress=progress, cancel=cancel)
