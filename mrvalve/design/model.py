"""The validated valve, `Design`: the type every stage after the config parser takes.

It lives apart from the YAML parser (`mrvalve.design.parser`) so that the stages can name it
without importing the parser; the config and magnetics hashes that identify a design and
its lookup table are defined here too.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass

from ..base.errors import ConfigError
from ..geometry.model import Geometry
from ..magnetics.settings import SolverSettings
from ..materials.library import Material


@dataclass(frozen=True)
class Design:
    """A validated valve: its built geometry, materials and solver settings.

    `raw` is the config as written (mm), kept so results can carry it and
    sweeps can vary it by key path; `config_hash` identifies it.
    """

    name: str
    raw: dict
    geometry: Geometry
    materials: Mapping[str, Material]
    settings: SolverSettings
    config_hash: str
    magnetics_hash: str  # of the sections the lookup table depends on
    source: str  # file name, or "<dict>"


def config_hash(raw: dict) -> str:
    """SHA-256 of the config's canonical JSON form (key order does not matter)."""
    text = json.dumps(raw, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


MAGNETIC_SECTIONS = ("geometry", "coils", "probes", "materials", "solver", "tables")


# the field solvers' discretisation revisions: a table (or a cached one) built by another revision of its
# backend is another table, so a release that changes a backend's answers does not reuse the old tables
SOLVER_REVISIONS = {"fe": "p2-1", "fd": "grid-1", "femm": "lua-1"}
DEFAULT_BACKEND = SolverSettings.backend


def magnetics_hash(raw: dict) -> str:
    """Hash of the sections a lookup table depends on (not fluid, hydraulics or requirements), and of the
    field solver that builds it (the config's backend and that backend's revision)."""
    solver = raw.get("solver") if isinstance(raw.get("solver"), dict) else {}
    backend = solver.get("backend", DEFAULT_BACKEND)
    sections = {k: raw[k] for k in MAGNETIC_SECTIONS if k in raw}
    return config_hash({**sections, "_solver": f"{backend}:{SOLVER_REVISIONS.get(backend, '?')}"})


def with_currents(design: Design, currents: Mapping[str, float]) -> tuple[float, ...]:
    """Coil currents in coil order: overrides from `currents`, else each coil's operating current."""
    names = [c.name for c in design.geometry.coils]
    unknown = set(currents) - set(names)
    if unknown:
        raise ConfigError("--current", f"no coil named {', '.join(sorted(unknown))} (coils: {', '.join(names)})")
    for name, value in currents.items():
        if not math.isfinite(value):
            raise ConfigError("--current", f"{name}: the current must be a finite number of amps, got {value}")
    out = []
    for c in design.geometry.coils:
        value = currents.get(c.name, c.operating_current)
        if value is None:
            raise ConfigError(f"coils[{names.index(c.name)}]", "has no current", design.source)
        out.append(float(value))
    return tuple(out)
