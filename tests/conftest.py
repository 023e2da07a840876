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
