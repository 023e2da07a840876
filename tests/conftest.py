import os

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

import pytest  # noqa: E402


@pytest.fixture
def open_window(qtbot):
    """``open_window(project_dir, size=(w, h))``: a shown MainWindow on that project (closed
    after the test)."""
    opened = []

    def make(project_dir, size=(1000, 800)):
        from workbench.app import MainWindow

        win = MainWindow()
        qtbot.addWidget(win)
        win.resize(*size)
        win.show()
        assert win.open_project(project_dir)
        opened.append(win)
        return win

    yield make
    for win in opened:
        win.close()


@pytest.fixture(scope="session")
def sample_store(tmp_path_factory):
    """A 12-sentence synthetic sample (s051 and s052 held out) with its model, codebook and
    project store, built once per test run (~20 s); tests add viewing tests of their own
    names to it (never change what is there)."""
    from core.speech import festival_available

    if not festival_available():
        pytest.skip("Festival is not installed")
    from core.sample import build_sample
    from core.store import Project
    from core.synthesis import build_codebook

    d = tmp_path_factory.mktemp("sample_store") / "proj"
    build_sample(d, seed=0, limit=12, n_annotated=12, workers=2)
    build_codebook(d).save(d / "codebook.npz")
    Project.create_from_sample(d).close()
    return d


@pytest.fixture(scope="session")
def astronaut_fit():
    """A model of 30 perturbed copies of the astronaut test image (skimage) and 4 other copies
    to fit: ``(model, test_images, test_shapes)`` (the fitter's speed and kernel tests)."""
    from core.model import FaceModel
    from core.sample import astronaut_face, perturbed_set

    image, shape, scheme = astronaut_face()
    images, shapes = perturbed_set(image, shape, n=30, seed=3)
    model = FaceModel.train(images, shapes, scheme=scheme)
    test_images, test_shapes = perturbed_set(image, shape, n=4, seed=99)
    return model, test_images, test_shapes
