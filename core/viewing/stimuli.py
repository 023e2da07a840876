"""The stimuli of a viewing test: each (sentence, condition) rendered once into the project as
an mp4 with sound, in the background, resumable (a stimulus already rendered, whose file still
has the stored SHA-256, is not rendered again).

Parameter trajectories per condition (``x`` raw ``(p, q)``, one row per frame at the
codebook's frame rate, the frames of the sentence's phone span):

``unsmoothed``  the original: the sentence's tracked frames projected onto the model (the
                codebook's trajectory), i.e. "the original video projected into the model
                space" (Section 5.1);
``smoothed``, ``original``  the same through the synthesiser's smoothing spline (Section 5.2's
                "original (smoothed)");
``random``      random lip movement: the shape parameters of
                :func:`core.synthesis.random_baseline` (low-pass noise with the training
                frames' per-mode mean and sd, seeded by the design seed and the sentence) and
                the appearance that goes with them, regressed on the shape over the codebook's
                training frames (:func:`random_lips`), so teeth and shading follow the mouth and
                the skin does not drift in colour: the viewer judges the movement;
``N=k``         the synthesiser with ``k`` examples blended (Eq. 5), the sentence itself
                excluded from the selection.

With Festival's audio (``audio="festival"``) the phones and durations are Festival's for the
sentence's words; the original's trajectory is read at times warped phone by phone from
Festival's timing onto the recording's (:func:`warp_times`).

Files: ``PROJECT/viewing/<test>/<stimulus>.mp4`` (opaque names; see :mod:`core.viewing.design`).
"""
from __future__ import annotations

import hashlib
import re
import tempfile
from pathlib import Path

import numpy as np

from core.media.progress import CancelFn, ProgressFn, Reporter
from core.viewing.design import DesignError, TestDesign, plan_stimuli

__all__ = ["StimulusError", "warp_times", "random_lips", "condition_trajectory", "create_test",
           "render_stimuli", "stimulus_path", "file_sha256", "test_folder"]


class StimulusError(ValueError):
    """A stimulus that cannot be made (no recording, no sound, a missing codebook...)."""


def test_folder(name: str) -> str:
    """The test's stimulus folder, relative to the project: ``viewing/<safe name>``."""
    safe = re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._") or "test"
    return f"viewing/{safe}"


def stimulus_path(directory, row) -> Path:
    """The absolute path of a stored stimulus row's file."""
    return Path(directory) / row.file


