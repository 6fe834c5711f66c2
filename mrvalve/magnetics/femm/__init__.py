"""The FEMM 4.2 backend (``femm``): render the Lua script, run FEMM, read its results.

The Lua driver ``valve.lua`` (package data beside these modules) is the one
description of how the problem is built, solved and post-processed. Python
only turns a `Geometry` and its materials into flat data (`problem`), renders
it as a prelude of Lua table constructors in FEMM's units (`lua`), runs the
script (`run`) and parses the results file it writes into the same
`FieldSolution` the built-in solver returns (`results`).

The functions take a geometry, its materials and the coil currents (A, in coil
order); resolving a design's operating currents and overrides is the caller's.
Lengths are in mm inside the Lua and the results file and in metres
everywhere else.

>>> from mrvalve.magnetics.femm import DRIVER, RESULTS_NAME
>>> DRIVER, RESULTS_NAME  # the Lua driver beside these modules, and the file it writes
('valve.lua', 'results.txt')
"""

from __future__ import annotations

from .lua import DRIVER, driver_text, render_lua, render_prelude
from .problem import MM, FemmLabel, FemmMaterial, FemmOptions, FemmProblem, FemmSamples, build_problem
from .results import FEMM_PRECISION, RESULTS_HEADER, SENTINEL, FemmResults, parse_results, read_results
from .run import ENV_VAR, RESULTS_NAME, SCRIPT_NAME, FemmInstall, find_femm, run_script, solve_femm

__all__ = [
    "DRIVER", "ENV_VAR", "FEMM_PRECISION", "MM", "RESULTS_HEADER", "RESULTS_NAME", "SCRIPT_NAME", "SENTINEL",
    "FemmInstall", "FemmLabel", "FemmMaterial", "FemmOptions", "FemmProblem", "FemmResults", "FemmSamples",
    "build_problem", "driver_text", "find_femm", "parse_results", "read_results", "render_lua", "render_prelude",
    "run_script", "solve_femm",
]
