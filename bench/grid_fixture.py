"""A cached GRID s1 training project for benchmarks on real frames: the 80 training clips of the
GRID study project (``/tmp/gridbase`` in the notes of issue #13), dlib's proposals on one frame
of each accepted as the user's landmarks, and a model trained on them as ``workbench train``
does, stored as model id 1.

The frames are fixed (:data:`TRAINING_FRAMES`, clip and 0-based frame): they are the ones the
study project's model ``ibug68-80-frames`` was trained on, i.e. ``workbench propose --frames 80
--accept`` over the talker's training clips that are not among the 20 clips of
``sample_data/grid-s1-reference`` (no reference clip is in the list, so a benchmark on the
reference frames measures frames of clips the model never saw). Building the project:

1. ``Project.create`` in ``$TMPDIR/workbench-bench-fit-real`` (``tempfile.gettempdir()``); each
   clip of ``/work/shared/grid-s1`` (or ``$GRID_S1_DIR``) is added as a video of talker ``s1``
   (``media`` attribute ``source``, as ``workbench import --talker s1`` stores it; no speech
   alignment: nothing here needs it);
2. :func:`core.store.propose_frames` with ``accept=True`` on the listed frames (dlib, as
   ``workbench propose --accept``);
3. :func:`core.shape.project_training_data` (source ``s1``) and :meth:`FaceModel.train` with
   the defaults of ``workbench train`` (variance 0.95 for both models, native resolution), then
   :meth:`Project.add_model` under the name ``ibug68-80-frames``.

The project is built in a ``.partial`` folder and renamed when complete; ``fixture.json`` in it
records what it was built from, and a project whose record matches is reused as it is (a
second run costs the time of opening it). ~1 minute to build (dlib ~40 ms per frame, model
training a few seconds, 80 video probes).
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from pathlib import Path

__all__ = ["TRAINING_FRAMES", "GRID_DIR", "grid_dir", "grid_training_project",
           "FixtureUnavailable"]

#: default location of the GRID s1 clips (``<clip>.mpg``); ``$GRID_S1_DIR`` overrides it
GRID_DIR = Path("/work/shared/grid-s1")
#: (clip, 0-based frame): the 80 training frames, one per clip (see the module docstring)
TRAINING_FRAMES = tuple((c, int(f)) for c, f in (s.split(":") for s in """
bbas3a:5 bbbm2p:16 bbif1a:28 bbir7s:39 bbwm6p:50 bgat9s:61 bgbb3a:72 bgbu2n:9 bgit5s:20
bgwizp:31 braf9s:42 bras8p:54 brbg3s:65 brim1a:1 brwg6n:12 bwaa3a:23 bwba6p:35 bwbn5a:46
bwis9s:57 bwwn8p:68 lbbe2p:5 lbid4p:16 lbwe6p:27 lbwr5a:38 lgal8n:50 lgbs7s:61 lgir8n:72
lgwg5a:8 lrar2p:19 lrbr6p:31 lriq8p:42 lrwl4n:53 lwae9s:64 lwaz2p:1 lwbs3a:12 lwik8n:23
lwwf6n:34 lwwmzn:45 pbao8n:57 pbbi9s:68 pbii3a:4 pbivzp:15 pbwx3a:27 pgay1s:38 pgikzp:49
pgwe7s:60 prac8p:71 prbd2p:8 prbx3s:19 pric4p:30 priv6p:41 prwd7a:53 prwq5a:64 pwaq3a:0
pwbk3a:11 pwic8n:22 pwwe3a:34 pwwrzp:45 sbag8n:56 sbat7s:67 sbbu2p:4 sbinzp:15 sbwh9a:26
sbwozn:37 sgai6n:49 sgbj1s:60 sgbv9s:71 sgiv1s:7 sgwx4p:18 srab3a:30 srbb7a:41 srbo4p:52
srin7a:63 srwi5a:0 swaizn:12 swbi6p:24 swbv4p:35 swih6n:46 swiu6p:58 swwi8n:69
""".split()))
MODEL_NAME = "ibug68-80-frames"
TALKER = "s1"
_VERSION = 1          # bump when the recipe changes: the cached project is rebuilt


class FixtureUnavailable(RuntimeError):
    """The fixture cannot be built here (no GRID clips, or no dlib); the message says why."""


def grid_dir() -> Path:
    """The folder of the GRID s1 clips: ``$GRID_S1_DIR`` or :data:`GRID_DIR`."""
    return Path(os.environ.get("GRID_S1_DIR", GRID_DIR))


def _recipe(frames, clips: Path) -> dict:
    key = hashlib.sha256(repr((frames, str(clips.resolve()), _VERSION)).encode()).hexdigest()
    return {"version": _VERSION, "key": key[:16], "grid_dir": str(clips.resolve()),
            "n_frames": len(frames), "model": MODEL_NAME}


def grid_training_project(n_frames: int = 80, cache_dir: str | os.PathLike | None = None,
                          quiet: bool = True) -> Path:
    """The cached training project (module docstring) with its model as id 1.

    Parameters
    ----------
    n_frames : the first ``n_frames`` of :data:`TRAINING_FRAMES` (at most 80) train the model;
        each size has its own cached project.
    cache_dir : parent folder (default ``tempfile.gettempdir()``, i.e. ``$TMPDIR``).
    quiet : no progress lines on stderr while building.

    Returns
    -------
    Path of the project folder (open it with ``core.store.Project.open``).

    Raises
    ------
    FixtureUnavailable : the GRID clips or dlib are missing.
    """
    frames = TRAINING_FRAMES[: max(2, min(int(n_frames), len(TRAINING_FRAMES)))]
    clips = grid_dir()
    missing = [c for c, _ in frames if not (clips / f"{c}.mpg").is_file()]
    if missing:
        raise FixtureUnavailable(f"{clips}: {len(missing)} of the {len(frames)} GRID s1 training "
                                 f"clips are missing (first: {missing[0]}.mpg)")
    parent = Path(cache_dir or tempfile.gettempdir())
    name = "workbench-bench-fit-real" + ("" if len(frames) == 80 else f"-{len(frames)}")
    root = parent / name
    recipe = _recipe(frames, clips)
    stamp = root / "fixture.json"
    if stamp.is_file():
        try:
            if json.loads(stamp.read_text()).get("key") == recipe["key"]:
                return root
        except ValueError:
            pass
    from core.shape import proposals_available

    ok, why = proposals_available()
    if not ok:
        raise FixtureUnavailable(why)
    partial = parent / (name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    _build(partial, root, frames, clips, quiet)
    (partial / "fixture.json").write_text(json.dumps(recipe, indent=1) + "\n")
    shutil.rmtree(root, ignore_errors=True)
    partial.rename(root)
    return root


def _build(directory: Path, final: Path, frames, clips: Path, quiet: bool) -> None:
    """Create the project in ``directory`` (steps 1-3 of the module docstring); ``final`` is
    where it will be (the model's provenance)."""
    import sys

    from core.model import FaceModel
    from core.shape import get_scheme, project_training_data
    from core.store import Project, propose_frames

    def say(msg: str) -> None:
        if not quiet:
            print(f"grid_fixture: {msg}", file=sys.stderr, flush=True)

    scheme = get_scheme("ibug68")
    with Project.create(directory) as project:
        say(f"adding {len(frames)} clips from {clips}")
        media = {c: project.add_video(clips / f"{c}.mpg", c,
                                      attributes={"source": TALKER, "recording": True})
                 for c, _ in frames}
        say("proposing with dlib")
        rep = propose_frames(project, [(media[c], f) for c, f in frames], accept=True)
        if rep.no_face:
            raise FixtureUnavailable(f"dlib found no face on {rep.no_face}")
        images, shapes, names, _ = project_training_data(project, scheme, source=TALKER)
        say(f"training on {len(images)} frames")
        model = FaceModel.train(images, shapes, scheme=scheme, shape_variance=0.95,
                                appearance_variance=0.95, names=names,
                                provenance={"source": str(final.resolve()),
                                            "command": "bench.grid_fixture "
                                                       "(as workbench train)"})
        row = project.add_model(model, MODEL_NAME)
        if row.id != 1:
            raise RuntimeError(f"{directory}: the model got id {row.id}, expected 1")
