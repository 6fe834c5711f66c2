"""One valve: `solve` (its field solution), `tables` (its lookup table, and `--check` against the committed
one) and `femm-lua` (its FEMM script)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..base.errors import MrvalveError
from ..io.outputs import writable_file, writable_folder, write_or_rescue
from .common import (
    CONFIG,
    CURRENT,
    JSON,
    Command,
    app,
    figure,
    guarded,
    load_design,
    note,
    parse_currents,
    print_json,
)
from .console import progress


@app.command(cls=Command)
def solve(
    config: Annotated[Path, CONFIG],
    current: Annotated[list[str] | None, CURRENT] = None,
    backend: Annotated[str | None, typer.Option(metavar="NAME", help="field solver: fe (built-in P2, the default), "
                                                                     "fd (tensor grid) or femm (FEMM 4.2 / xfemm); "
                                                                     "default: the config's solver.backend")] = None,
    as_json: Annotated[bool, JSON] = False,
    plot: Annotated[Path | None, typer.Option(metavar="FILE", help="write the |B| field map with flux lines "
                                                                   "(.png unless another extension is given)")] = None,
) -> None:
    """Solve the valve's nonlinear axisymmetric magnetostatics and report gap field, coils and saturation."""
    from ..design.solve import solve_design
    from ..magnetics.report import summary, summary_text
    from ..plots.field import field_map

    with guarded():
        plot = figure(plot, "--plot")
        design = load_design(config)
        solution = solve_design(design, parse_currents(current or []), backend, estimate=True)
        if plot is not None and solution.field is None:
            raise MrvalveError(f"--plot needs a field map, which the {backend} backend does not return; "
                               "use --backend fe")
        data = summary(design.geometry, solution)
        if as_json:
            print_json(data)
        else:
            typer.echo(summary_text(data))
        if plot is not None:
            written = write_or_rescue(plot, lambda p: field_map(design.geometry, solution, p), "--plot")
            note(f"field map written to {written}", as_json)


@app.command(cls=Command)
def tables(
    config: Annotated[Path, CONFIG],
    out: Annotated[Path | None, typer.Option(metavar="FOLDER", help="table folder (default results/<valve "
                                                                    "name>)")] = None,
    check: Annotated[bool, typer.Option("--check", help="rebuild and compare with the committed table")] = False,
    backend: Annotated[str | None, typer.Option(metavar="NAME", help="field solver: fe (built-in P2), fd or femm; "
                                                                     "default: the config's solver.backend")] = None,
    cold: Annotated[bool, typer.Option("--cold", help="solve every point from zero (no warm starts)")] = False,
) -> None:
    """Tabulate gap field and coil flux linkage / inductance over the grid of coil currents."""
    from ..design.solve import point_solver
    from ..tables.build import build_table, error_line, with_error_estimate
    from ..tables.store import check_table, load_table, save_table, table_folder
    from ..tables.table import CHECK_RTOL

    with guarded():
        design = load_design(config)
        folder = table_folder(design, out)
        if check:
            load_table(folder)  # the committed table must be there before the rebuild starts
        else:
            writable_folder(folder, "--out")
        solver = point_solver(design, backend)
        with progress("solving table points") as advance:
            table = build_table(design, solver, warm=not cold, progress=advance, backend=backend)
        if check:
            diffs = check_table(design, folder, table)
            if diffs:
                typer.echo(f"table drift in {folder} (tolerance {CHECK_RTOL:g} of each quantity's range):", err=True)
                for line in diffs:
                    typer.echo(f"  {line}", err=True)
                raise typer.Exit(code=1)
            typer.echo(f"{folder}: {table.shape} table matches the committed one (tolerance {CHECK_RTOL:g})")
            return
        table = with_error_estimate(design, table, backend)
        folder = write_or_rescue(folder, lambda f: save_table(table, f), "--out")
    shape = " × ".join(f"{n} {len(a)}" for n, a in zip(table.coil_names, table.axes, strict=True))
    typer.echo(f"{folder}: table of {shape} current points written (table.csv, profile_*.csv, table.json, meta.yaml)")
    if "discretisation_error" in table.meta:
        typer.echo(error_line(table.meta["discretisation_error"]))


@app.command("femm-lua", cls=Command)
def femm_lua(
    config: Annotated[Path, CONFIG],
    output: Annotated[Path, typer.Option("--output", "-o", metavar="FILE", help="Lua script to write")] = Path(
        "valve.lua"),
    current: Annotated[list[str] | None, CURRENT] = None,
) -> None:
    """Write the complete FEMM 4.2 Lua script of the valve, to run by hand: femm.exe -lua-script=valve.lua."""
    from ..design.model import with_currents
    from ..magnetics.femm import render_lua

    with guarded():
        writable_file(output, "--output")
        design = load_design(config)
        amps = with_currents(design, parse_currents(current or []))
        results = output.resolve().with_name(output.stem + "_results.txt")
        script = render_lua(design.geometry, design.materials, amps, str(results), grid=design.settings.grid)
        write_or_rescue(output, lambda p: p.write_text(script, encoding="utf-8"), "--output")
    typer.echo(f"{output}: FEMM script written; it writes its results to {results}")
