"""Design sweeps (`mrvalve sweep`): many design points, in parallel, persisted one by one.

A sweep expands the config's ``sweep:`` section (see `mrvalve.sweepspec`)
into points, evaluates each with `point.evaluate_point` through
`parallel.parallel_map` (joblib locally, or joblib's Dask backend on an
existing cluster) and writes, under the output folder:

- ``points/<id>.json``: each point as soon as it is finished (atomic write);
- ``sweep.csv``, ``sweep.parquet``: one row per point, in expansion order;
- ``best/<rank>_<id>.yaml``: the best designs as complete configs;
- ``sweep_meta.yaml``: config, hashes, date, counts, jobs, wall time, cache use;
- ``cache/tables/<magnetics hash>/``: the lookup tables, shared by every point
  with the same geometry, coils, materials, solver and current grid.

An interrupted sweep rerun with ``resume=True`` computes only the missing
points; the final table is assembled from the point files in expansion order,
so it is the same as an uninterrupted run's.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

from ..base.errors import MrvalveError
from ..base.version import __version__
from ..design.model import config_hash
from ..evaluation.figures import parse_column
from ..io.files import atomic_write, atomic_write_text, folder_lock
from ..io.store import KeyedStore
from ..tables.key import table_key
from ..tables.store import cache_folder, is_stored
from .parallel import check_jobs, parallel_map
from .point import PointResult, evaluate_point, with_params
from .sweepspec import SweepPlan, load_sweep, point_id

Progress = Callable[[int, int], None]  # progress(done, total): points computed so far, points to compute


@dataclass(frozen=True, eq=False)
class SweepResult:
    """What a sweep produced. Point counts are over all points; tables_* and wall_time over this run only."""

    out_dir: Path
    rows: pd.DataFrame  # one row per point: id, parameters, figures, feasible, score, error
    n_points: int
    n_failed: int  # points with an error: not buildable (or not evaluable)
    n_feasible: int
    n_skipped: int  # finished points found on resume, not recomputed
    tables_built: int  # lookup tables built (and cached) by this run
    tables_reused: int  # points of this run that found their table in the cache
    wall_time: float  # s
    best_files: tuple[Path, ...] = ()
    parameters: tuple[str, ...] = ()  # the swept key paths, as the rows' parameter columns

    @property
    def n_evaluated(self) -> int:
        """Points that were built and evaluated (feasible or not)."""
        return self.n_points - self.n_failed

    def summary(self) -> str:
        """One paragraph for the terminal: what really happened, and where the files are."""
        resumed = f" ({self.n_skipped} from an earlier run)" if self.n_skipped else ""
        best = f"; best designs in {self.out_dir / 'best'}" if self.best_files else "; no best designs (none evaluated)"
        return (f"{self.n_points} design points{resumed}: {self.n_evaluated} evaluated, {self.n_feasible} feasible, "
                f"{self.n_failed} failed (see the error column); lookup tables built {self.tables_built}, "
                f"reused {self.tables_reused}; {self.wall_time:.1f} s.\n"
                f"Results in {self.out_dir / 'sweep.csv'} (and .parquet){best}.")


def run_sweep(
    config_path: str | Path,
    out_dir: str | Path,
    jobs: int = 1,
    cluster: str | None = None,
    resume: bool = False,
    progress: Progress | None = None,
    cache_dir: str | Path | None = None,
) -> SweepResult:
    """Run the sweep a config's ``sweep:`` section describes and write its results under `out_dir`.

    `jobs` local processes (1 runs in this process, −1 uses every core), or
    the workers of the Dask cluster at `cluster` (``tcp://host:8786``; `jobs`
    is then unused, and `cache_dir` should be on a file system the workers
    share). With `resume`, points already in ``out_dir/points`` are kept;
    without it, that folder must hold none. `progress(done, total)` is called
    with (0, points to compute) before the first and after each computed point.
    `cache_dir` defaults to ``out_dir/cache``. A mistake every point would
    share fails before anything runs, and ``out_dir/.lock`` keeps a second run
    out of `out_dir` meanwhile (`mrvalve.io.files.folder_lock`).
    """
    start = time.perf_counter()
    check_jobs(jobs)
    plan = load_sweep(config_path)  # also checks the settings every point shares
    out = Path(out_dir)
    with folder_lock(out, config_path):
        cache = Path(cache_dir) if cache_dir is not None else out / "cache"
        records, skipped, fresh = _points(plan, out, cache, resume, (jobs, cluster), progress)
        ordered = [records[point_id(p)] for p in plan.points]
        rows = sweep_table(ordered, [p.path for p in plan.spec.parameters])
        _write_frame(rows, out)
        best = write_best(plan, rows, {r["id"]: r["params"] for r in ordered}, out / "best")
        result = SweepResult(
            out_dir=out, rows=rows, n_points=len(rows), n_failed=int((rows["error"] != "").sum()),
            n_feasible=int(rows["feasible"].sum()), n_skipped=skipped,
            tables_built=sum(1 for r in fresh.values() if _table_use(r) == "built"),
            tables_reused=sum(1 for r in fresh.values() if _table_use(r) == "reused"),
            wall_time=time.perf_counter() - start, best_files=tuple(best),
            parameters=tuple(p.path for p in plan.spec.parameters),
        )
        _write_meta(plan, result, out, {"jobs": jobs, "cluster": cluster, "cache": str(cache),
                                         "duplicates": plan.duplicates, "computed": len(fresh)})
    return result


def _points(plan: SweepPlan, out: Path, cache: Path, resume: bool, where: tuple[int, str | None],
            progress: Progress | None) -> tuple[dict[str, dict], int, dict[str, dict]]:
    """(every point's record by id, how many were found from an earlier run, the records computed now)."""
    base_hash = config_hash(plan.base)
    records = _finished_points(out / "points", base_hash, resume)
    skipped = len({point_id(p) for p in plan.points} & set(records))
    todo = [p for p in plan.points if point_id(p) not in records]
    fresh = _compute(plan.base, todo, cache, where, out / "points", base_hash, progress)
    records.update(fresh)
    return records, skipped, fresh


def _table_use(record: dict) -> str | None:
    """"built", "reused" or None (no table: the design could not be built, or its table failed)."""
    if record.get("table_cached"):
        return "reused"
    return "built" if record.get("table_built") else None


# -- the points ---------------------------------------------------------------------------------
def _finished_points(folder: Path, base_hash: str, resume: bool) -> dict[str, dict]:
    """The point records already in `folder` (on resume), keyed by id."""
    files = sorted(folder.glob("*.json")) if folder.is_dir() else []
    if files and not resume:
        raise MrvalveError(
            f"{folder} already holds {len(files)} finished points: rerun with --resume to continue that "
            "sweep, or choose an empty --out folder")
    records = {}
    for path in files:
        try:
            record = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError):
            continue  # unreadable: computed again
        if record.get("config_hash") != base_hash:
            raise MrvalveError(
                f"{path} was computed from a different config (its hash differs from this config's): "
                "resume only with the config that started the sweep, or choose an empty --out folder")
        records[record["id"]] = record
    return records


