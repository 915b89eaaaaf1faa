"""Run a serial ``nogil`` block-range kernel on several threads (the parallel loops of the flow
kernels and of the stage-2 painters).

The blocks ``0 .. nblk`` are split into one contiguous range per thread; each range runs one call
``kernel(*args, b0, b1)`` with the GIL released (the kernels are compiled with ``nogil=True``), so
the threads run truly in parallel.  Each block is owned by exactly one thread, as with Numba's
``prange`` over blocks, and the kernels only touch addresses their blocks own (race free).  The
thread count is Numba's (``NUMBA_NUM_THREADS``, ``numba.set_num_threads``).  A persistent pool:
no thread start per step.
"""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

__all__ = ["run_blocks", "thread_count"]

_lock = threading.Lock()
_pool: ThreadPoolExecutor | None = None
_pool_size = 0


def thread_count() -> int:
    """Threads the flow kernels use (Numba's current thread count)."""
    import numba

    return max(1, int(numba.get_num_threads()))


def _executor(k: int) -> ThreadPoolExecutor:
    global _pool, _pool_size
    with _lock:
        if _pool is None or _pool_size != k:
            if _pool is not None:
                _pool.shutdown(wait=True)
            _pool = ThreadPoolExecutor(max_workers=k, thread_name_prefix="sedflow")
            _pool_size = k
        return _pool


def run_blocks(kernel, nblk: int, *args) -> None:
    """``kernel(*args, b0, b1)`` over ``[0, nblk)`` split into contiguous ranges, one per thread
    (the calling thread runs the last one); exceptions propagate."""
    k = min(thread_count(), nblk)
    if k <= 1:
        kernel(*args, 0, nblk)
        return
    edges = [nblk * t // k for t in range(k + 1)]
    pool = _executor(k - 1)
    futures = [pool.submit(kernel, *args, edges[t], edges[t + 1]) for t in range(k - 1)]
    kernel(*args, edges[k - 1], edges[k])
    for f in futures:
        f.result()
