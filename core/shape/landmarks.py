"""Landmark schemes: named points, groups, contours and mirror pairs.

A scheme says what each landmark of a shape means. Shapes themselves are plain arrays,
``points : (n_points, 2) float, x then y, 0-based pixels``; the scheme gives them names, draws
them (contours), flips them (mirror pairs) and optionally fixes their triangulation.

Built in:

* ``ibug68`` -- the 68-point iBUG / 300-W markup (Multi-PIE convention).
* ``mouth38`` -- the paper's "visible articulators": lower jaw, nose base, outer and inner lips
  (38 points), a subset of ``ibug68``, so every iBUG annotation converts to it exactly.

Schemes are saved as JSON (``Scheme.save`` / ``load_scheme``).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

import numpy as np

from core.media.atomic import atomic_write_text

__all__ = ["Contour", "Scheme", "SchemeError", "ibug68", "mouth38", "get_scheme",
           "load_scheme", "BUILTIN_SCHEMES", "scheme_for_point_count"]

GROUP_NAMES = ("jaw", "brow_right", "brow_left", "nose_bridge", "nose_base", "eye_right",
               "eye_left", "outer_lip", "inner_lip")


class SchemeError(ValueError):
    """A scheme file or definition is invalid (message names the file and the problem)."""


@dataclass(frozen=True)
class Contour:
    """An ordered run of point indices drawn as a polyline (closed: last joins first)."""

    name: str
    indices: tuple[int, ...]
    closed: bool = False

    def edges(self) -> list[tuple[int, int]]:
        idx = self.indices
        pairs = list(zip(idx[:-1], idx[1:]))
        if self.closed and len(idx) > 2:
            pairs.append((idx[-1], idx[0]))
        return pairs


@dataclass(frozen=True)
class Scheme:
    """A landmark scheme.

    Attributes
    ----------
    name : short identifier (``"ibug68"``).
    point_names : (n_points,) names, one per landmark.
    groups : group name -> point indices (jaw, outer_lip, inner_lip, nose_base, ...).
    contours : polylines for drawing and for the scheme's connectivity.
    mirror_pairs : (i, j) pairs swapped by a left-right flip; unpaired points map to themselves.
    triangles : optional (n_tri, 3) int triangulation of the scheme (else Delaunay of the mean).
    source : optional ``(scheme name, indices)``: this scheme is that scheme's subset.
    """

    name: str
    point_names: tuple[str, ...]
    groups: dict[str, tuple[int, ...]]
    contours: tuple[Contour, ...]
    mirror_pairs: tuple[tuple[int, int], ...] = ()
    triangles: tuple[tuple[int, int, int], ...] | None = None
    source: tuple[str, tuple[int, ...]] | None = None
    description: str = ""

    def __post_init__(self) -> None:
        n = len(self.point_names)
        if n == 0:
            raise SchemeError(f"scheme {self.name!r} has no points")
        if len(set(self.point_names)) != n:
            raise SchemeError(f"scheme {self.name!r} has duplicate point names")

        def check(idx: Iterable[int], what: str) -> None:
            bad = [i for i in idx if not 0 <= int(i) < n]
            if bad:
                raise SchemeError(f"scheme {self.name!r}: {what} refers to points {bad}, "
                                  f"outside 0..{n - 1}")

        for g, idx in self.groups.items():
            check(idx, f"group {g!r}")
        for c in self.contours:
            check(c.indices, f"contour {c.name!r}")
        for a, b in self.mirror_pairs:
            check((a, b), "a mirror pair")
        if self.triangles is not None:
            for t in self.triangles:
                check(t, "a triangle")

    @property
    def n_points(self) -> int:
        return len(self.point_names)

    def edges(self) -> np.ndarray:
        """Connectivity of all contours: (n_edges, 2) int point indices."""
        e = [pair for c in self.contours for pair in c.edges()]
        return np.asarray(e, dtype=np.int64).reshape(-1, 2)

    def group_of(self, index: int) -> str | None:
        for g, idx in self.groups.items():
            if index in idx:
                return g
        return None

    def mirror_permutation(self) -> np.ndarray:
        """(n_points,) int: index of each point's mirror partner (itself if unpaired)."""
        perm = np.arange(self.n_points)
        for a, b in self.mirror_pairs:
            perm[a], perm[b] = b, a
        return perm

    def mirror(self, points: np.ndarray, image_width: float) -> np.ndarray:
        """Flip ``points`` (n_points, 2) left-right in an image ``image_width`` pixels wide."""
        pts = np.asarray(points, dtype=float)[self.mirror_permutation()].copy()
        pts[:, 0] = (image_width - 1) - pts[:, 0]
        return pts

    def subset(self, indices: Iterable[int], name: str, description: str = "") -> "Scheme":
        """The scheme restricted to ``indices`` (renumbered 0..m-1, in the given order)."""
        indices = tuple(int(i) for i in indices)
        remap = {old: new for new, old in enumerate(indices)}
        groups = {g: tuple(remap[i] for i in idx if i in remap) for g, idx in self.groups.items()}
        groups = {g: idx for g, idx in groups.items() if idx}
        contours = []
        for c in self.contours:
            kept = tuple(remap[i] for i in c.indices if i in remap)
            if len(kept) >= 2:
                contours.append(Contour(c.name, kept, c.closed and len(kept) == len(c.indices)))
        pairs = tuple((remap[a], remap[b]) for a, b in self.mirror_pairs
                      if a in remap and b in remap)
        return Scheme(name=name, point_names=tuple(self.point_names[i] for i in indices),
                      groups=groups, contours=tuple(contours), mirror_pairs=pairs,
                      source=(self.name, indices), description=description)

    def from_source(self, points: np.ndarray) -> np.ndarray:
        """Convert points annotated with the source scheme (e.g. iBUG-68) to this subset."""
        if self.source is None:
            raise SchemeError(f"scheme {self.name!r} is not a subset of another scheme")
        return np.asarray(points, dtype=float)[list(self.source[1])]

    # --- JSON -------------------------------------------------------------------------
    def to_dict(self) -> dict:
        return {
            "format": "talking-face-workbench scheme", "version": 1,
            "name": self.name, "description": self.description,
            "points": list(self.point_names),
            "groups": {g: list(idx) for g, idx in self.groups.items()},
            "contours": [{"name": c.name, "indices": list(c.indices), "closed": c.closed}
                         for c in self.contours],
            "mirror_pairs": [list(p) for p in self.mirror_pairs],
            "triangles": None if self.triangles is None else [list(t) for t in self.triangles],
            "source": None if self.source is None else {"scheme": self.source[0],
                                                        "indices": list(self.source[1])},
        }

    @classmethod
    def from_dict(cls, d: dict, origin: str = "<dict>") -> "Scheme":
        try:
            src = d.get("source")
            return cls(
                name=str(d["name"]), description=str(d.get("description", "")),
                point_names=tuple(str(p) for p in d["points"]),
                groups={str(g): tuple(int(i) for i in idx) for g, idx in d["groups"].items()},
                contours=tuple(Contour(str(c["name"]), tuple(int(i) for i in c["indices"]),
                                       bool(c.get("closed", False))) for c in d["contours"]),
                mirror_pairs=tuple((int(a), int(b)) for a, b in d.get("mirror_pairs", [])),
                triangles=None if d.get("triangles") is None else
                tuple(tuple(int(i) for i in t) for t in d["triangles"]),
                source=None if src is None else (str(src["scheme"]),
                                                 tuple(int(i) for i in src["indices"])),
            )
        except SchemeError as exc:
            raise SchemeError(f"{origin}: {exc}") from None
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise SchemeError(f"{origin}: not a valid scheme ({type(exc).__name__}: {exc})") from None

    def save(self, path: str | Path) -> None:
        atomic_write_text(path, json.dumps(self.to_dict(), indent=1) + "\n")


