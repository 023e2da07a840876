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