def _timed_point(raw: dict, params: dict[str, Any], cache_dir: str) -> tuple[PointResult, tuple[float, float]]:
    """`evaluate_point` with its wall and CPU time in s (module level, so that it pickles to any worker)."""
    start, cpu = time.perf_counter(), time.process_time()
    result = evaluate_point(raw, params, cache_dir=cache_dir)
    return result, (time.perf_counter() - start, time.process_time() - cpu)


def _compute(base: dict, todo: list[dict], cache: Path, where: tuple[int, str | None], folder: Path,
             base_hash: str, progress: Progress | None) -> dict[str, dict]:
    """Evaluate the points, persisting each as it arrives; tables first, then the points that reuse them."""
    folder.mkdir(parents=True, exist_ok=True)
    fn = partial(_timed_point, base, cache_dir=str(cache))
    done: dict[str, dict] = {}
    if progress is not None:
        progress(0, len(todo))
    for batch in _phases(base, todo, cache):
        for _, (result, seconds) in parallel_map(fn, batch, *where):
            record = _record(result, seconds, base_hash)
            KeyedStore(folder, ".json").write(record["id"], lambda tmp, r=record: tmp.write_text(
                json.dumps(r, indent=1), encoding="utf-8"))
            done[record["id"]] = record
            if progress is not None:
                progress(len(done), len(todo))
    return done