def file_sha256(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def warp_times(t: np.ndarray, src, dst) -> np.ndarray:
    """Times ``t`` (n,) s on timing ``src`` (segments with ``start``, ``end``, ``phone``)
    mapped onto timing ``dst``: piecewise linear through the phone boundaries when the two
    have the same phones (silences aside), else linear through the first and last non-silent
    phone. Outside, the end offsets are kept."""
    def speech(segs):
        return [s for s in segs if s.phone.lower() not in ("sil", "pau", "sp", "h#")]
    a, b = speech(src), speech(dst)
    if not a or not b:
        return np.interp(t, [src[0].start, src[-1].end], [dst[0].start, dst[-1].end])
    if [s.phone.lower() for s in a] == [s.phone.lower() for s in b]:
        xs = np.array([a[0].start] + [s.end for s in a])
        ys = np.array([b[0].start] + [s.end for s in b])
    else:
        xs, ys = np.array([a[0].start, a[-1].end]), np.array([b[0].start, b[-1].end])
    keep = np.concatenate([[True], np.diff(xs) > 0])
    xs, ys = xs[keep], ys[keep]
    t = np.asarray(t, float)
    out = np.interp(t, xs, ys)
    lo, hi = t < xs[0], t > xs[-1]
    out[lo] = ys[0] + (t[lo] - xs[0])
    out[hi] = ys[-1] + (t[hi] - xs[-1])
    return out


def random_lips(codebook, n: int, fps: float, seed: int, ridge: float = 1e-3) -> np.ndarray:
    """``(n, K)`` raw random lip movement (module docstring): random shape parameters, and
    appearance ``q = q_mean + (p - p_mean) B`` with ``B`` the ridge regression (``ridge`` x
    the mean eigenvalue, in sd units) of appearance on shape over the training frames."""
    from core.synthesis.evaluation import random_baseline

    cb, k = codebook, codebook.n_shape
    X = random_baseline(cb, n, fps, seed=seed)
    train = [cb.trajectories[s].values for s, sp in zip(cb.sentences, cb.splits)
             if sp == "train"]
    Y = np.concatenate(train) / cb.scale                          # sd units
    P, Q = Y[:, :k], Y[:, k:]
    pm, qm = P.mean(0), Q.mean(0)
    Pc = P - pm
    G = Pc.T @ Pc
    B = np.linalg.solve(G + ridge * np.trace(G) / max(k, 1) * np.eye(k), Pc.T @ (Q - qm))
    p = X[:, :k] / cb.scale[:k]
    X[:, k:] = (qm + (p - pm) @ B) * cb.scale[k:]
    return X


def _frame_times(segs, fps: float) -> np.ndarray:
    t0, t1 = segs[0].start, segs[-1].end
    return t0 + np.arange(int(round((t1 - t0) * fps))) / float(fps)


def condition_trajectory(codebook, sentence: str, condition: str, design: TestDesign,
                         segments=None, predictor=None) -> np.ndarray:
    """``(n, K)`` raw parameters of ``sentence`` in ``condition`` (module docstring).

    ``segments``: the target timing (Festival's for ``audio="festival"``); default the
    sentence's own alignment. ``predictor``: the project's learned predictor (``learned``)."""
    from core.synthesis.unit_selection import smooth_trajectory, synthesize_parameters

    cb, fps = codebook, float(design.fps)
    own = list(cb.alignments[sentence].phones)
    segs = own if segments is None else list(segments)
    t = _frame_times(segs, fps)
    if condition in ("unsmoothed", "smoothed", "original"):
        src_t = t if segments is None else warp_times(t, segs, own)
        traj = cb.trajectories[sentence]
        x = np.asarray(traj(np.clip(src_t, traj.times[0], traj.times[-1])), float)
        return x if condition == "unsmoothed" else smooth_trajectory(x, design.smoothing)[0]
    if condition == "random":
        k = design.sentences.index(sentence) if sentence in design.sentences else 0
        return random_lips(cb, len(t), fps, seed=design.seed * 1000 + k)
    if condition.startswith("N="):
        res = synthesize_parameters(cb, segs, n_best=int(condition[2:]), context=design.context,
                                    smoothing=design.smoothing, fps=fps,
                                    exclude_sentences=(sentence,), method="paper")
        return np.asarray(res.params, float)
    if condition in ("search", "learned"):
        from core.synthesis.methods import synthesize

        if condition == "learned" and predictor is None:
            raise StimulusError("condition 'learned' needs the project's predictor: train it "
                                "(workbench predictor PROJECT)")
        res = synthesize(cb, segs, method="learned" if condition == "learned" else "unit",
                         selection="search", context=design.context, smoothing=design.smoothing,
                         fps=fps, exclude_sentences=(sentence,), predictor=predictor)
        return np.asarray(res.params, float)
    raise DesignError(f"unknown condition {condition!r}")


def _check_sentences(codebook, design: TestDesign) -> None:
    held = {s for s, sp in zip(codebook.sentences, codebook.splits) if sp == "test"}
    missing = [s for s in design.sentences if s not in codebook.alignments]
    if missing:
        raise DesignError(f"not in the codebook: {', '.join(missing)}")
    train = [s for s in design.sentences if s not in held]
    if train:
        raise DesignError(f"not held out (the codebook learned from them): {', '.join(train)};"
                          " a viewing test shows held-out sentences")


def create_test(directory, name: str, design: TestDesign, *, replace: bool = False):
    """Store test ``name`` with ``design`` and its stimulus plan (not rendered yet) in the
    project store at ``directory``; returns the :class:`core.store.ViewingTestRow`."""
    from core.store.project import Project
    from core.store.viewing_tests import StimulusRow
    from core.synthesis.sources import SourceError, synthesis_inputs

    directory = Path(directory)
    if not Project.is_project(directory):
        raise StimulusError(f"{directory}: not a project store (viewing tests are stored in "
                            "project.sqlite)")
    try:
        inputs = synthesis_inputs(directory)
    except SourceError as exc:
        raise StimulusError(str(exc)) from None
    _check_sentences(inputs.codebook, design)
    if design.fps != float(inputs.codebook.settings.get("fps", design.fps)):
        design.fps = float(inputs.codebook.settings["fps"])
    folder = test_folder(name)
    rows = [StimulusRow(s.stimulus, s.condition, s.sentence, f"{folder}/{s.stimulus}.mp4")
            for s in plan_stimuli(design)]
    definition = {"design": design.to_dict(), "codebook_sha256":
                  file_sha256(directory / "codebook.npz"), "model": inputs.model_source,
                  "talker": inputs.talker}
    with Project.open(directory) as p:
        return p.add_viewing_test(name, design.design, definition, rows, replace=replace)


def _sentence_text(directory: Path, codebook, sid: str) -> str:
    import json

    from core.synthesis.sources import sentence_text

    man = directory / "project.json"
    return sentence_text(codebook, sid,
                         json.loads(man.read_text(encoding="utf-8")) if man.exists() else None)


def render_stimuli(directory, name: str, *, crf: int = 20, feather: float = 3.0,
                   progress: ProgressFn | None = None, cancel: CancelFn | None = None,
                   renderer: str = "mouth") -> dict:
    """Render every stimulus of test ``name`` not yet rendered (or whose file changed) into
    the project; each file is written atomically and its hash committed at once, so a killed
    run resumes. With the face in the video, ``renderer`` (:mod:`core.synthesis.
    mouth_render`): ``mouth`` replaces only the speech region with the talker's recorded mouth
    samples (never the stimulus sentence's own frames), ``whole-face`` the whole face. Returns ``{"rendered": n, "kept": m, "files": [...]}``."""
    from core.media.video import write_video
    from core.store.project import Project
    from core.synthesis.composite import talker_backdrop
    from core.synthesis.render import render_frames
    from core.synthesis.sources import SourceError, synthesis_inputs
    from core.synthesis.unit_selection import mean_pose

    directory, rep = Path(directory), Reporter(progress, cancel)
    try:
        inputs = synthesis_inputs(directory)
    except SourceError as exc:
        raise StimulusError(str(exc)) from None
    cb, model = inputs.codebook, inputs.model
    with Project.open(directory) as p:
        test = p.get_viewing_test(name)
        design = TestDesign.from_dict(test.definition["design"])
        todo, kept = [], 0
        for row in p.stimuli(name):
            f = stimulus_path(directory, row)
            if row.sha256 and f.is_file() and file_sha256(f) == row.sha256:
                kept += 1
            else:
                todo.append(row)
    if test.definition.get("codebook_sha256") not in (None, file_sha256(directory /
                                                                          "codebook.npz")):
        raise StimulusError(f"{directory / 'codebook.npz'} changed since test {name!r} was "
                            "defined; define a new test for the new codebook")
    done, cache, still = [], {}, mean_pose(cb)
    from core.synthesis.methods import project_predictor

    predictor = project_predictor(directory, cb)[0]
    with tempfile.TemporaryDirectory(prefix="viewing-") as tmp, Project.open(directory) as p:
        for i, row in enumerate(sorted(todo, key=lambda r: (r.sentence, r.condition))):
            sub = rep.sub(i / max(len(todo), 1), (i + 1) / max(len(todo), 1))
            sub.step(0.0, f"stimulus {i + 1}/{len(todo)}")
            sid = row.sentence
            if sid not in cache:          # once per sentence: its sound and its video
                cache.clear()
                segs, audio = _sentence_inputs(directory, cb, sid, design, Path(tmp))
                try:
                    bd = talker_backdrop(directory, cb, 1, sentence=sid) \
                        if design.face == "video" else None
                except ValueError as exc:
                    raise StimulusError(str(exc)) from None
                cache[sid] = segs, audio, bd
            segs, audio, bd = cache[sid]
            x = condition_trajectory(cb, sid, row.condition, design,
                                     segs if design.audio == "festival" else None, predictor)
            pose, bgs, blend = still, None, 0.0
            how, region, samples = "whole-face", None, None
            if bd is not None:
                bgs, pose = bd.for_frames(len(x))
                blend = feather
                x = bd.own_motion(cb, x)
                from core.synthesis.mouth_render import region_inputs

                how = renderer
                region, samples, _ = region_inputs(renderer, model, cb, x,
                                                   directory=directory, exclude=(sid,))
            frames = render_frames(model, x, n_shape=cb.n_shape, pose=pose, background=bgs,
                                   size=None if bgs is not None else inputs.size,
                                   feather=blend, cancel=cancel, renderer=how, region=region,
                                   samples=samples)
            out = stimulus_path(directory, row)
            out.parent.mkdir(parents=True, exist_ok=True)
            write_video(out, frames, design.fps, audio=audio, crf=crf, n_frames=len(x),
                        progress=sub.sub(0.05, 1.0).step, cancel=cancel)
            p.set_stimulus_rendered(name, row.stimulus, file_sha256(out))
            done.append(str(out))
    rep.step(1.0, f"{len(done)} stimuli rendered, {kept} kept")
    return {"rendered": len(done), "kept": kept, "files": done}


def _sentence_inputs(directory: Path, cb, sid: str, design: TestDesign, tmp: Path):
    """(Festival's segments or None, the soundtrack path) of a sentence."""
    from core.media.video import VideoError, read_audio
    from core.synthesis.sources import sentence_video

    if design.audio == "festival":
        from core.speech.festival import synthesize

        wav = tmp / f"{sid}.wav"
        return list(synthesize(_sentence_text(directory, cb, sid), wav)), wav
    video = sentence_video(directory, sid)
    if video is None:
        raise StimulusError(f"sentence {sid}: no recording in the project, so no original "
                            "sound (choose Festival's audio)")
    try:
        read_audio(video)
    except VideoError as exc:
        raise StimulusError(f"{video}: no sound to play with sentence {sid} ({exc}); choose "
                            "Festival's audio") from None
    return None, video
