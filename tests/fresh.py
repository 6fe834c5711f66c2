"""Runs in a fresh Python process, as a user's command runs.

The byte-for-byte tests compare `--jobs 1` with `--jobs 2` (or a Dask cluster) the way a user meets them:
separate runs. Inside one long test session the last bits of an fe solve can differ from a fresh
process's (seen once, after the whole slow tier: 1 ulp in a table, amplified to 3e-7 in a step time by
the ODE's adaptive steps), so the reference run gets a process of its own.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Any


def in_fresh_process(fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """fn(*args, **kwargs) in a newly spawned process (fn and its arguments importable and picklable)."""
    with ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn")) as pool:
        return pool.submit(fn, *args, **kwargs).result()


def sweep_with_calls(config, out, jobs: int):
    """run_sweep with the progress calls it made: (result, [(done, total), …])."""
    from mrvalve.studies.sweep import run_sweep

    calls: list[tuple[int, int]] = []
    result = run_sweep(config, out, jobs=jobs, progress=lambda done, total: calls.append((done, total)))
    return result, calls


def optimisation_with_calls(config, coils: int, out, **options):
    """run_optimisation with the progress calls it made: (result, [(done, total), …])."""
    from mrvalve.studies.optimise import run_optimisation

    calls: list[tuple[int, int]] = []
    result = run_optimisation(config, coils, out, progress=lambda done, total: calls.append((done, total)),
                              **options)
    return result, calls
