"""Benchmark and check figures of the 2.5D avatar (core.avatar, paper Section 6).

Run from the repository root: ``python -m bench.bench_avatar``. Models: the synthetic sample's
(``sample_project/model.npz`` with its codebook, if built; else a sample is built into
``$TMPDIR/workbench-bench-avatar``) driven by a synthesised held-out sentence, and the GRID s1
model of :func:`bench.grid_fixture.grid_training_project` (80 dlib-proposed frames) driven by
random parameters (2 sd per mode; the fixture has no codebook), when GRID is available.
Prints JSON lines:

* ``avatar_deform_ms``: Eq. 6-7 per frame, 468 vertices (``W @ u``, goal <= 1 ms), against a
  direct evaluation of Eq. 7 each frame (solve for c, then the sum) in the same run;
* ``avatar_render_512_ms`` / ``avatar_frame_512_ms``: drawing a 512 x 512 frame with read-back
  (vertices and texture already made), and a whole frame (Eq. 1, 6-7, Eq. 2 texture, upload,
  draw, read-back), with frames per second (goal >= 60) and the 2D synthesis's ms per frame
  (``core.synthesis.render_frames`` at 512 x 512) as baseline;
* ``avatar_zero_pose_<model>``: the item-7 check (orthographic, zero head pose): PSNR inside
  the face (2D mask eroded 2 px) against the 2D render, and the largest distance between a
  GPU-projected constrained vertex and its 2D landmark;
* ``avatar_eq7_<model>``: ``W u`` against the direct sum at the unconstrained vertices;
* ``avatar_scale_<model>``: leave-one-out error and one landmark's reach against Eq. 7's
  length scale (the plot: ``docs/screenshots/avatar/rbf_scale_<model>.png`` with ``--plot``,
  which also draws the three-scale faces ``rbf_scale_faces_<model>.png`` and the shipped
  iBUG-68 correspondence ``correspondence_ibug68.png``).
"""
from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from bench._harness import report, time_call

ROOT = Path(__file__).resolve().parents[1]


def _sample() -> Path:
    here = ROOT / "sample_project"
    if (here / "codebook.npz").exists() and (here / "model.npz").exists():
        return here
    from core.sample import build_sample
    from core.synthesis import build_codebook

    root = Path(tempfile.gettempdir()) / "workbench-bench-avatar"
    if not (root / "codebook.npz").exists():
        build_sample(root, seed=0, limit=12, n_annotated=12, workers=2)
        build_codebook(root).save(root / "codebook.npz")
    return root


def _load() -> float:
    return os.getloadavg()[0]


def _sample_inputs():
    from core.shape.align import Similarity
    from core.synthesis import synthesis_inputs, synthesize_parameters

    inp = synthesis_inputs(_sample())
    cb = inp.codebook
    sid = sorted(cb.alignments)[-1]
    res = synthesize_parameters(cb, list(cb.alignments[sid].phones), n_best=3, context=1,
                                smoothing="gcv", fps=float(cb.settings.get("fps", 25.0)),
                                exclude_sentences=(sid,))
    pose = res.pose if isinstance(res.pose, Similarity) else \
        Similarity.from_params(np.asarray(res.pose, float).reshape(-1)[:4])
    return inp.model, res.params, pose, inp.size or (256, 256), f"synthesised held-out {sid}"


def _grid_inputs():
    from bench.grid_fixture import FixtureUnavailable, grid_training_project
    from core.shape.align import Similarity
    from core.store import Project

    try:
        root = grid_training_project()
    except FixtureUnavailable as exc:
        print(f"# GRID s1 figures skipped: {exc}", file=sys.stderr)
        return None
    with Project.open(root) as p:
        m = p.load_model(p.models()[0])
    rng = np.random.default_rng(0)
    sd = np.sqrt(np.r_[m.shape.pca.eigenvalues, m.appearance.pca.eigenvalues])
    params = np.clip(rng.normal(size=(60, len(sd))), -2, 2) * sd
    poses = [Similarity(**d) for d in m.metadata["training_poses"]]
    pose = Similarity(float(np.mean([q.scale for q in poses])),
                      float(np.mean([q.rotation for q in poses])),
                      float(np.mean([q.tx for q in poses])), float(np.mean([q.ty for q in poses])))
    return m, params, pose, (288, 360), "random parameters (2 sd), GRID s1 model of 80 frames"


