"""The synthesis codebook: parameter trajectories, phone timings, phoneme similarity (Sec. 3-3.1).

Every frame of every sentence is projected onto the face model (``model.project(frame,
landmarks) -> (pose, p, q)``): a trajectory through the model space, made continuous by Hermite
interpolation (:class:`core.synthesis.Trajectory`) and indexed by the phone alignment. Each
phone token of the *training* sentences is an observation: its sub-trajectory from start to end
sampled at ``N`` equidistant times (ends included), with its context. Then (Section 3.1):

Symbols (paper -> code)
-----------------------
``p, q``     shape (Eq. 1) and appearance (Eq. 2) parameters; ``K = k + l`` values per frame.
``x_m``      parameter ``m`` divided by its sd ``sqrt(lambda_m)`` (``scale``). **Normalised**:
             shape (model-frame units) and appearance (RGB over thousands of pixels) values are
             not comparable raw; in sd units each has variance 1 over the model's training
             frames, and a parameter's significance is expressed by ``w`` alone.
``P^i``      ``means[i]``, ``(N, K)``: the mean of the observations' samples (normalised units).
``w_m``      ``w``: the share of the variance captured by parameter ``m``,
             ``w_m = shape_weight * lambda_m / sum(lambda_shape)`` for shape modes and
             ``(1 - shape_weight) * lambda_m / sum(lambda_appearance)`` for appearance modes
             (eigenvalue shares of the retained modes; ``sum(w) == 1``).
``A_o``      ``area`` of observation ``o`` of phoneme ``i``: the area between its sub-trajectory
             and the mean, ``A_o = int_0^1 sum_m w_m |X_o,m(tau) - P^i_m(tau)| dtau`` over
             normalised time ``tau``, by the trapezoid rule over the ``N`` samples.
``v_i``      ``v``: grows with the spread of ``A_o`` over the observations of phoneme ``i``,
             scaled so that the mean of ``v`` is 1. The default is ``"none"`` (v = 1): the
             phonemes are compared on the speech part (:mod:`core.synthesis.speech_space`),
             where what is left of the context's variation is mostly articulation the phones
             do not predict, and v then pulls apart phonemes that look alike: on GRID s1's
             speech part /d/ (106 observations) and /t/ (343) are each other's nearest
             (0.986) with v = 1, while the sd puts /d/ nearest /ih/ and the variance /t/
             nearest /eh/. ``"sd"`` (the default before the speech split) and the paper's
             literal "proportional to the variance" (``"variance"``) remain. Why the sd was
             chosen on all parameters: on the sample talker the
             variance spans 0.14..2.37 and, being squared again in Eq. 3, shrinks the most
             consistent phonemes towards the mean face so hard that /f/'s nearest becomes /m/;
             the sd keeps the paper's ordering (more context variation, larger v) and its
             Table-1 behaviour (/f/-/v/ and /p/-/b/-/m/ mutual neighbours). Phonemes with
             fewer than 3 observations (with 2, both deviate equally from their mean: variance
             0) get the median of the others, and are listed in ``notes``.
``D_ij``     ``D``, Eq. 3: ``sum_m sum_n [(v_i P^i_mn - v_j P^j_mn) w_m]^2``, as written.
``S_ij``     ``S``, Eq. 4: ``exp(-gamma D_ij)``; by default ``gamma = ln 2 / median(D_ij, i != j)``
             so that the median similarity is 0.5 and the values spread over (0, 1).

What ``v`` does: it scales each mean representation about the origin (the model's mean face).
A phoneme much modified by context (large ``v``) moves away from the mean face and from the
others, becoming less similar to all; equal means with unequal variances differ
(``D = (v_i - v_j)^2 |w P|^2``). Conversely a consistent phoneme (small ``v``) shrinks towards
the mean face and so towards every other consistent one (strongly: the variance is squared).

Phonemes without a training observation are excluded from ``S`` and listed in ``missing``. Only
the ``train`` split gives observations; held-out trajectories are kept too (for evaluation).
"""
from __future__ import annotations

import hashlib
import io
import json
import math
import time
import zipfile
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Callable

import numpy as np

