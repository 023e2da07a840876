"""Save and load face models as ``.npz`` (no pickle), with a format version and metadata.

Layout (every entry a plain numeric or unicode array, so ``allow_pickle=False`` reads it):
``format`` and ``format_version``; ``metadata`` (JSON text: scheme, variance per mode,
training provenance); ``scheme`` (JSON text or empty); ``shape_*`` and ``appearance_*`` PCA
arrays; ``reference`` (Matthews-Baker similarity parameters a, b, tx, ty); ``triangles``;
``reference_points`` and ``reference_size`` of the appearance frame.
"""
from __future__ import annotations

import io
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.media.atomic import atomic_write_bytes
from core.model.pca import PCA
from core.model.warp import PiecewiseAffineWarp
from core.shape.align import Similarity
from core.shape.landmarks import Scheme, SchemeError

__all__ = ["save_model", "read_model_file", "ModelFile", "ModelFormatError", "FORMAT",
           "FORMAT_VERSION"]

FORMAT = "talking-face-workbench face model"
FORMAT_VERSION = 1


class ModelFormatError(ValueError):
    """A model file is missing, corrupt, of another format or a newer version."""

    def __init__(self, path, problem: str):
        self.path, self.problem = str(path), problem
        super().__init__(f"{path}: {problem}")


def _pca_arrays(prefix: str, pca: PCA) -> dict:
    return {f"{prefix}_mean": pca.mean, f"{prefix}_components": pca.components,
            f"{prefix}_eigenvalues": pca.eigenvalues,
            f"{prefix}_total_variance": np.float64(pca.total_variance),
            f"{prefix}_n_samples": np.int64(pca.n_samples)}


def save_model(model, path) -> None:
    """Write ``model`` (a :class:`core.model.face_model.FaceModel`) to ``path`` atomically."""
    arrays = {
        "format": np.str_(FORMAT), "format_version": np.int64(FORMAT_VERSION),
        "metadata": np.str_(json.dumps(model.metadata)),
        "scheme": np.str_("" if model.scheme is None else json.dumps(model.scheme.to_dict())),
        "reference": model.reference.params(),
        "triangles": np.asarray(model.triangles, np.int64),
        "reference_points": model.reference_points,
        "reference_size": np.asarray(model.appearance.warp.mask.shape, np.int64),
    }
    arrays.update(_pca_arrays("shape", model.shape.pca))
    arrays.update(_pca_arrays("appearance", model.appearance.pca))
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())


def _pca(z, prefix: str) -> PCA:
    return PCA(mean=z[f"{prefix}_mean"], components=z[f"{prefix}_components"],
               eigenvalues=z[f"{prefix}_eigenvalues"],
               total_variance=float(z[f"{prefix}_total_variance"]),
               n_samples=int(z[f"{prefix}_n_samples"]))


@dataclass(frozen=True)
class ModelFile:
    """The parts of a model file, read and checked by :func:`read_model_file`; a
    :class:`core.model.face_model.FaceModel` is built from them."""

    shape: PCA
    appearance: PCA
    warp: PiecewiseAffineWarp
    reference: Similarity
    triangles: np.ndarray
    scheme: Scheme | None
    metadata: dict


def read_model_file(path) -> ModelFile:
    """Read the parts of a model written by :func:`save_model`; errors name the file and the
    problem."""
    path = Path(path)
    if not path.exists():
        raise ModelFormatError(path, "no such model file")
    try:
        with np.load(path, allow_pickle=False) as npz:
            z = {k: npz[k] for k in npz.files}
    except (zipfile.BadZipFile, OSError, EOFError) as exc:
        raise ModelFormatError(path, f"not a model file (.npz archive): {exc}") from None
    except ValueError as exc:
        raise ModelFormatError(path, f"refused to load (it may hold pickled objects): {exc}") from None
    if str(z.get("format", "")) != FORMAT:
        raise ModelFormatError(path, f"not a {FORMAT} file")
    version = int(z.get("format_version", -1))
    if version > FORMAT_VERSION:
        raise ModelFormatError(path, f"format version {version} is newer than this program "
                                     f"reads ({FORMAT_VERSION}); update the workbench")
    try:
        metadata = json.loads(str(z["metadata"]))
        scheme_text = str(z["scheme"])
        scheme = Scheme.from_dict(json.loads(scheme_text), str(path)) if scheme_text else None
        shape = _pca(z, "shape")
        ref_pts = np.asarray(z["reference_points"], float)
        tris = np.asarray(z["triangles"], np.int64)
        size = tuple(int(v) for v in z["reference_size"])
        warp = PiecewiseAffineWarp(ref_pts, tris, size)
        app = _pca(z, "appearance")
        reference = Similarity.from_params(z["reference"])
    except KeyError as exc:
        raise ModelFormatError(path, f"missing entry {exc}") from None
    except (json.JSONDecodeError, SchemeError, TypeError, ValueError) as exc:
        raise ModelFormatError(path, f"corrupt model: {exc}") from None
    if app.dim != warp.n_pixels * 3:
        raise ModelFormatError(path, f"appearance has {app.dim} values but the reference "
                                     f"frame has {warp.n_pixels} RGB pixels")
    if shape.dim != 2 * len(ref_pts):
        raise ModelFormatError(path, "shape model and reference frame disagree on point count")
    return ModelFile(shape, app, warp, reference, tris, scheme, metadata)
