"""Many designs: `sweep` and `optimise`."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..io.outputs import writable_folder
from .common import (
    CLUSTER,
    JOBS,
    Command,
    app,
    guarded,
)
from .console import progress


@app.command(cls=Command)
def sweep(
    config: Annotated[Path, typer.Argument(metavar="CONFIG", help="valve config with a sweep: section (YAML)")],
    jobs: Annotated[int, JOBS] = 1,
    cluster: Annotated[str | None, CLUSTER] = None,
    out: Annotated[Path | None, typer.Option(metavar="FOLDER", help="output folder (default "
                                                                    "results/sweeps/<config name>)")] = None,
    resume: Annotated[bool, typer.Option("--resume", help="keep finished points of an interrupted run")] = False,
    plot: Annotated[bool, typer.Option("--plot", help="draw the trade-off with the Pareto front")] = False,
) -> None:
    """Evaluate a grid or sample of designs in parallel; each finished point is saved at once."""
    from ..plots.sweep import sweep_plot
    from ..studies.sweep import run_sweep

    folder = out if out is not None else Path("results") / "sweeps" / config.stem
    with guarded(f"interrupted; the finished points are kept in {folder}: rerun with --resume to go on"):
        writable_folder(folder, "--out")
        with progress("sweep points") as advance:
            result = run_sweep(config, folder, jobs=jobs, cluster=cluster, resume=resume, progress=advance)
        if plot:
            typer.echo(f"trade-off plot: {sweep_plot(result, folder / 'tradeoff.png')}")
    typer.echo(result.summary())


@app.command(cls=Command)
def optimise(
    config: Annotated[Path, typer.Argument(metavar="CONFIG", help="valve config with an optimise: section "
                                                                  "(YAML)")],
    coils: Annotated[int, typer.Option(metavar="N", help="number of independently driven coils")] = 2,
    budget: Annotated[int | None, typer.Option(metavar="N", help="total design evaluations (default 400, "
                                                                 "the library's DEFAULT_BUDGET)")] = None,
    seed: Annotated[int, typer.Option(metavar="N", help="random seed (same seed, same result)")] = 0,
    jobs: Annotated[int, JOBS] = 1,
    cluster: Annotated[str | None, CLUSTER] = None,
    out: Annotated[Path | None, typer.Option(metavar="FOLDER", help="output folder (default "
                                                                    "results/optimise/<name>_<N>coil)")] = None,
    all_figures: Annotated[bool, typer.Option("--all-figures", help="evaluate every figure of every design "
                                              "(history.csv); by default a search on the score computes only "
                                              "what the requirements read")] = False,
) -> None:
    """Search the design variables for N coils under the config's requirements; write the best config."""
    from ..io.files import folder_lock
    from ..plots.optimise import write_optimisation_figures
    from ..studies.optimise import run_optimisation, summary_text

    folder = out if out is not None else Path("results") / "optimise" / f"{config.stem}_{coils}coil"
    with guarded("interrupted; nothing of this run is kept (the optimiser has no --resume)"):
        writable_folder(folder, "--out")
        with progress("evaluations") as advance:
            result = run_optimisation(config, coils, folder, budget=budget, seed=seed, jobs=jobs, cluster=cluster,
                                      progress=advance, all_figures=all_figures)
        with folder_lock(folder, config):
            result = write_optimisation_figures(result, folder)
    typer.echo(summary_text(result))
