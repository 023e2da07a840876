"""Single-threaded BLAS for per-frame code.

The fitter's per-iteration work is a handful of matrix-vector products of a few hundred
thousand elements. Multithreaded OpenBLAS GEMV is 2x faster than one thread on an idle
2-core machine but 5-130x slower when the cores are busy (its threads spin-wait for each
other), while one thread is steady. :func:`single_threaded_blas` pins the BLAS libraries
loaded in the process (numpy's, scipy's, OpenCV's OpenBLAS) to one thread for the duration
of a ``with`` block and restores them afterwards.

The limit is process-wide (BLAS has no per-thread setting): the block is reentrant and
counted, so nested and concurrent blocks (fits in several threads) set the limit once and
restore it when the last one leaves; BLAS work of other threads meanwhile runs on one
thread too (correct, possibly slower). Tracking worker processes call :func:`pin_process`
once instead: with one worker per core, one BLAS thread per worker is what they want.

The libraries are looked up when first needed, after importing numpy (a worker's initializer
runs before anything has loaded numpy's OpenBLAS: a lookup then would find nothing), and again
when modules were imported since (scipy brings its own OpenBLAS). :func:`pin_process` also sets
``OPENBLAS_NUM_THREADS`` / ``OMP_NUM_THREADS`` / ``MKL_NUM_THREADS`` to 1 for libraries loaded
later, and OpenCV's thread pool to one thread (its remaps, resizes and optical flow otherwise
start a thread per core in every worker).
"""
from __future__ import annotations

import ctypes
import os
import sys
import threading
from contextlib import contextmanager

__all__ = ["single_threaded_blas", "pin_process"]

_lock = threading.Lock()
_depth = 0
_libs = None            # [(get_num_threads, set_num_threads)] of the loaded OpenBLAS builds
_found: dict[str, tuple] = {}      # file path -> (get, set)
_scanned = -1           # len(sys.modules) at the last lookup
_active: list = []      # the libraries limited by the outermost open block
_saved: list[int] = []
_pinned = False
_PREFIXES = ("openblas", "scipy_openblas")
_SUFFIXES = ("", "64_", "_64")


def _openblas_libs():
    """ctypes (get, set) pairs of every OpenBLAS loaded in the process (found by
    threadpoolctl; called directly because threadpoolctl lets only the first thread that
    sets a limit change OpenBLAS afterwards, and fits run in several threads). Looked up
    again whenever modules were imported since the last lookup (module docstring)."""
    global _libs, _scanned
    if _libs is not None and len(sys.modules) == _scanned:
        return _libs
    import numpy  # noqa: F401 -- numpy's OpenBLAS must be loaded to be found
    try:
        from threadpoolctl import threadpool_info
    except ImportError:          # the limit is an optimisation, never a requirement
        _libs, _scanned = [], len(sys.modules)
        return _libs
    _scanned = len(sys.modules)
    for info in threadpool_info():
        if info.get("internal_api") != "openblas" or info["filepath"] in _found:
            continue
        lib = ctypes.CDLL(info["filepath"])
        for pre in _PREFIXES:
            for suf in _SUFFIXES:
                get = getattr(lib, f"{pre}_get_num_threads{suf}", None)
                put = getattr(lib, f"{pre}_set_num_threads{suf}", None)
                if get is not None and put is not None:
                    put.argtypes, put.restype, get.restype = [ctypes.c_int], None, ctypes.c_int
                    _found[info["filepath"]] = (get, put)
                    break
            else:
                continue
            break
    _libs = list(_found.values())
    return _libs


@contextmanager
def single_threaded_blas():
    """Run the block with every loaded OpenBLAS limited to one thread (reentrant, counted)."""
    global _depth, _saved, _active
    with _lock:
        _depth += 1
        if _depth == 1 and not _pinned:
            _active = list(_openblas_libs())
            _saved = [get() for get, _ in _active]
            for _, put in _active:
                put(1)
    try:
        yield
    finally:
        with _lock:
            _depth -= 1
            if _depth == 0 and not _pinned:
                for (_, put), n in zip(_active, _saved):
                    put(n)


def pin_process() -> None:
    """Limit BLAS (and OpenCV) to one thread for the rest of this process (worker processes;
    module docstring)."""
    global _pinned
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"            # read by BLAS libraries loaded from now on
    try:
        import cv2
        cv2.setNumThreads(1)
    except ImportError:
        pass
    with _lock:
        for _, put in _openblas_libs():
            put(1)
        _pinned = True
