"""Today's fitter as the baseline of the fitting benchmarks (issue #23): ``core/fitting`` and
``core/tracking/tracker.py`` as they were at :data:`BASELINE_COMMIT` (before the issue's
changes), loaded from git into private modules at bench time, so that every speed-up is
measured against the old code in the same run, on the same machine load.

:func:`baseline_fitting` returns a module namespace with the old ``AAMFitter`` (its ``basis``
and ``blas`` from the same commit; ``core.model.warp`` is the current one, whose sampling
functions the old fitter calls are unchanged); :func:`baseline_tracker_module` the old
tracker module built on that fitter (``Tracker``, ``fit_no_worse``), for the tracking
benchmarks. Needs ``git`` and the repository's history (``skipped`` otherwise).
"""
from __future__ import annotations

import importlib.util
import subprocess
import sys
import types
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: the commit of "today's" fitter and tracker (issue #23 was opened on it)
BASELINE_COMMIT = "18a3bc427dc4567054b393aa2abe06d41dbe137e"
_PKG = "_baseline_fitting"


def _source(path: str) -> str:
    return subprocess.run(["git", "-C", str(ROOT), "show", f"{BASELINE_COMMIT}:{path}"],
                          capture_output=True, text=True, check=True).stdout


def _load(name: str, path: str, replace: dict[str, str]) -> types.ModuleType:
    full = f"{_PKG}.{name}"
    if full in sys.modules:
        return sys.modules[full]
    src = _source(path)
    for a, b in replace.items():
        src = src.replace(a, b)
    spec = importlib.util.spec_from_loader(full, loader=None)
    mod = importlib.util.module_from_spec(spec)
    mod.__file__ = f"<{BASELINE_COMMIT[:7]}:{path}>"
    sys.modules[full] = mod
    exec(compile(src, mod.__file__, "exec"), mod.__dict__)
    return mod


def _package() -> None:
    if _PKG not in sys.modules:
        pkg = types.ModuleType(_PKG)
        pkg.__path__ = []
        sys.modules[_PKG] = pkg


_REPL = {"from core.fitting.basis ": f"from {_PKG}.basis ",
         "from core.fitting.blas ": f"from {_PKG}.blas ",
         "from core.fitting.fitter ": f"from {_PKG}.fitter "}


def baseline_fitting() -> types.ModuleType:
    """The old ``core.fitting.fitter`` module (``AAMFitter``, ``FitResult``)."""
    _package()
    _load("blas", "core/fitting/blas.py", _REPL)
    _load("basis", "core/fitting/basis.py", _REPL)
    return _load("fitter", "core/fitting/fitter.py", _REPL)


def baseline_tracker_module() -> types.ModuleType:
    """The old ``core.tracking.tracker`` module, on the old fitter."""
    baseline_fitting()
    return _load("tracker", "core/tracking/tracker.py", _REPL)


def baseline_fitter(model, **kw):
    """An old ``AAMFitter(model, **kw)``."""
    return baseline_fitting().AAMFitter(model, **kw)


def baseline_core() -> Path:
    """A folder holding ``core/`` exactly as at :data:`BASELINE_COMMIT` (``git archive``,
    cached in the temporary folder): put it first on ``sys.path`` of a subprocess to run a
    benchmark (or a tracking run with its worker processes, which inherit ``sys.path``) on
    today's code."""
    import io
    import shutil
    import tarfile
    import tempfile
    root = Path(tempfile.gettempdir()) / f"workbench-baseline-core-{BASELINE_COMMIT[:10]}"
    if (root / "core" / "__init__.py").is_file():
        return root
    partial = root.with_name(root.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    data = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", BASELINE_COMMIT,
                           "core"], capture_output=True, check=True).stdout
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        tar.extractall(partial, filter="data")
    shutil.rmtree(root, ignore_errors=True)
    partial.rename(root)
    return root


def run_with_core(core_root: Path | None, module: str, args: list[str],
                  timeout: float = 7200) -> list[dict]:
    """Run ``python -m module args`` in a subprocess whose ``core`` package comes from
    ``core_root`` (None: this checkout); returns the JSON lines it printed."""
    import json
    import os
    boot = ("import sys, runpy; "
            + (f"sys.path.insert(0, {str(core_root)!r}); " if core_root else "")
            + f"sys.argv = [{module!r}] + {args!r}; "
            + f"runpy.run_module({module!r}, run_name='__main__')")
    run = subprocess.run([sys.executable, "-c", boot], cwd=str(ROOT), capture_output=True,
                         text=True, timeout=timeout, env=dict(os.environ))
    if run.returncode != 0:
        raise RuntimeError(f"{module} {args} failed: {run.stderr.strip()[-800:]}")
    out = []
    for line in run.stdout.splitlines():
        line = line.strip()
        if line.startswith("{"):
            out.append(json.loads(line))
    return out
