"""GUI benchmarks: the Model view's redraw after a slider move (goal <= 16 ms, one frame).

Measured from ``slider.setValue`` to the view's ImageItem holding the new image (render with
``FaceModel.render`` at the display pose, ImageItem.setImage, landmark overlay), and the same
plus a synchronous repaint of the face widget (offscreen raster); moves alternate between
shape and appearance sliders (per-kind medians and a plain ``model.render`` at the same pose
and size are reported beside). Two models: the sample
talker's iBUG-68 one (``sample_project/model.npz``, ~27,500 pixels) and a mouth38 one of about
10,000 pixels trained on the same annotated frames. Without the sample project, both are
trained on ``core.sample.perturbed_set`` at the same pixel counts.
"""
from __future__ import annotations

import os
import statistics
import sys

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

import numpy as np  # noqa: E402

from bench._harness import report, time_call  # noqa: E402
from core.model import FaceModel  # noqa: E402
from core.sample import REPO_ROOT, astronaut_face, perturbed_set  # noqa: E402
from core.shape import ibug68, mouth38  # noqa: E402


def _training_set():
    folder = REPO_ROOT / "sample_project" / "annotated"
    if folder.is_dir():
        from core.shape import load_annotated_folder
        d = load_annotated_folder(folder, ibug68())
        return d.images, np.asarray(d.shapes), "sample_project/annotated"
    image, shape, _ = astronaut_face()
    images, shapes = perturbed_set(image, shape, n=30, seed=0)
    return images, shapes, "perturbed_set(astronaut)"


def _train_at(images, shapes, scheme, n_pixels: int) -> FaceModel:
    """Train with the reference resolution chosen to give about ``n_pixels`` pixels."""
    shapes = [scheme.from_source(s) if scheme.source else s for s in shapes]
    m = FaceModel.train(images, shapes, scheme=scheme)
    res = m.metadata["resolution"] * np.sqrt(n_pixels / m.appearance.n_pixels)
    return FaceModel.train(images, shapes, scheme=scheme, resolution=float(res))


def _models():
    images, shapes, source = _training_set()
    sample = REPO_ROOT / "sample_project" / "model.npz"
    big = FaceModel.load(sample) if sample.exists() else _train_at(images, shapes, ibug68(), 27500)
    big_src = "sample_project/model.npz" if sample.exists() else source
    return [("ibug68", big, big_src), ("mouth38", _train_at(images, shapes, mouth38(), 10000),
                                       source)]


def main() -> None:
    from PySide6 import QtWidgets

    from workbench.session import Session
    from workbench.views.model import ModelView
    from workbench.views.model.mode_column import STEPS_PER_SD

    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv[:1])
    for label, model, source in _models():
        session = Session()
        view = ModelView(session)
        view.resize(1200, 800)
        view.show()
        session.set_model(model)
        app.processEvents()
        values = [v * STEPS_PER_SD // 4 for v in (6, -6, 3, -3, 8, -8, 1, -1)]
        state = {"k": 0}

        def move(cols, paint: bool = False) -> None:
            k = state["k"] = state["k"] + 1
            col = cols[k % len(cols)]
            slider = col.sliders[(k // len(cols)) % len(col.sliders)]
            v = values[k % len(values)]
            slider.setValue(v if v != slider.value() else -v)
            if view.image_item.image.base is not view.image:  # setImage keeps a view of it
                raise RuntimeError("the ImageItem does not hold the new image")
            if paint:
                view.face.viewport().repaint()

        both = [view.shape_column, view.app_column]
        extra = {"n_pixels": model.appearance.n_pixels, "scheme": model.scheme.name,
                 "shape_modes": model.shape.n_modes, "appearance_modes": model.appearance.n_modes,
                 "display": list(view.out_shape), "model": source}
        med = {}
        for kind, cols in (("shape", [view.shape_column]), ("appearance", [view.app_column])):
            med[f"{kind}_slider_ms"] = round(1e3 * statistics.median(
                time_call(lambda: move(cols), runs=100, warmup=5)), 3)
        view.reset()
        rng = np.random.default_rng(0)
        p = rng.uniform(-2, 2, model.shape.n_modes) * model.shape.pca.sd
        q = rng.uniform(-2, 2, model.appearance.n_modes) * model.appearance.pca.sd
        base = time_call(lambda: model.render(view.display_pose, p, q, out_shape=view.out_shape),
                         runs=100, warmup=5)
        t = time_call(lambda: move(both), runs=200, warmup=10)
        report(f"gui_slider_redraw_{label}", t, unit="ms", goal=16.0,
               p90=round(1e3 * float(np.percentile(t, 90)), 3), **med,
               baseline_model_render_ms=round(1e3 * statistics.median(base), 3), **extra)
        t = time_call(lambda: move(both, True), runs=100, warmup=5)
        report(f"gui_slider_redraw_painted_{label}", t, unit="ms", goal=16.0,
               p90=round(1e3 * float(np.percentile(t, 90)), 3), **extra)
        view.shutdown()
        view.close()
        view.deleteLater()
        app.processEvents()


if __name__ == "__main__":
    main()
