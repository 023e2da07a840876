"""Generic 3D face meshes: read a Wavefront OBJ (positions, texture coordinates, triangles),
the shipped canonical face mesh, and the mesh's holes and mirror symmetry.

Frame of a mesh (as MediaPipe's canonical face model): ``vertices : (n_vertices, 3) float``,
x to the face's left (the viewer's right), +y up, +z towards the viewer, in the file's units
(centimetre-like for the canonical mesh). ``triangles : (n_tri, 3) int`` 0-based vertex
indices; ``uv : (n_vertices, 2) float`` the file's texture coordinates (unused by the avatar,
whose texture is the appearance model's frame, kept for completeness).

The shipped mesh (``core/avatar/data/canonical_face_mesh.json``) is MediaPipe's canonical face
model (468 vertices, 898 triangles; Apache License 2.0, the licence text is inside the file and
in ``LICENSE-mediapipe.txt`` beside it). Its vertex numbering is that of the OBJ in
``../shared/meshes/`` (Apple ModelIO's export order, 0-based), not MediaPipe's landmark order.
That OBJ is turned about 11.6 degrees in yaw (0.7 in roll): :func:`symmetrise` found its mirror
plane from the symmetric texture layout (vertex ``j`` mirrors the vertex at ``(1 - u, v)``) and
rotated it onto ``x = 0``, so the shipped mesh is frontal and mirror-symmetric to 1e-5 units
(pitch is left as it was: :mod:`core.avatar.adapt` fits it to each talker).
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from core.media.atomic import atomic_write_text

__all__ = ["FaceMesh", "MeshError", "load_obj", "load_mesh", "canonical_mesh", "symmetrise",
           "uv_mirror_index", "CANONICAL_MESH"]

#: the shipped generic mesh (JSON: vertices, uv, triangles, licence)
CANONICAL_MESH = Path(__file__).with_name("data") / "canonical_face_mesh.json"


class MeshError(ValueError):
    """A mesh file that cannot be read (message names the file and the problem)."""


@dataclass(frozen=True, eq=False)
class FaceMesh:
    """A triangle mesh of a face.

    Attributes
    ----------
    vertices : (n_vertices, 3) float64, x, y up, z towards the viewer, mesh units.
    triangles : (n_tri, 3) intp, 0-based vertex indices.
    uv : (n_vertices, 2) float64 or None, the file's texture coordinates.
    name : short name ("canonical_face_model"). licence : licence notice, or "".
    """

    vertices: np.ndarray
    triangles: np.ndarray
    uv: np.ndarray | None = None
    name: str = "mesh"
    licence: str = ""
    source: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def n_vertices(self) -> int:
        return int(len(self.vertices))

    def edges(self) -> np.ndarray:
        """(n_edges, 2) intp unique undirected edges, smaller index first."""
        t = self.triangles
        e = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
        return np.unique(e, axis=0)

    def boundary_loops(self) -> list[list[int]]:
        """Closed loops of boundary edges (edges of one triangle only): the outline of the
        face and its holes (eyes, mouth), longest first."""
        t = self.triangles
        e = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
        uniq, counts = np.unique(e, axis=0, return_counts=True)
        nbr: dict[int, list[int]] = {}
        for a, b in uniq[counts == 1]:
            nbr.setdefault(int(a), []).append(int(b))
            nbr.setdefault(int(b), []).append(int(a))
        loops, seen = [], set()
        for start in sorted(nbr):
            if start in seen:
                continue
            loop, prev, cur = [start], None, start
            seen.add(start)
            while True:
                nxt = [v for v in nbr[cur] if v != prev and (v not in seen or v == start)]
                if not nxt or nxt[0] == start:
                    break
                prev, cur = cur, nxt[0]
                loop.append(cur)
                seen.add(cur)
            loops.append(loop)
        return sorted(loops, key=len, reverse=True)

    def mirror_index(self) -> np.ndarray:
        """(n_vertices,) intp: the vertex nearest to each vertex's mirror image (x -> -x)."""
        from scipy.spatial import cKDTree

        m = self.vertices * np.array([-1.0, 1.0, 1.0])
        return cKDTree(self.vertices).query(m)[1].astype(np.intp)

    def mirror_error(self) -> float:
        """Largest distance, mesh units, between a vertex's mirror image and its partner."""
        m = self.vertices * np.array([-1.0, 1.0, 1.0])
        return float(np.linalg.norm(m - self.vertices[self.mirror_index()], axis=1).max())

    def to_dict(self) -> dict:
        return {"format": "talking-face-workbench mesh", "version": 1, "name": self.name,
                "source": self.source, "licence": self.licence,
                "vertices": np.round(self.vertices, 6).tolist(),
                "uv": None if self.uv is None else np.round(self.uv, 6).tolist(),
                "triangles": self.triangles.tolist(), **self.extra}

    def save(self, path) -> None:
        """Write the mesh as JSON (atomic)."""
        atomic_write_text(path, json.dumps(self.to_dict(), separators=(",", ":")) + "\n")


def uv_mirror_index(uv: np.ndarray) -> np.ndarray:
    """(n,) intp: for each vertex, the vertex whose texture coordinates are ``(1 - u, v)``
    (the mirror partner in a left-right symmetric texture layout)."""
    from scipy.spatial import cKDTree

    uv = np.asarray(uv, float)
    return cKDTree(uv).query(uv * [-1.0, 1.0] + [1.0, 0.0])[1].astype(np.intp)