def _speed(model, params) -> None:
    from core.avatar import Avatar, adapt_mesh
    from core.synthesis import render_frames

    a = adapt_mesh(model)
    k = model.shape.n_modes
    U = a.landmarks(params[:, :k]) - a.mean_landmarks[None]
    d = a.deformer
    i = iter(range(10 ** 9))
    deform = time_call(lambda: d.deform(U[next(i) % len(U)]), runs=200, inner=10)

    def direct():
        u = U[next(i) % len(U)]
        c = d.coefficients(u)
        return d.rest[:, :2] + d.evaluate(d.rest, c)

    base = time_call(direct, runs=50, inner=5)
    report("avatar_deform_ms", deform, unit="ms", vertices=len(a.rest), points=len(a.constrained),
           goal_ms=1.0, direct_eq7_ms=round(float(np.median(base)) * 1e3, 4),
           speedup=round(float(np.median(base) / np.median(deform)), 1), load=_load())
    av = Avatar(model, size=(512, 512))
    try:
        V = av.vertices(params[:1])[0]
        T = av.texture.image(params[0, k:])
        av.renderer.set_vertices(V)
        av.renderer.set_texture(T)
        draw = time_call(lambda: av.renderer.draw(av.camera), runs=100)
        frame = time_call(lambda: av.frame(params[next(i) % len(params)], (15, 5, 0)), runs=100)
        n = min(len(params), 30)
        import time
        t0 = time.perf_counter()
        for _ in render_frames(model, params[:n], pose=_pose_512(model, av), size=(512, 512)):
            pass
        two_d = (time.perf_counter() - t0) / n
        report("avatar_render_512_ms", draw, unit="ms", fps=round(1 / float(np.median(draw)), 1),
               goal_fps=60, what="draw + read-back, 512x512", load=_load(),
               renderer=av.renderer.name)
        report("avatar_frame_512_ms", frame, unit="ms", fps=round(1 / float(np.median(frame)), 1),
               goal_fps=60, what="Eq. 1 + 6-7 + texture + upload + draw + read-back, 512x512",
               render_2d_ms=round(two_d * 1e3, 3),
               ratio_to_2d=round(float(np.median(frame)) / two_d, 2), load=_load())
    finally:
        av.release()


def _pose_512(model, av):
    from core.shape.align import Similarity

    s, th, tx, ty = av.camera.placement
    return Similarity(s, th, tx, ty).compose(model.reference)


def _checks(name, model, params, pose, size, what, plot: bool) -> None:
    from core.avatar import adapt_mesh
    from core.avatar.checks import draw_scale_plot, eq7_check, scale_effect, zero_pose_check

    chk = zero_pose_check(model, params, pose, size)
    report(f"avatar_zero_pose_{name}", [0.0], unit="ms", data=what, size=list(size),
           **chk.summary(), goal_psnr_db=30, goal_projection_px=0.5)
    a = adapt_mesh(model)
    U = a.landmarks(params[:, :model.shape.n_modes]) - a.mean_landmarks[None]
    report(f"avatar_eq7_{name}", [0.0], unit="ms", **eq7_check(a.deformer, U),
           adapt_pitch_deg=round(a.pitch, 2), adapt_residual_px=round(a.residual, 2),
           mesh_scale_px_per_cm=round(a.similarity.scale, 2))
    rows = scale_effect(a, U)
    rounded = [{k: (round(v, 4) if isinstance(v, float) else v) for k, v in r.items()}
               for r in rows]
    report(f"avatar_scale_{name}", [0.0], unit="ms", rows=rounded)
    if plot:
        out = ROOT / "docs" / "screenshots" / "avatar" / f"rbf_scale_{name}.png"
        out.parent.mkdir(parents=True, exist_ok=True)
        draw_scale_plot(rows, out, title=f"{name}: {what}")
        _scale_faces(model, params, U, out.with_name(f"rbf_scale_faces_{name}.png"))


def _scale_faces(model, params, U, path, lengths=(8, 64, 512)) -> None:
    """The frame with the widest-open mouth (largest |u| of the lower lip) through Eq. 7 at
    three length scales, wireframe over the texture, turned 30 degrees."""
    from PIL import Image

    from core.avatar import Avatar

    i = int(np.argmax(np.abs(U[:, 57, 1])))
    tiles = []
    for L in lengths:
        av = Avatar(model, size=(320, 320), length=float(L))
        try:
            tiles.append(av.frame(params[i], (30, 0, 0), wireframe=True))
        finally:
            av.release()
    Image.fromarray(np.concatenate(tiles, axis=1)).save(path)


def main() -> None:
    plot = "--plot" in sys.argv
    if plot:
        from core.avatar import canonical_mesh, correspondence_for, draw_correspondence
        from core.shape import ibug68

        draw_correspondence(canonical_mesh(), correspondence_for("ibug68"), ibug68(),
                            ROOT / "docs" / "screenshots" / "avatar" / "correspondence_ibug68.png")
    model, params, pose, size, what = _sample_inputs()
    _speed(model, params)
    _checks("sample", model, params, pose, size, what, plot)
    grid = _grid_inputs()
    if grid is not None:
        gm, gp, gpose, gsize, gwhat = grid
        _speed_grid = os.environ.get("BENCH_AVATAR_GRID_SPEED")
        if _speed_grid:
            _speed(gm, gp)
        _checks("grid_s1", gm, gp, gpose, gsize, gwhat, plot)


if __name__ == "__main__":
    main()