def _phases(base: dict, todo: list[dict], cache: Path) -> tuple[list[dict], list[dict]]:
    """(one point per lookup table still to build, all the others).

    Running the first batch to the end before the second means no two
    workers build the same table, and every later point finds its table.
    """
    first: list[dict] = []
    rest: list[dict] = []
    seen: set[str] = set()
    for params in todo:
        key = table_key(with_params(base, params))
        cached = is_stored(cache_folder(cache, key))
        (rest if cached or key in seen else first).append(params)
        seen.add(key)
    return first, rest


def _record(result: PointResult, seconds: tuple[float, float], base_hash: str) -> dict[str, Any]:
    return {
        "id": point_id(result.params),
        "config_hash": base_hash,
        "params": result.params,
        "figures": result.figures,
        "feasible": result.feasible,
        "score": result.score,
        "error": result.error or "",
        "magnetics_hash": result.magnetics_hash,
        "table_cached": result.table_cached,
        "table_built": result.table_built,
        "seconds": seconds[0],  # wall time of the evaluation on its worker
        "cpu_seconds": seconds[1],
    }


# -- the table ----------------------------------------------------------------------------------
def sweep_table(records: list[dict], parameters: list[str]) -> pd.DataFrame:
    """One row per point record: id, parameters, figures (NaN where absent), feasible, score, error."""
    figures = list(dict.fromkeys(k for r in records for k in r["figures"]))
    rows = [{"id": r["id"], **{p: _cell(r["params"][p]) for p in parameters}, **r["figures"],
             "feasible": bool(r["feasible"]), "score": float(r["score"]), "error": r["error"]} for r in records]
    df = pd.DataFrame(rows, columns=["id", *parameters, *figures, "feasible", "score", "error"])
    if figures:
        df[figures] = df[figures].astype(float)
    for p in parameters:
        kinds = {type(v) for v in df[p]}
        if len(kinds) > 1 and not kinds <= {int, float}:
            df[p] = df[p].map(str)  # e.g. turns [300, max]: one type per column for Parquet
    return df


def _cell(value: Any) -> Any:
    """A parameter value as a table cell: scalars as they are, mappings and lists as JSON text."""
    return json.dumps(value, sort_keys=True) if isinstance(value, dict | list) else value