def symmetrise(mesh: FaceMesh, mirror: np.ndarray | None = None) -> tuple[FaceMesh, np.ndarray]:
    """Rotate ``mesh`` so that its mirror plane is ``x = 0`` (and centre it there).

    ``mirror`` (n_vertices,) gives each vertex's mirror partner (default
    :func:`uv_mirror_index`). The plane's normal is the principal direction of the partner
    differences ``v_j - v_mirror(j)``; the rotation is the smallest one taking it to +x.
    Returns the rotated mesh and the (3, 3) rotation applied (``v' = R (v - c)``)."""
    v = mesh.vertices
    if mirror is None:
        if mesh.uv is None:
            raise MeshError(f"{mesh.name}: no texture coordinates to find mirror partners")
        mirror = uv_mirror_index(mesh.uv)
    diff = (v - v[mirror])[mirror != np.arange(len(v))]
    if len(diff) == 0:
        raise MeshError(f"{mesh.name}: no mirror pairs")
    n = np.linalg.svd(diff, full_matrices=False)[2][0]
    n *= np.sign(n[0]) or 1.0
    axis = np.cross(n, [1.0, 0.0, 0.0])
    s, c = np.linalg.norm(axis), float(n[0])
    K = np.zeros((3, 3)) if s == 0 else np.cross(np.eye(3), axis / s)
    R = np.eye(3) + s * K + (1 - c) * K @ K
    centre = np.array([float(((v + v[mirror]) / 2 @ n).mean()) * n[0], 0.0, 0.0])
    out = (v - centre) @ R.T
    return FaceMesh(out, mesh.triangles, mesh.uv, mesh.name, mesh.licence, mesh.source,
                    dict(mesh.extra)), R


def _check(path, v, t, uv) -> FaceMesh:
    v = np.asarray(v, dtype=np.float64)
    t = np.asarray(t)
    if v.ndim != 2 or v.shape[1] != 3 or len(v) < 3:
        raise MeshError(f"{path}: expected (n >= 3, 3) vertex positions, got {v.shape}")
    if not np.isfinite(v).all():
        raise MeshError(f"{path}: non-finite vertex positions")
    if t.ndim != 2 or t.shape[1] != 3 or len(t) == 0:
        raise MeshError(f"{path}: expected (n_tri, 3) triangles, got {t.shape}")
    t = t.astype(np.intp)
    if t.min() < 0 or t.max() >= len(v):
        raise MeshError(f"{path}: triangle indices outside 0..{len(v) - 1}")
    if uv is not None:
        uv = np.asarray(uv, dtype=np.float64)
        if uv.shape != (len(v), 2):
            uv = None
    return v, t, uv


def load_obj(path, *, licence: str = "") -> FaceMesh:
    """Read a triangle mesh from a Wavefront OBJ (``v``, ``vt``, ``f a/ta b/tb c/tc``; polygons
    are fanned into triangles; negative indices count from the end). Per-vertex texture
    coordinates are kept when each vertex has one ``vt`` (as in the canonical mesh)."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as exc:
        raise MeshError(f"{path}: cannot read the mesh ({exc.strerror or exc})") from None
    v, vt, tris, vt_of = [], [], [], {}
    try:
        for n, line in enumerate(lines, 1):
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "v":
                v.append([float(x) for x in parts[1:4]])
            elif parts[0] == "vt":
                vt.append([float(x) for x in parts[1:3]])
            elif parts[0] == "f":
                idx = []
                for p in parts[1:]:
                    f = p.split("/")
                    a = int(f[0])
                    a = a - 1 if a > 0 else len(v) + a
                    if len(f) > 1 and f[1]:
                        b = int(f[1])
                        vt_of[a] = b - 1 if b > 0 else len(vt) + b
                    idx.append(a)
                tris += [[idx[0], idx[i], idx[i + 1]] for i in range(1, len(idx) - 1)]
    except (ValueError, IndexError) as exc:
        raise MeshError(f"{path}, line {n}: not a valid OBJ line ({exc})") from None
    uv = None
    if vt and len(vt_of) == len(v):
        uv = np.asarray(vt, float)[[vt_of[i] for i in range(len(v))]]
    v, t, uv = _check(path, v, tris, uv)
    return FaceMesh(v, t, uv, name=path.stem, licence=licence, source=str(path))


def load_mesh(path) -> FaceMesh:
    """A mesh from ``.obj`` or from the workbench's JSON mesh format."""
    path = Path(path)
    if path.suffix.lower() == ".obj":
        return load_obj(path)
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
        v, t, uv = _check(path, d["vertices"], d["triangles"], d.get("uv"))
    except FileNotFoundError:
        raise MeshError(f"{path}: no such mesh file") from None
    except (OSError, json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError) as exc:
        raise MeshError(f"{path}: not a mesh file ({type(exc).__name__}: {exc})") from None
    return FaceMesh(v, t, uv, name=str(d.get("name", path.stem)),
                    licence=str(d.get("licence", "")),
                    source=str(d.get("source", path)))


@lru_cache(maxsize=1)
def canonical_mesh() -> FaceMesh:
    """The shipped generic face mesh (MediaPipe's canonical face model, Apache 2.0)."""
    if not CANONICAL_MESH.exists():
        raise MeshError(f"{CANONICAL_MESH} is missing: reinstall the workbench (the file ships "
                        "with core.avatar)")
    return load_mesh(CANONICAL_MESH)
