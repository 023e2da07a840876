"""core.fitting.blas: the fitter's single-threaded BLAS block is reentrant and restores the
limit."""
import threading

import numpy as np
from threadpoolctl import threadpool_info

from core.fitting import single_threaded_blas


def _threads():
    """Threads of numpy's BLAS (the one the fitter's products run on)."""
    out = [d["num_threads"] for d in threadpool_info()
           if d["user_api"] == "blas" and "numpy" in d["filepath"]]
    assert out, "numpy's BLAS not found"
    return out


def test_block_pins_blas_and_restores_it():
    before = _threads()
    with single_threaded_blas():
        assert all(n == 1 for n in _threads())
        with single_threaded_blas():                  # nested: still one thread
            assert all(n == 1 for n in _threads())
        assert all(n == 1 for n in _threads())        # inner exit does not restore early
    assert _threads() == before


def test_concurrent_blocks_each_run_on_one_thread_and_restore_at_the_end():
    before = _threads()
    inside, release, seen = threading.Event(), threading.Event(), {}

    def other():
        with single_threaded_blas():
            inside.set()
            release.wait(5)
            seen["other"] = _threads()         # after the main thread left its block

    t = threading.Thread(target=other)
    t.start()
    assert inside.wait(5)
    with single_threaded_blas():
        seen["main"] = _threads()
    release.set()
    t.join()
    assert all(n == 1 for n in seen["main"]) and all(n == 1 for n in seen["other"])
    assert _threads() == before


def test_products_are_unchanged_on_one_thread():
    rng = np.random.default_rng(0)
    A, v = rng.normal(size=(55, 9503)).astype(np.float32), rng.normal(size=9503).astype(np.float32)
    ref = A.astype(np.float64) @ v.astype(np.float64)
    with single_threaded_blas():
        got = A @ v
    np.testing.assert_allclose(got, ref, rtol=1e-4, atol=1e-3)