def _write_frame(df: pd.DataFrame, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for name, write in (("sweep.csv", lambda p: df.to_csv(p, index=False)),
                        ("sweep.parquet", lambda p: df.to_parquet(p, index=False))):
        atomic_write(out / name, write)


# -- the best designs ---------------------------------------------------------------------------
def select_best(df: pd.DataFrame, n: int) -> tuple[pd.DataFrame, bool]:
    """The `n` feasible rows of highest score, or, when none is feasible, the `n` least infeasible.

    Returns (rows, whether they are feasible). Ties keep the expansion order;
    rows that were not evaluated (score −inf) are never chosen.
    """
    feasible = df[df["feasible"]]
    pool = feasible if len(feasible) else df[np.isfinite(df["score"])]
    return pool.sort_values("score", ascending=False, kind="mergesort").head(n), bool(len(feasible))


def write_best(plan: SweepPlan, df: pd.DataFrame, params: dict[str, dict], folder: Path) -> list[Path]:
    """Write the best designs as configs ``<rank>_<id>.yaml`` that solve / evaluate accept as they are."""
    for old in folder.glob("*.yaml") if folder.is_dir() else []:
        old.unlink()
    best, feasible = select_best(df, plan.spec.best)
    if best.empty:
        if folder.is_dir() and not any(folder.iterdir()):
            folder.rmdir()
        return []
    folder.mkdir(parents=True, exist_ok=True)
    stem = plan.base.get("name", Path(plan.source).stem)
    paths = []
    for rank, (_, row) in enumerate(best.iterrows(), start=1):
        config = with_params(plan.base, params[row["id"]])
        config["name"] = f"{stem}_{row['id']}"  # its own results/<name> folder, not the base design's
        text = _best_header(plan, row, params[row["id"]], rank, feasible) + yaml.safe_dump(
            config, sort_keys=False, allow_unicode=True)
        path = folder / f"{rank}_{row['id']}.yaml"
        atomic_write_text(path, text)
        paths.append(path)
    return paths


def _best_header(plan: SweepPlan, row: pd.Series, params: dict, rank: int, feasible: bool) -> str:
    settings = ", ".join(f"{k} = {v}" for k, v in params.items())
    if feasible:
        verdict = f"Feasible, score {row['score']:.4g} (the smallest relative margin over the requirements)."
    else:
        verdict = (f"NOT feasible: no design of the sweep meets every requirement; this is one of the least "
                   f"infeasible (score {row['score']:.4g}; tightest: {_binding(row)}).")
    date = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    return (f"# Design {rank} of the sweep of {plan.source}, point {row['id']} (written {date}).\n"
            f"# Parameters: {settings}\n# {verdict}\n"
            "# Written by mrvalve sweep: the sweep's base config with these parameters set, sweep section removed.\n")


def _binding(row: pd.Series) -> str:
    margins = {k: row[k] for k in row.index if parse_column(k).part == "margin" and math.isfinite(row[k])}
    if not margins:
        return "unknown"
    key = min(margins, key=margins.get)
    return f"{key.removesuffix('.margin')} margin {margins[key]:.3g}"


# -- metadata -----------------------------------------------------------------------------------
def _write_meta(plan: SweepPlan, result: SweepResult, out: Path, run: dict) -> None:
    spec = plan.spec
    meta = {
        "config": plan.source,
        "config_hash": config_hash(plan.raw),
        "base_config_hash": config_hash(plan.base),
        "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "mrvalve_version": __version__,
        "mode": "sample" if spec.sample else spec.mode,
        "sample": None if spec.sample is None else vars(spec.sample).copy(),
        "parameters": {p.path: list(p.values) if p.interval is None or spec.sample is None
                       else {"min": p.interval[0], "max": p.interval[1], "log": p.log} for p in spec.parameters},
        "points": {"total": result.n_points, "computed": run["computed"], "resumed": result.n_skipped,
                   "duplicates_dropped": run["duplicates"], "not_buildable": result.n_failed,
                   "feasible": result.n_feasible},
        "jobs": None if run["cluster"] else run["jobs"],
        "cluster": run["cluster"],
        "wall_time_s": round(result.wall_time, 3),
        "tables": {"built": result.tables_built, "reused": result.tables_reused, "cache": run["cache"]},
        "best": [p.name for p in result.best_files],
    }
    atomic_write_text(out / "sweep_meta.yaml", yaml.safe_dump(meta, sort_keys=False, allow_unicode=True))


# -- Pareto front -------------------------------------------------------------------------------
def pareto_front(df: pd.DataFrame, objectives: dict[str, str], among: str = "feasible") -> pd.Series:
    """Boolean mask of the non-dominated rows for `objectives` (column → "min" or "max").

    Candidates are the feasible rows (``among="feasible"``, the default) or
    every evaluated row (``among="buildable"``: no error); a row with a
    non-finite objective is never on the front. A row is dominated when
    another candidate is at least as good in every objective and better in
    one; rows with equal objectives are all kept.
    """
    if among not in ("feasible", "buildable"):
        raise MrvalveError(f"among must be feasible or buildable, got {among!r}")
    signs = []
    for column, sense in objectives.items():
        if column not in df.columns:
            raise MrvalveError(f"objective {column!r} is not a column of the sweep table")
        if sense not in ("min", "max"):
            raise MrvalveError(f"objective {column!r}: sense must be min or max, got {sense!r}")
        signs.append(1.0 if sense == "min" else -1.0)
    values = df[list(objectives)].to_numpy(dtype=float) * np.array(signs)
    candidate = np.isfinite(values).all(axis=1)
    candidate &= df["feasible"].to_numpy(bool) if among == "feasible" else (df["error"] == "").to_numpy()
    front = np.zeros(len(df), dtype=bool)
    pool = values[candidate]
    for k, idx in enumerate(np.flatnonzero(candidate)):
        better_eq = (pool <= pool[k]).all(axis=1)
        strictly = (pool < pool[k]).any(axis=1)
        front[idx] = not (better_eq & strictly).any()
    return pd.Series(front, index=df.index, name="pareto")