def load_scheme(path: str | Path) -> Scheme:
    """Read a scheme JSON file; errors name the file."""
    path = Path(path)
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SchemeError(f"{path}: no such scheme file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise SchemeError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(d, dict):
        raise SchemeError(f"{path}: a scheme file holds a JSON object")
    return Scheme.from_dict(d, origin=str(path))


def _runs(*spec: tuple[str, int, int, bool]) -> tuple[Contour, ...]:
    return tuple(Contour(n, tuple(range(a, b + 1)), closed) for n, a, b, closed in spec)


def ibug68() -> Scheme:
    """The iBUG 68-point markup (indices 0-based; "right" is the subject's right, image left)."""
    names = ([f"jaw_{i:02d}" for i in range(17)]
             + [f"brow_right_{i}" for i in range(5)] + [f"brow_left_{i}" for i in range(5)]
             + [f"nose_bridge_{i}" for i in range(4)]
             + ["nostril_right", "nose_base_right", "subnasale", "nose_base_left", "nostril_left"]
             + [f"eye_right_{i}" for i in range(6)] + [f"eye_left_{i}" for i in range(6)]
             + ["mouth_corner_right", "upper_lip_right_2", "cupid_peak_right", "upper_lip_centre",
                "cupid_peak_left", "upper_lip_left_2", "mouth_corner_left", "lower_lip_left_2",
                "lower_lip_left_1", "lower_lip_centre", "lower_lip_right_1", "lower_lip_right_2"]
             + ["inner_corner_right", "inner_upper_right", "inner_upper_centre", "inner_upper_left",
                "inner_corner_left", "inner_lower_left", "inner_lower_centre", "inner_lower_right"])
    names[8] = "chin"
    names[30] = "nose_tip"
    groups = {"jaw": range(0, 17), "brow_right": range(17, 22), "brow_left": range(22, 27),
              "nose_bridge": range(27, 31), "nose_base": range(31, 36),
              "eye_right": range(36, 42), "eye_left": range(42, 48),
              "outer_lip": range(48, 60), "inner_lip": range(60, 68)}
    contours = _runs(("jaw", 0, 16, False), ("brow_right", 17, 21, False),
                     ("brow_left", 22, 26, False), ("nose_bridge", 27, 30, False),
                     ("nose_base", 31, 35, False), ("eye_right", 36, 41, True),
                     ("eye_left", 42, 47, True), ("outer_lip", 48, 59, True),
                     ("inner_lip", 60, 67, True))
    pairs = ([(i, 16 - i) for i in range(8)] + [(17 + i, 26 - i) for i in range(5)]
             + [(31, 35), (32, 34)]
             + [(36, 45), (37, 44), (38, 43), (39, 42), (40, 47), (41, 46)]
             + [(48, 54), (49, 53), (50, 52), (55, 59), (56, 58)]
             + [(60, 64), (61, 63), (65, 67)])
    return Scheme(name="ibug68", point_names=tuple(names),
                  groups={g: tuple(r) for g, r in groups.items()}, contours=contours,
                  mirror_pairs=tuple(pairs),
                  description="iBUG / 300-W 68-point facial markup (Multi-PIE convention)")


#: iBUG-68 indices kept by the mouth-region scheme: lower jaw, nose base, outer and inner lips.
MOUTH_FROM_IBUG = tuple(range(2, 15)) + tuple(range(31, 36)) + tuple(range(48, 68))


def mouth38() -> Scheme:
    """The paper's visible articulators: lower jaw (13), nose base (5), lips (12 + 8)."""
    return ibug68().subset(MOUTH_FROM_IBUG, "mouth38",
                           "Visible articulators: lower jaw, nose base, outer and inner lips "
                           "(subset of iBUG-68)")


BUILTIN_SCHEMES = {"ibug68": ibug68, "mouth38": mouth38}


def get_scheme(name_or_path: str | Path) -> Scheme:
    """A built-in scheme by name (``ibug68``, ``mouth38``, or ``mouth``), else a JSON file."""
    key = str(name_or_path)
    if key == "mouth":
        key = "mouth38"
    if key in BUILTIN_SCHEMES:
        return BUILTIN_SCHEMES[key]()
    if Path(key).suffix.lower() == ".json" or Path(key).exists():
        return load_scheme(key)
    raise SchemeError(f"unknown scheme {key!r}: built in are {', '.join(BUILTIN_SCHEMES)}, "
                      "or give a scheme .json file")


def scheme_for_point_count(n: int) -> Scheme | None:
    """The built-in scheme with ``n`` points, if any."""
    for make in BUILTIN_SCHEMES.values():
        s = make()
        if s.n_points == n:
            return s
    return None
