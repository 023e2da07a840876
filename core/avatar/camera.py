"""Head pose and cameras for the avatar: 4x4 matrices from the avatar's world frame to
OpenGL clip space, and the same projection in NumPy.

World frame: the shape model's reference frame in pixels, x to the right, y **down** (image
rows), z towards the viewer, so that at zero pose an orthographic camera shows the mesh exactly
where the 2D synthesis draws the face. A :class:`Camera` places that frame in its image by a 2-D
similarity ``placement`` (world px -> image px, e.g. the codebook's mean pose composed with the
inverse reference transform; depth is scaled with it), then projects orthographically or
through a pinhole whose focal length equals its distance to the pivot's plane (so the pivot's
plane keeps the orthographic scale). Pixel centres are at integer image coordinates, as in
:mod:`core.model.warp`.

Head pose (:class:`HeadPose`), applied to the mesh about ``pivot`` before the camera:
positive ``yaw`` turns the nose towards image +x (the viewer's right), positive ``pitch``
raises the nose (towards image -y), positive ``roll`` turns the face counter-clockwise on
screen; degrees. ``tx, ty, tz`` translate in world pixels (tz towards the viewer).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

__all__ = ["HeadPose", "Camera", "rotation_matrix", "pose_matrix"]


@dataclass(frozen=True)
class HeadPose:
    """Rotation (degrees) and translation (world px) of the head."""

    yaw: float = 0.0
    pitch: float = 0.0
    roll: float = 0.0
    tx: float = 0.0
    ty: float = 0.0
    tz: float = 0.0

    @classmethod
    def from_array(cls, a) -> "HeadPose":
        """From ``(yaw, pitch, roll[, tx, ty, tz])``."""
        a = [float(x) for x in a]
        return cls(*(a + [0.0] * (6 - len(a))))

    def as_array(self) -> np.ndarray:
        return np.array([self.yaw, self.pitch, self.roll, self.tx, self.ty, self.tz])


def rotation_matrix(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """(3, 3) rotation of the world frame (x right, y down, z to the viewer): yaw first, then
    pitch, then roll (degrees, signs as in the module docstring)."""
    a, b, c = np.radians([yaw, pitch, roll])
    Ry = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    Rx = np.array([[1, 0, 0], [0, np.cos(b), -np.sin(b)], [0, np.sin(b), np.cos(b)]])
    Rz = np.array([[np.cos(c), np.sin(c), 0], [-np.sin(c), np.cos(c), 0], [0, 0, 1]])
    return Rz @ Rx @ Ry


def pose_matrix(pose: HeadPose, pivot) -> np.ndarray:
    """(4, 4) ``x -> R (x - pivot) + pivot + t``."""
    R = rotation_matrix(pose.yaw, pose.pitch, pose.roll)
    pv = np.asarray(pivot, float)
    M = np.eye(4)
    M[:3, :3] = R
    M[:3, 3] = pv - R @ pv + [pose.tx, pose.ty, pose.tz]
    return M


@dataclass(frozen=True)
class Camera:
    """An image of ``width`` x ``height`` pixels looking at the world frame.

    Attributes
    ----------
    kind : "orthographic" or "perspective".
    placement : (scale, rotation radians, tx, ty): world px -> image px in the pivot's plane.
    pivot : (3,) world px the head turns about (and the perspective camera looks at).
    fov : perspective vertical field of view, degrees (sets the focal length and distance).
    depth_range : world px either side of the pivot kept by the depth buffer.
    """

    width: int
    height: int
    kind: str = "orthographic"
    placement: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    pivot: tuple[float, float, float] = (0.0, 0.0, 0.0)
    fov: float = 20.0
    depth_range: float = 4096.0
    extra: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        if self.kind not in ("orthographic", "perspective"):
            raise ValueError(f"camera kind must be orthographic or perspective, got {self.kind!r}")
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"camera size must be positive, got {self.width}x{self.height}")
        if not 0 < self.fov < 170:
            raise ValueError(f"field of view must be in (0, 170) degrees, got {self.fov}")

    def with_(self, **kw) -> "Camera":
        return replace(self, **kw)

    @property
    def focal(self) -> float:
        """Perspective focal length (= distance to the pivot's plane), image px."""
        return 0.5 * self.height / np.tan(np.radians(self.fov) / 2)

    def placement_matrix(self) -> np.ndarray:
        """(4, 4) world px -> image px (x, y) and scaled depth (z)."""
        s, th, tx, ty = (float(v) for v in self.placement)
        c, n = s * np.cos(th), s * np.sin(th)
        return np.array([[c, -n, 0, tx], [n, c, 0, ty], [0, 0, s, 0], [0, 0, 0, 1.0]])

    def projection_matrix(self) -> np.ndarray:
        """(4, 4) image px (after placement) -> clip space (OpenGL, y up, depth -1..1)."""
        W, H = float(self.width), float(self.height)
        P = self.placement_matrix() @ np.r_[np.asarray(self.pivot, float), 1.0]
        cx, cy, zp = P[:3]
        R = self.depth_range * float(self.placement[0])
        if self.kind == "orthographic":
            return np.array([[2 / W, 0, 0, 1 / W - 1], [0, -2 / H, 0, 1 - 1 / H],
                             [0, 0, -1 / R, zp / R], [0, 0, 0, 1.0]])
        f = self.focal
        # w = depth from the camera = f - (z - zp); x_img = cx + f (x - cx) / w
        w = np.array([0, 0, -1.0, f + zp])
        n, far = max(f - R, 1e-3 * f), f + R
        A, B = (far + n) / (far - n), -2 * far * n / (far - n)
        return np.array([
            np.array([2 * f / W, 0, 0, -2 * f * cx / W]) + (2 * cx / W + 1 / W - 1) * w,
            np.array([0, -2 * f / H, 0, 2 * f * cy / H]) + (1 - 1 / H - 2 * cy / H) * w,
            A * w + np.array([0, 0, 0, B]),
            w])

    def matrix(self, pose: HeadPose | None = None) -> np.ndarray:
        """(4, 4) world -> clip for the head ``pose`` (None: zero pose)."""
        M = self.projection_matrix() @ self.placement_matrix()
        return M if pose is None else M @ pose_matrix(pose, self.pivot)

    def project(self, points, pose: HeadPose | None = None) -> np.ndarray:
        """Image pixels (m, 2), x then y, of world points (m, 3), as the renderer draws them."""
        p = np.asarray(points, float)
        clip = np.c_[p, np.ones(len(p))] @ self.matrix(pose).T
        ndc = clip[:, :2] / clip[:, 3:4]
        return np.c_[(ndc[:, 0] + 1) * self.width / 2 - 0.5,
                     (1 - ndc[:, 1]) * self.height / 2 - 0.5]