from core.media.atomic import atomic_write_bytes
from core.media.progress import CancelFn, ProgressFn, Reporter
from core.speech.alignment import Alignment, Segment, Word
from core.speech.alignment_files import read_textgrid
from core.speech.phones import IPA, PHONES, SILENCE, normalise
from core.synthesis.trajectory import Trajectory

__all__ = ["Codebook", "CodebookError", "Observations", "build_codebook", "truth_landmarks",
           "parameter_weights", "observation_areas", "context_weights", "eq3_distances",
           "eq4_similarities", "default_gamma", "FORMAT", "FORMAT_VERSION", "CONTEXT_WIDTH"]

FORMAT = "talking-face-workbench synthesis codebook"
FORMAT_VERSION = 1
#: Phones of context stored on each side of an observation (Eq. 5 uses C = 1 by default).
CONTEXT_WIDTH = 3
#: Fewer observations than this: the area variance is not estimated (see the module docstring).
MIN_OBSERVATIONS_FOR_V = 3

#: ``landmarks_source(project_dir, sentence_entry) -> (n_frames, n_points, 2)`` image pixels.
LandmarksSource = Callable[[Path, dict], np.ndarray]


class CodebookError(ValueError):
    """A codebook cannot be built or read (message names the file and the problem)."""


# ------------------------------------------------------------------ Section 3.1, as functions
def parameter_weights(shape_eigenvalues, appearance_eigenvalues, shape_weight: float = 0.5
                      ) -> np.ndarray:
    """``w_m`` (k + l,): eigenvalue shares x ``shape_weight`` (shape), x the rest (appearance)."""
    if not 0.0 <= shape_weight <= 1.0:
        raise CodebookError(f"shape_weight must lie in [0, 1], got {shape_weight}")
    lams = [np.maximum(np.asarray(x, dtype=float), 0.0) for x in (shape_eigenvalues,
                                                                  appearance_eigenvalues)]
    return np.concatenate([share * lam / max(lam.sum(), 1e-300) for lam, share
                           in zip(lams, (shape_weight, 1.0 - shape_weight))])


