"""Run independent design evaluations in parallel: joblib on local cores, or an existing Dask cluster.

Both paths go through joblib (`joblib.Parallel`); with a cluster address the
work runs on joblib's Dask backend against a `dask.distributed.Client`, so
there is no scheduler of our own. Results come back as they finish, with
their index, so callers can persist each one at once.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from joblib import Parallel, delayed, parallel_config

from ..base.errors import ConfigError, MrvalveError


def check_count(option: str, value: object, minimum: int = 1, every: bool = False) -> int:
    """`value` as a whole number >= `minimum` (or −1 with `every`), else one clear error naming `option`.

    The one check of ``--jobs``, ``--budget``, ``--coils`` and the like, for sweeps and the optimiser alike.
    """
    if isinstance(value, bool) or not isinstance(value, int) or (value < minimum and not (every and value == -1)):
        also = ", or -1 for every core" if every else ""
        raise ConfigError(option, f"must be a whole number >= {minimum}{also}; got {value!r}")
    return value


def check_jobs(jobs: object) -> int:
    """The number of local worker processes: >= 1, or −1 for every core."""
    return check_count("--jobs", jobs, 1, every=True)


@contextmanager
def _backend(jobs: int, cluster: str | None) -> Iterator[int]:
    """Configure joblib for local processes or for a Dask cluster; yields the n_jobs to use."""
    if cluster is None:
        with parallel_config(backend="loky" if jobs != 1 else "sequential"):
            yield jobs
        return
    try:
        from dask.distributed import Client
    except ImportError:
        raise MrvalveError("--cluster needs dask.distributed: pip install 'dask[distributed]'") from None
    try:
        client = Client(cluster, timeout="10s")
    except OSError as exc:
        raise MrvalveError(f"cannot reach the Dask scheduler at {cluster}: {exc}") from None
    try:
        with parallel_config(backend="dask"):
            yield -1
    finally:
        client.close()


def _call(fn: Callable[..., Any], index: int, item: Any) -> tuple[int, Any]:
    return index, fn(item)


def parallel_map(
    fn: Callable[[Any], Any],
    items: Sequence[Any],
    jobs: int = 1,
    cluster: str | None = None,
) -> Iterator[tuple[int, Any]]:
    """Yield (index, fn(item)) for every item, in completion order.

    `jobs` local processes (1 runs in this process, −1 uses every core), or,
    with `cluster` (e.g. ``tcp://host:8786``), the workers of that Dask
    cluster. `fn` and the items must pickle (module-level functions, plain data).
    """
    check_jobs(jobs)
    if not items:
        return
    with _backend(jobs, cluster) as n_jobs:
        runner = Parallel(n_jobs=n_jobs, return_as="generator_unordered")
        yield from runner(delayed(_call)(fn, k, item) for k, item in enumerate(items))
