"""A config parsed once, at the edge, into typed specs: the `Case` every command and study point computes on.

`load_case(path)` (a config file) and `case_from_dict(raw, source)` (a config dict, e.g. a sweep point's)
validate the design (`design.parser`), the table's current grid (`tables.grid`), the evaluator's sections
(`evaluation.spec`) and, when asked or when the config has a ``strut:`` or ``ride:`` section, the strut,
vehicle and ride (`system.spec`, `system.ridespec`). `case_of(design)` does the same for a validated design.
Each mistake is the spec parser's `ConfigError`, naming the file, line and key.

Compute code takes the case's specs and never reads the config as written (`Design.raw`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .design.model import Design
from .design.parser import design_from_dict, load_design
from .evaluation.gap import gap_annulus
from .evaluation.spec import EvalSpec, eval_spec
from .evaluation.stepmodel import StepModel, named_step_model
from .hydraulics.annulus import Annulus
from .system.ridespec import RideSpec, ride_spec
from .system.spec import SystemSpec, has_system, system_spec
from .tables.grid import current_axes


@dataclass(frozen=True)
class Case:
    """A validated config: the design and the specs its commands compute on (SI inside)."""

    design: Design
    evaluation: EvalSpec
    response: StepModel  # the step-response model (the config's response section, or the --response override)
    annulus: Annulus | None  # the gap around the first probe with the hydraulics' extra length (m); None: no fluid
    axes: tuple[np.ndarray, ...]  # A, the lookup table's current axis per coil (tables.currents)
    system: SystemSpec | None = None  # the strut and the vehicle; None when not parsed
    ride: RideSpec | None = None  # the ride section; None when the config has none or it was not parsed

    @property
    def probe(self) -> str:
        """The name of the probe the evaluation reads (the first)."""
        return self.design.geometry.probes[0].name


def case_of(design: Design, *, system: bool | None = None, ride: bool | None = None,
            response: str | None = None) -> Case:
    """The specs of a validated `design`, parsed once.

    `system` True parses the ``strut:`` and ``vehicle:`` sections (defaults stand in for absent ones), False
    leaves them out, None parses them when the config has a ``strut:`` or ``ride:`` section (`has_system`);
    `ride` likewise for the ``ride:`` section (None: with the system when the config has those sections).
    `response` (lumped | transient) overrides the config's step model.
    """
    axes = current_axes(design)
    evaluation = eval_spec(design)
    model = named_step_model(response, evaluation.response)
    sections = has_system(design.raw)
    parsed = system_spec(design) if (sections if system is None else system) else None
    rides = ride_spec(design) if ((sections and system is None) if ride is None else ride) else None
    return Case(design, evaluation, model, _annulus(design, evaluation), axes, parsed, rides)


def _annulus(design: Design, evaluation: EvalSpec) -> Annulus | None:
    """The gap annulus (m), None when the probe runs through no fluid (`evaluate` says so where it needs one)."""
    try:
        return gap_annulus(design, evaluation.hydraulics.extra_length)
    except ValueError:
        return None


def load_case(path: str | Path, *, system: bool | None = None, ride: bool | None = None,
              response: str | None = None) -> Case:
    """Read and validate a config file into its `Case` (`case_of` for the options)."""
    return case_of(load_design(path), system=system, ride=ride, response=response)


def case_from_dict(raw: dict, source: str = "<dict>", *, system: bool | None = None, ride: bool | None = None,
                   response: str | None = None) -> Case:
    """Validate a config dict into its `Case` (as `load_case` does for a file)."""
    return case_of(design_from_dict(raw, source), system=system, ride=ride, response=response)