def observation_areas(samples: np.ndarray, mean: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``A_o`` (n_obs,): area between each observation (n_obs, N, K) and the mean (N, K).

    ``sum_m w_m |X_o,m - P_m|`` at the N samples, integrated over normalised time [0, 1] by the
    trapezoid rule (N >= 2).
    """
    dev = np.abs(np.asarray(samples, float) - np.asarray(mean, float)[None]) @ np.asarray(w, float)
    h = 1.0 / (dev.shape[1] - 1)
    return h * (dev.sum(axis=1) - 0.5 * (dev[:, 0] + dev[:, -1]))


def context_weights(areas: list[np.ndarray], statistic: str = "variance",
                    min_observations: int = MIN_OBSERVATIONS_FOR_V) -> tuple[np.ndarray, list[int]]:
    """``v`` (n_phonemes,) from each phoneme's observation areas ``A_o``, scaled to mean 1.

    ``statistic``: ``"variance"`` (the paper's, ddof 0), ``"sd"`` (its square root) or
    ``"none"`` (``v = 1``: no context weighting). Returns ``v`` and the indices of phonemes with
    fewer than ``min_observations``, given the median statistic of the others (all ones if no
    phoneme has enough observations or every statistic is 0).
    """
    fns = {"variance": np.var, "sd": np.std, "none": None}
    if statistic not in fns:
        raise CodebookError(f"v statistic must be one of {', '.join(fns)}, got {statistic!r}")
    if statistic == "none":
        return np.ones(len(areas)), []
    var = np.array([fns[statistic](a) if len(a) >= min_observations else np.nan for a in areas])
    few = [i for i in range(len(areas)) if np.isnan(var[i])]
    known = var[~np.isnan(var)]
    var[np.isnan(var)] = float(np.median(known)) if len(known) else 1.0
    if not len(var) or var.mean() <= 0:
        return np.ones(len(areas)), few
    return var / var.mean(), few


def eq3_distances(means: np.ndarray, v: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Eq. 3: ``D_ij = sum_m sum_n [(v_i P^i_mn - v_j P^j_mn) w_m]^2`` for means (n_ph, N, K)."""
    X = np.asarray(v, float)[:, None, None] * np.asarray(means, float) * np.asarray(w, float)
    diff = X[:, None] - X[None, :]
    return np.einsum("ijnm,ijnm->ij", diff, diff)


def default_gamma(D: np.ndarray) -> float:
    """``ln 2 / median`` of the off-diagonal distances (median similarity 0.5); 1 if degenerate."""
    off = np.asarray(D, float)[~np.eye(len(D), dtype=bool)]
    med = float(np.median(off)) if off.size else 0.0
    return math.log(2.0) / med if med > 0 else 1.0


def eq4_similarities(D: np.ndarray, gamma: float) -> np.ndarray:
    """Eq. 4: ``S_ij = exp(-gamma D_ij)``."""
    return np.exp(-float(gamma) * np.asarray(D, float))


# ------------------------------------------------------------------ data
@dataclass(eq=False)
class Observations:
    """One row per phone token of the training sentences.

    Attributes
    ----------
    phone, sentence : (n,) str. token : (n,) int, index of the phone in its sentence.
    start, end : (n,) float seconds. left, right : (n, CONTEXT_WIDTH) str, the phones before
        (``left[:, 0]`` immediately before) and after; ``SIL`` beyond the sentence (which is
        bounded by silence). samples : (n, N, K), the sub-trajectory at N equidistant times,
        normalised units. area : (n,) ``A_o``.
    """

    phone: np.ndarray
    sentence: np.ndarray
    token: np.ndarray
    start: np.ndarray
    end: np.ndarray
    left: np.ndarray
    right: np.ndarray
    samples: np.ndarray
    area: np.ndarray

    def __len__(self) -> int:
        return len(self.phone)

    def of(self, phone: str) -> np.ndarray:
        """Indices of the observations of ``phone``."""
        return np.flatnonzero(self.phone == normalise(phone))


@dataclass(eq=False)
class Codebook:
    """Trajectories, alignments, observations and the phoneme similarity matrix (Eq. 3-4).

    Attributes
    ----------
    sentences, splits : sentence ids and their split (``train`` / ``test``).
    trajectories : id -> Trajectory of the raw ``(p, q)`` (first ``n_shape`` values are ``p``).
    poses : id -> (n_frames, 4) Matthews-Baker ``(a, b, tx, ty)`` of each frame (model -> image).
    alignments : id -> Alignment. scale : (K,) sd of each parameter (raw = normalised * scale).
    observations : Observations. phonemes : the phonemes in ``S`` (PHONES order).
    means (n_ph, N, K) ``P^i``; v (n_ph,); w (K,); D, S (n_ph, n_ph); gamma.
    missing : phonemes without a training observation (not in ``S``). notes : caveats.
    settings, provenance : JSON-serialisable dicts.
    speech : the speech / non-speech split (:class:`core.synthesis.speech_space.SpeechSpace`)
        learned from the training frames; the observations' samples, ``means``, ``D`` and ``S``
        are of the speech part. None in codebooks written before it existed.
    """

    sentences: list[str]
    splits: list[str]
    trajectories: dict[str, Trajectory]
    poses: dict[str, np.ndarray]
    alignments: dict[str, Alignment]
    n_shape: int
    scale: np.ndarray
    observations: Observations
    phonemes: list[str]
    means: np.ndarray
    v: np.ndarray
    w: np.ndarray
    D: np.ndarray
    S: np.ndarray
    gamma: float
    missing: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    settings: dict = field(default_factory=dict)
    provenance: dict = field(default_factory=dict)
    speech: "SpeechSpace | None" = None

    def index(self, phone: str) -> int:
        """Row of ``phone`` in ``S``; KeyError (saying why) for a phoneme not in it."""
        ph = normalise(phone)
        if ph not in self.phonemes:
            raise KeyError(f"phoneme {ph} has no observation in the training sentences")
        return self.phonemes.index(ph)

    def similarity(self, a: str, b: str) -> float:
        """``S_ab`` (Eq. 4) between two phonemes (any labels :func:`normalise` accepts)."""
        return float(self.S[self.index(a), self.index(b)])

    def most_similar(self, phone: str, k: int = 3) -> list[tuple[str, float]]:
        """The ``k`` phonemes most similar to ``phone`` (itself excluded), best first."""
        i = self.index(phone)
        order = [j for j in np.argsort(-self.S[i], kind="stable") if j != i][:k]
        return [(self.phonemes[j], float(self.S[i, j])) for j in order]

    def table(self, k: int = 3) -> list[dict]:
        """Table 1: per phoneme its ``k`` most similar phonemes with scores (ARPAbet and IPA)."""
        return [{"phone": ph, "ipa": IPA[ph],
                 "ranks": [{"phone": q, "ipa": IPA[q], "score": s}
                           for q, s in self.most_similar(ph, k)]} for ph in self.phonemes]

    def trajectory(self, sentence: str, normalised: bool = False) -> Trajectory:
        """The sentence's trajectory, raw ``(p, q)`` or in sd units (``normalised``)."""
        tr = self.trajectories[sentence]
        return Trajectory(tr.times, tr.values / self.scale) if normalised else tr

    # -------------------------------------------------------------- files
    def save(self, path) -> None:
        """Write a ``.npz`` (no pickle: arrays and JSON text) atomically."""
        ids, o = self.sentences, self.observations
        meta = {"sentences": ids, "splits": self.splits, "n_shape": self.n_shape,
                "phonemes": self.phonemes, "missing": self.missing, "notes": self.notes,
                "settings": self.settings, "provenance": self.provenance,
                "alignments": {s: {"phones": [[g.start, g.end, g.phone, g.label] for g in a.phones],
                                   "words": [[g.start, g.end, g.word] for g in a.words]}
                               for s, a in self.alignments.items()}}
        arrays = {"format": np.str_(FORMAT), "format_version": np.int64(FORMAT_VERSION),
                  "meta": np.str_(json.dumps(meta)),
                  "traj_offsets": np.cumsum([0] + [len(self.trajectories[s]) for s in ids]),
                  "traj_times": np.concatenate([self.trajectories[s].times for s in ids]),
                  "traj_values": np.concatenate([self.trajectories[s].values for s in ids]),
                  "poses": np.concatenate([self.poses[s] for s in ids]), "scale": self.scale,
                  "means": self.means, "v": self.v, "w": self.w, "D": self.D, "S": self.S,
                  "gamma": np.float64(self.gamma)}
        arrays.update({f"obs_{f.name}": np.asarray(getattr(o, f.name)) for f in fields(o)})
        if self.speech is not None:
            arrays.update(self.speech.to_arrays())
        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
        atomic_write_bytes(path, buf.getvalue())

    @staticmethod
    def load(path) -> "Codebook":
        """Read a file written by :meth:`save` (``allow_pickle=False``)."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                a = {k: z[k] for k in z.files}
        except (OSError, ValueError, zipfile.BadZipFile) as exc:
            raise CodebookError(f"{path}: unreadable codebook ({exc})") from exc
        if "format" not in a or str(a["format"]) != FORMAT:
            raise CodebookError(f"{path}: not a synthesis codebook")
        if int(a["format_version"]) > FORMAT_VERSION:
            raise CodebookError(f"{path}: codebook format version {int(a['format_version'])} is "
                                f"newer than this program's ({FORMAT_VERSION})")
        meta = json.loads(str(a["meta"]))
        ids, off = meta["sentences"], a["traj_offsets"]
        span = {s: slice(off[i], off[i + 1]) for i, s in enumerate(ids)}
        trajs = {s: Trajectory(a["traj_times"][k], a["traj_values"][k]) for s, k in span.items()}
        als = {s: Alignment(tuple(Segment(float(a0), float(a1), ph, lab)
                                  for a0, a1, ph, lab in d["phones"]),
                            tuple(Word(float(a0), float(a1), wd) for a0, a1, wd in d["words"]))
               for s, d in meta["alignments"].items()}
        obs = Observations(**{f.name: a[f"obs_{f.name}"] for f in fields(Observations)})
        from core.synthesis.speech_space import SpeechSpace

        return Codebook(ids, meta["splits"], trajs, {s: a["poses"][k] for s, k in span.items()},
                        als, int(meta["n_shape"]), a["scale"], obs, meta["phonemes"], a["means"],
                        a["v"], a["w"], a["D"], a["S"], float(a["gamma"]), meta["missing"],
                        meta["notes"], meta["settings"], meta["provenance"],
                        SpeechSpace.from_arrays(a))

    def summary(self) -> dict:
        """Counts and settings for reports and ``--json``."""
        return {"sentences": len(self.sentences), "train": self.splits.count("train"),
                "frames": int(sum(len(t) for t in self.trajectories.values())),
                "parameters": {"shape": self.n_shape, "appearance": len(self.scale) - self.n_shape},
                "observations": len(self.observations), "phonemes": len(self.phonemes),
                "missing": self.missing, "gamma": self.gamma, "notes": self.notes,
                "settings": self.settings,
                "speech": None if self.speech is None else {
                    "directions": self.speech.n_speech, "of": len(self.speech.r2),
                    "threshold": self.speech.threshold,
                    "compared": "speech part" if self.settings.get("compare") == "speech"
                    else "all parameters"}}


# ------------------------------------------------------------------ building
def truth_landmarks(project_dir: Path, sentence: dict) -> np.ndarray:
    """The sample project's ground-truth landmarks (n_frames, 68, 2) of a sentence."""
    with np.load(Path(project_dir) / sentence["truth"], allow_pickle=False) as z:
        return np.asarray(z["landmarks"], dtype=float)


def _sha256(path: Path) -> str:
    with open(path, "rb") as fh:
        return hashlib.file_digest(fh, "sha256").hexdigest()


def _model(project: Path, rep: Reporter):
    """``PROJECT/model.npz``, or one trained on ``PROJECT/annotated`` and saved there."""
    from core.model.face_model import FaceModel
    from core.shape.dataset import load_annotated_folder

    path = project / "model.npz"
    if path.exists():
        rep.step(0.0, f"loading {path.name}")
        return FaceModel.load(path), path, False
    if not (project / "annotated").is_dir():
        raise CodebookError(f"{project}: no model.npz and no annotated/ folder to train one")
    data = load_annotated_folder(project / "annotated")
    model = FaceModel.train(data.images, data.shapes, scheme=data.scheme, names=data.names,
                            progress=rep.step, cancel=rep.cancel,
                            provenance={"source": str((project / "annotated").resolve()),
                                        "command": "build_codebook"})
    model.save(path)
    return model, path, True


def _project_sentence(model, project: Path, entry: dict, landmarks_source: LandmarksSource,
                      fps: float, rep: Reporter):
    """Per frame ``(pose, p, q)``: times (n,), params (n, K), poses (n, 4).

    ``n`` is the smaller of the video's and the landmarks' frame counts.
    """
    from core.media.video import VideoReader

    lm, scheme = np.asarray(landmarks_source(project, entry), dtype=float), model.scheme
    if lm.shape[1] != model.n_points:
        if scheme is None or scheme.source is None:
            raise CodebookError(f"{entry['id']}: landmarks have {lm.shape[1]} points, the model "
                                f"{model.n_points}")
        lm = np.stack([scheme.from_source(x) for x in lm])
    with VideoReader(project / entry["video"]) as reader:
        n = min(len(reader), len(lm))
        params = np.empty((n, model.shape.n_modes + model.appearance.n_modes))
        poses = np.empty((n, 4))
        for i, frame in enumerate(reader.iter_frames(0, n)):
            if i % 25 == 0:
                rep.step(i / n, f"projecting {entry['id']} frame {i + 1}/{n}")
            pose, p, q = model.project(frame, lm[i])
            params[i], poses[i] = np.concatenate([p, q]), pose.params()
    return np.arange(n) / fps, params, poses


def _observations(ids, splits, alignments, trajs, scale, n_samples) -> Observations:
    """Every phone token of the training sentences, its context and sampled sub-trajectory."""
    rows, samples, C = [], [], CONTEXT_WIDTH
    for sid, split in zip(ids, splits):
        if split != "train":
            continue
        padded = [SILENCE] * C + [s.phone for s in alignments[sid].phones] + [SILENCE] * C
        for k, seg in enumerate(alignments[sid].phones):
            rows.append((seg.phone, sid, k, seg.start, seg.end, padded[k:k + C][::-1],
                         padded[k + C + 1:k + 2 * C + 1]))
            samples.append(trajs[sid].sample(seg.start, seg.end, n_samples) / scale)
    cols = list(zip(*rows)) if rows else [[]] * 7
    return Observations(
        np.array(cols[0], dtype=str), np.array(cols[1], dtype=str),
        np.array(cols[2], dtype=np.int64), np.array(cols[3], float), np.array(cols[4], float),
        np.array(cols[5], dtype=str).reshape(-1, C), np.array(cols[6], dtype=str).reshape(-1, C),
        np.array(samples).reshape(-1, n_samples, len(scale)), np.zeros(len(rows)))


def build_codebook(project_dir, *, n_samples: int = 5, shape_weight: float = 0.5,
                   gamma: float | None = None, v_statistic: str = "none",
                   landmarks_source: LandmarksSource = truth_landmarks,
                   progress: ProgressFn | None = None, cancel: CancelFn | None = None) -> Codebook:
    """Build the synthesis codebook of a sample project (not saved; see :meth:`Codebook.save`).

    Parameters
    ----------
    project_dir : folder with ``project.json`` (:mod:`core.sample` layout); its ``model.npz`` is
        used, or trained from ``annotated/`` and saved there.
    n_samples : ``N``, samples per sub-trajectory (the paper uses 5).
    shape_weight : share of ``w`` given to the shape parameters (the rest to appearance).
    gamma : Eq. 4's ``gamma``; default ``ln 2 / median`` off-diagonal ``D``.
    v_statistic : ``"none"`` (v = 1, default), ``v`` from the ``"sd"`` of the areas, or their
        ``"variance"`` (the paper's literal wording); see the module docstring.
    landmarks_source : each sentence's frame landmarks (default the ground truth; or a tracker's).
    progress, cancel : see :mod:`core.media.progress`; cancelling raises ``Cancelled``.
    """
    t_start, rep, project = time.perf_counter(), Reporter(progress, cancel), Path(project_dir)
    if n_samples < 2 or (gamma is not None and not gamma > 0):
        raise CodebookError(f"need n_samples >= 2 and gamma > 0, got {n_samples} and {gamma}")
    parameter_weights([], [], shape_weight)  # validate the arguments before the slow part
    context_weights([], v_statistic)
    try:
        manifest = json.loads((project / "project.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise CodebookError(f"{project / 'project.json'}: unreadable manifest ({exc})") from exc
    entries = [s for src in manifest.get("sources", []) for s in src.get("sentences", [])]
    if not entries:
        raise CodebookError(f"{project / 'project.json'}: the manifest lists no sentences")
    fps = float(manifest.get("fps", 25.0))
    model, model_path, trained = _model(project, rep.sub(0.0, 0.1))
    ids, splits = [e["id"] for e in entries], [e.get("split", "train") for e in entries]
    trajs, poses, als = {}, {}, {}
    sub = rep.sub(0.1, 0.95)
    for k, e in enumerate(entries):
        t, params, pz = _project_sentence(model, project, e, landmarks_source, fps,
                                          sub.sub(k / len(entries), (k + 1) / len(entries)))
        trajs[e["id"]], poses[e["id"]] = Trajectory(t, params), pz
        als[e["id"]] = read_textgrid(project / e["textgrid"])
    notes = [f"model trained from annotated/ and saved to {model_path.name}"] if trained else []
    settings = {"fps": fps, "model_file": model_path.name, "model_sha256": _sha256(model_path),
                "landmarks_source": getattr(landmarks_source, "__name__", repr(landmarks_source))}
    return assemble_codebook(ids, splits, trajs, poses, als, model, rep, n_samples=n_samples,
                             shape_weight=shape_weight, gamma=gamma, v_statistic=v_statistic,
                             settings=settings, project=str(project.resolve()), notes=notes,
                             t_start=t_start)


def assemble_codebook(ids, splits, trajs, poses, als, model, rep: Reporter, *, n_samples: int,
                      shape_weight: float, gamma: float | None, v_statistic: str,
                      settings: dict, project: str, notes: list[str],
                      t_start: float, speech_split: bool = True) -> Codebook:
    """The codebook of sentences already projected onto ``model`` (Section 3.1): observations
    of the training sentences, the phonemes' mean sub-trajectories, Eq. 3 distances and Eq. 4
    similarities. ``trajs``/``poses``/``als``: per sentence id its :class:`Trajectory`, poses
    (n, 4) and :class:`~core.speech.Alignment`; ``settings`` adds to the stored settings
    (fps, model file, landmarks source). ``speech_split``: learn the speech space and compare
    phonemes on the speech part (:mod:`core.synthesis.speech_space`; False: all parameters,
    as the paper)."""
    rep.step(0.95, "speech and non-speech (the phones' share of each direction)")
    scale = np.concatenate([model.shape.pca.sd, model.appearance.pca.sd]).clip(min=1e-12)
    speech = fit_codebook_speech(ids, splits, trajs, als, scale,
                                 float(settings.get("fps", 25.0))) if speech_split else None
    rep.step(0.97, "phoneme similarity (Eq. 3-4)")
    compared = trajs if speech is None else {
        s: Trajectory(t.times, speech.speech_part(t.values)) for s, t in trajs.items()}
    obs = _observations(ids, splits, als, compared, scale, n_samples)
    w = parameter_weights(model.shape.pca.eigenvalues, model.appearance.pca.eigenvalues,
                          shape_weight)
    seen = set(obs.phone.tolist())
    phonemes, missing = [p for p in PHONES if p in seen], [p for p in PHONES if p not in seen]
    means, areas = np.zeros((len(phonemes), n_samples, len(scale))), []
    for i, ph in enumerate(phonemes):  # P^i, then A_o of each observation of phoneme i
        idx = np.flatnonzero(obs.phone == ph)
        means[i] = obs.samples[idx].mean(axis=0)
        obs.area[idx] = observation_areas(obs.samples[idx], means[i], w)
        areas.append(obs.area[idx])
    v, few = context_weights(areas, v_statistic)
    D = eq3_distances(means, v, w)
    g = default_gamma(D) if gamma is None else float(gamma)
    extra, notes = list(notes), []
    if missing:
        notes.append("no observation in the training sentences, excluded from S: "
                     + " ".join(missing))
    if few:
        notes.append(f"fewer than {MIN_OBSERVATIONS_FOR_V} observations, v from the median of "
                     "the others: " + " ".join(phonemes[i] for i in few))
    notes += extra
    settings = {"n_samples": n_samples, "shape_weight": shape_weight, "gamma": gamma,
                "v_statistic": v_statistic, "normalised": True, "context_width": CONTEXT_WIDTH,
                "compare": "all" if speech is None else "speech", **settings}
    provenance = {"project": project, "created": time.strftime("%Y-%m-%dT%H:%M:%S"),
                  "model_summary": model.summary(), "format_version": FORMAT_VERSION,
                  "build_seconds": round(time.perf_counter() - t_start, 2)}
    rep.step(1.0, "done")
    return Codebook(ids, splits, trajs, poses, als, model.shape.n_modes, scale, obs, phonemes,
                    means, v, w, D, eq4_similarities(D, g), g, missing, notes, settings, provenance,
                    speech)


def fit_codebook_speech(ids, splits, trajs, als, scale, fps: float):
    """The speech space (:func:`core.synthesis.speech_space.fit_speech_space`) of the training
    sentences' frames and their phone labels; None with fewer than 2 training sentences."""
    from core.synthesis.speech_space import fit_speech_space, frame_labels

    train = [s for s, sp in zip(ids, splits) if sp == "train" and s in als]
    if len(train) < 2:
        return None
    return fit_speech_space([trajs[s].values for s in train],
                            [frame_labels(als[s], len(trajs[s]), fps) for s in train],
                            scale, fps=fps)
