"""Landmark-to-vertex correspondence (paper Section 6): which vertex of the generic mesh each
point of a landmark scheme belongs to (the *constrained* vertices).

Made by hand once, as the paper does, and stored as a small JSON file per scheme in
``core/avatar/data/`` (``ibug68.json``, ``mouth38.json``)::

    {"format": "talking-face-workbench correspondence", "version": 1, "scheme": "ibug68",
     "mesh": "canonical_face_model", "n_vertices": 468, "vertices": [v_0, ..., v_67],
     "notes": {...}}

``vertices[i]`` is the 0-based mesh vertex of landmark ``i``. :func:`check_correspondence`
verifies one distinct vertex per point, indices inside the mesh, and plausible symmetry: for
each mirror pair ``(a, b)`` of the scheme the vertex of ``b`` is the mesh's mirror image of the
vertex of ``a`` (within ``tolerance`` mesh units), and unpaired (midline) points sit on the
mirror plane.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.avatar.mesh import FaceMesh, canonical_mesh
from core.media.atomic import atomic_write_text
from core.shape.landmarks import Scheme, get_scheme

__all__ = ["Correspondence", "CorrespondenceError", "load_correspondence", "check_correspondence",
           "builtin_correspondence", "correspondence_for", "draw_correspondence", "DATA_DIR",
           "FORMAT"]

DATA_DIR = Path(__file__).with_name("data")
FORMAT = "talking-face-workbench correspondence"


class CorrespondenceError(ValueError):
    """A correspondence file or pairing that is unusable (message names the file and the point)."""


@dataclass(frozen=True, eq=False)
class Correspondence:
    """Mesh vertex per landmark.

    Attributes
    ----------
    scheme : scheme name ("ibug68"). mesh : mesh name. n_vertices : vertices of that mesh.
    vertices : (n_points,) intp, the constrained vertex of each landmark.
    notes : free-form provenance (JSON-serialisable).
    """

    scheme: str
    mesh: str
    n_vertices: int
    vertices: np.ndarray
    notes: dict = field(default_factory=dict)

    @property
    def n_points(self) -> int:
        return int(len(self.vertices))

    def with_vertex(self, point: int, vertex: int) -> "Correspondence":
        """A copy with landmark ``point`` paired to ``vertex``."""
        v = self.vertices.copy()
        v[int(point)] = int(vertex)
        return Correspondence(self.scheme, self.mesh, self.n_vertices, v, dict(self.notes))

    def subset(self, indices, scheme: str) -> "Correspondence":
        """The correspondence of a subset scheme (e.g. mouth38 from ibug68)."""
        return Correspondence(scheme, self.mesh, self.n_vertices,
                              self.vertices[list(indices)].copy(),
                              {"derived_from": self.scheme})

    def to_dict(self) -> dict:
        return {"format": FORMAT, "version": 1, "scheme": self.scheme, "mesh": self.mesh,
                "n_vertices": self.n_vertices, "vertices": [int(v) for v in self.vertices],
                "notes": self.notes}

    def save(self, path) -> None:
        """Write as JSON (atomic)."""
        atomic_write_text(path, json.dumps(self.to_dict(), indent=1) + "\n")


def load_correspondence(path) -> Correspondence:
    """Read a correspondence file; :class:`CorrespondenceError` names the file and problem."""
    path = Path(path)
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CorrespondenceError(f"{path}: no such correspondence file") from None
    except (OSError, json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise CorrespondenceError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise CorrespondenceError(f"{path}: not a correspondence file (format must be {FORMAT!r})")
    try:
        verts = np.asarray([int(v) for v in d["vertices"]], dtype=np.intp)
        return Correspondence(str(d["scheme"]), str(d.get("mesh", "")), int(d["n_vertices"]),
                              verts, dict(d.get("notes") or {}))
    except (KeyError, TypeError, ValueError) as exc:
        raise CorrespondenceError(f"{path}: bad field ({type(exc).__name__}: {exc})") from None


def check_correspondence(corr: Correspondence, mesh: FaceMesh, scheme: Scheme, *,
                         tolerance: float = 0.05, origin: str = "correspondence") -> dict:
    """Raise :class:`CorrespondenceError` unless ``corr`` pairs every point of ``scheme`` with
    its own vertex of ``mesh`` and is mirror-symmetric.

    ``tolerance``: mesh units (cm for the canonical mesh) allowed between a vertex's mirror
    image (x -> -x) and its partner's vertex, and between a midline vertex and ``x = 0``.
    Returns ``{"max_mirror_error", "max_midline_offset"}`` (mesh units).
    """
    v = corr.vertices
    if corr.n_points != scheme.n_points:
        raise CorrespondenceError(f"{origin}: {corr.n_points} vertices for the {scheme.n_points} "
                                  f"points of {scheme.name}")
    if corr.n_vertices != mesh.n_vertices:
        raise CorrespondenceError(f"{origin}: made for a mesh of {corr.n_vertices} vertices, "
                                  f"this mesh has {mesh.n_vertices}")
    bad = np.flatnonzero((v < 0) | (v >= mesh.n_vertices))
    if bad.size:
        raise CorrespondenceError(f"{origin}: point {scheme.point_names[bad[0]]} ({bad[0]}) "
                                  f"has vertex {v[bad[0]]}, outside 0..{mesh.n_vertices - 1}")
    uniq, first, counts = np.unique(v, return_index=True, return_counts=True)
    if (counts > 1).any():
        dup = uniq[counts > 1][0]
        pts = [scheme.point_names[i] for i in np.flatnonzero(v == dup)]
        raise CorrespondenceError(f"{origin}: vertex {dup} is paired with several points "
                                  f"({', '.join(pts)}); one vertex per point")
    P = mesh.vertices[v]
    flip = np.array([-1.0, 1.0, 1.0])
    worst = 0.0
    for a, b in scheme.mirror_pairs:
        err = float(np.linalg.norm(P[a] * flip - P[b]))
        worst = max(worst, err)
        if err > tolerance:
            raise CorrespondenceError(
                f"{origin}: {scheme.point_names[a]} (vertex {v[a]}) and "
                f"{scheme.point_names[b]} (vertex {v[b]}) are mirror points but their "
                f"vertices are {err:.3g} mesh units from mirror images")
    paired = {i for p in scheme.mirror_pairs for i in p}
    mid = [i for i in range(scheme.n_points) if i not in paired]
    off = float(np.abs(P[mid, 0]).max()) if mid else 0.0
    for i in mid:
        if abs(P[i, 0]) > tolerance:
            raise CorrespondenceError(f"{origin}: {scheme.point_names[i]} is on the midline but "
                                      f"vertex {v[i]} is {abs(P[i, 0]):.3g} units off it")
    return {"max_mirror_error": worst, "max_midline_offset": off}


def builtin_correspondence(scheme: str) -> Correspondence:
    """The shipped correspondence for a built-in scheme (``ibug68``, ``mouth38``)."""
    path = DATA_DIR / f"{scheme}.json"
    if not path.exists():
        have = sorted(p.stem for p in DATA_DIR.glob("*.json") if p.stem != "canonical_face_mesh")
        raise CorrespondenceError(f"no shipped correspondence for scheme {scheme!r} (have: "
                                  f"{', '.join(have)}); make one in the Avatar view's editor")
    return load_correspondence(path)


def correspondence_for(scheme: Scheme | str, mesh: FaceMesh | None = None, path=None
                       ) -> Correspondence:
    """The checked correspondence of ``scheme`` on ``mesh`` (default the canonical mesh): from
    ``path`` if given, else the shipped file."""
    scheme = get_scheme(scheme) if isinstance(scheme, str) else scheme
    mesh = canonical_mesh() if mesh is None else mesh
    corr = load_correspondence(path) if path is not None else builtin_correspondence(scheme.name)
    if corr.scheme != scheme.name:
        raise CorrespondenceError(f"{path or corr.scheme}: made for scheme {corr.scheme!r}, "
                                  f"the model uses {scheme.name!r}")
    check_correspondence(corr, mesh, scheme, origin=str(path or DATA_DIR / f"{scheme.name}.json"))
    return corr


def draw_correspondence(mesh: FaceMesh, corr: Correspondence, scheme: Scheme, path,
                        size: int = 1000) -> None:
    """A PNG of the mesh's front view (x, y) with the constrained vertices numbered by landmark
    and joined by the scheme's contours: the picture to check a correspondence by eye."""
    import cv2
    from PIL import Image

    v = mesh.vertices[:, :2]
    lo, hi = v.min(0), v.max(0)
    k = (size - 60) / float((hi - lo).max())
    q = (v - lo) * k + 30
    q[:, 1] = size - q[:, 1]
    img = np.full((size, size, 3), 255, np.uint8)
    for t in mesh.triangles:
        cv2.polylines(img, [q[t].astype(np.int32)], True, (200, 200, 200), 1, cv2.LINE_AA)
    P = q[corr.vertices]
    for a, b in scheme.edges():
        cv2.line(img, tuple(int(c) for c in P[a]), tuple(int(c) for c in P[b]), (0, 160, 0), 2,
                 cv2.LINE_AA)
    for i, p in enumerate(P):
        x, y = int(p[0]), int(p[1])
        cv2.circle(img, (x, y), 5, (230, 0, 0), -1)
        cv2.putText(img, str(i), (x + 5, y - 5), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 150), 1,
                    cv2.LINE_AA)
    Image.fromarray(img).save(path, format="PNG")
