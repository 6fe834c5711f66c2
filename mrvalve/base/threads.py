"""BLAS and OpenMP on one thread: the same floating-point result in any process, and no threads waiting for a busy core.

`threadpoolctl.threadpool_limits` finds the process's thread-pool libraries
anew on every call (about 5 ms, a few per design evaluation); `one_thread`
finds them once per process and then only sets the limits.
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Iterator
from contextlib import contextmanager

from threadpoolctl import ThreadpoolController


@functools.cache
def _controller() -> ThreadpoolController:
    """The thread pools of numpy's and scipy's BLAS (and OpenMP, when loaded), found once per process.

    scipy's own BLAS loads with scipy.linalg, and CHOLMOD (scikit-sparse, where installed) brings
    OpenMP, so those are imported first: a pool loaded after the controller was made would escape its
    limits, and a run's last bits would depend on what the process had imported before.
    """
    import scipy.linalg  # noqa: F401  (loads scipy's BLAS)
    import scipy.sparse.linalg  # noqa: F401

    with contextlib.suppress(ImportError):
        import sksparse.cholmod  # noqa: F401  (loads CHOLMOD's OpenMP)
    return ThreadpoolController()


@contextmanager
def one_thread() -> Iterator[None]:
    """Every thread pool limited to one thread inside the block, as it was after it."""
    with _controller().limit(limits=1):
        yield
