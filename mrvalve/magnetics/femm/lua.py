"""The FEMM script: a data prelude of Lua table constructors followed by the driver ``valve.lua``.

The driver (package data beside this module) is the one description of how
the problem is built, solved and post-processed, in FEMM's Lua 4.0 dialect.
Python renders only the prelude: the `FemmProblem` as MRV_* globals in mm.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from importlib import resources

import numpy as np

from ...base.errors import MrvalveError
from ...base.version import __version__
from ...geometry.model import Geometry
from ...materials.library import Material
from ..grid import GridSettings
from .problem import FemmOptions, FemmProblem, build_problem

DRIVER = "valve.lua"
"""The Lua driver's file name, package data of `mrvalve.magnetics.femm`."""
_ARC_MAXSEG = 2.0  # degrees per element along the open boundary's arc


def render_lua(
    geometry: Geometry,
    materials: Mapping[str, Material],
    currents: Sequence[float],
    results_path: str,
    *,
    grid: GridSettings | None = None,
    fem_path: str | None = None,
    options: FemmOptions | None = None,
    quit_at_end: bool = True,
) -> str:
    """The complete FEMM script for `geometry` with `materials` at coil `currents` (A, in coil order).

    `grid` gives the mesh sizes (m; default `GridSettings()`). `results_path`
    and `fem_path` (default: ``valve.fem`` beside the results) are written into
    the script as FEMM will see them, so give absolute paths: FEMM's working
    folder is its own. The script runs by hand as ``femm.exe
    -lua-script=valve.lua`` and closes FEMM at its end unless `quit_at_end` is
    False.
    """
    problem = build_problem(geometry, materials, currents, grid, options)
    fem_path = fem_path or _sibling(results_path, "valve.fem")
    header = (
        f"-- mrvalve {__version__}: FEMM 4.2 magnetostatic model of {_comment(geometry.name)}\n"
        "-- Run: femm.exe -lua-script=valve.lua (or xfemm's femmcli --lua-script=valve.lua).\n"
        "-- Lua 4.0 (FEMM's dialect); lengths in mm. Generated: edit the config, not this file.\n\n"
    )
    return header + render_prelude(problem, results_path, fem_path, quit_at_end) + "\n" + driver_text()


def driver_text() -> str:
    """The Lua driver ``valve.lua``, read from the package data."""
    source = resources.files(__package__).joinpath(DRIVER)
    try:
        return source.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise MrvalveError(
            f"the FEMM Lua driver {DRIVER} is missing from the installed mrvalve package ({source}); reinstall it"
        ) from None


def _sibling(path: str, name: str) -> str:
    cut = max(path.rfind("/"), path.rfind("\\"))
    return path[: cut + 1] + name


def _comment(text: str) -> str:
    return " ".join(str(text).split())


def _lua_str(text: str) -> str:
    """A double-quoted Lua string; bytes outside printable ASCII as decimal escapes."""
    out = []
    for byte in str(text).encode("utf-8"):
        ch = chr(byte)
        if ch in '"\\':
            out.append("\\" + ch)
        elif 32 <= byte < 127:
            out.append(ch)
        else:
            out.append(f"\\{byte:03d}")
    return '"' + "".join(out) + '"'


def _lua_num(x: float) -> str:
    x = float(x)
    if not math.isfinite(x):
        raise MrvalveError(f"a non-finite number ({x}) cannot be written into the FEMM script")
    if x == int(x) and abs(x) < 1e15:
        return str(int(x))
    return repr(x)


def _lua_rows(rows) -> str:
    """{{a, b}, {c, d}} with one row per line."""
    body = ",\n".join("  {" + ", ".join(_lua_num(v) for v in row) + "}" for row in rows)
    return "{\n" + body + "\n}" if body else "{}"


def _lua_record(fields: dict) -> str:
    parts = []
    for key, value in fields.items():
        if isinstance(value, str):
            parts.append(f"{key} = {_lua_str(value)}")
        elif isinstance(value, list | tuple | np.ndarray):
            parts.append(f"{key} = {_lua_rows(value)}")
        else:
            parts.append(f"{key} = {_lua_num(value)}")
    return "{" + ", ".join(parts) + "}"


def _lua_list(name: str, records: list[dict]) -> str:
    body = ",\n".join("  " + _lua_record(r) for r in records)
    return f"{name} = {{\n{body}\n}}\n" if body else f"{name} = {{}}\n"


def render_prelude(problem: FemmProblem, results_path: str, fem_path: str, quit_at_end: bool = True) -> str:
    """The data prelude: MRV_* globals of plain table constructors (mm, A, MS/m)."""
    seg_rows = [(int(i) + 1, int(j) + 1, int(b)) for i, j, b in problem.segments]
    out = [
        f"MRV_RESULTS = {_lua_str(results_path)}\n",
        f"MRV_FEM = {_lua_str(fem_path)}\n",
        f"MRV_QUIT = {1 if quit_at_end else 0}\n",
        f"MRV_NODES = {_lua_rows(problem.nodes)}\n",
        f"MRV_SEGMENTS = {_lua_rows(seg_rows)}\n",
        "MRV_BOUNDARY = " + _lua_record({
            "kind": problem.boundary, "name": "mrvalve_outer", "bdry_format": 2 if problem.boundary == "open" else 0,
            "c0": problem.c0, "radius": problem.radius, "zc": problem.z_centre, "maxseg": _ARC_MAXSEG,
            "lo": problem.arc_nodes[0] + 1, "hi": problem.arc_nodes[1] + 1,
        }) + "\n",
        _lua_list("MRV_MATERIALS", [
            {"name": m.name, "mu": m.mu, "sigma": m.sigma, "lamtype": m.lamtype, "strands": m.strands,
             "wire_d": m.wire_d, "bh": m.bh}
            for m in problem.materials
        ]),
        _lua_list("MRV_CIRCUITS", [
            {"tag": f"c{k + 1}", "name": name, "current": i} for k, (name, i) in enumerate(problem.circuits)
        ]),
        _lua_list("MRV_LABELS", [
            {"r": b.r, "z": b.z, "material": b.material, "automesh": 0, "meshsize": b.meshsize,
             "circuit": b.circuit, "turns": b.turns, "group": b.group}
            for b in problem.labels
        ]),
        _lua_list("MRV_PROBES", [{"tag": s.tag, "name": s.name, "points": _rounded(s.points)} for s in problem.probes]),
        _lua_list("MRV_PARTS", [{"tag": s.tag, "name": s.name, "points": _rounded(s.points)} for s in problem.parts]),
        _lua_list("MRV_STEPS", [{"tag": t, "coil": k + 1, "current": i} for t, k, i in problem.steps]),
    ]
    return "".join(out)


def _rounded(points: np.ndarray) -> np.ndarray:
    """Sample coordinates to 1 nm and weights to 12 significant digits, for a compact script."""
    out = points.copy()
    out[:, :2] = np.round(out[:, :2], 6)
    out[:, 2] = [float(f"{w:.12g}") for w in out[:, 2]]
    return out

