"""A study: the config with N coils, its validated ``optimise:`` section, and the config of each design."""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ...base.errors import ConfigError, MrvalveError
from ...design.parser import design_from_dict
from ...io.keypath import get_key
from ...io.yamlsource import Section, load_yaml
from ..parallel import check_count
from ..point import check_shared_settings, with_params
from .coils import coils_for, table_currents
from .spec import OptimiseSpec, Variable, optimise_spec


@dataclass(frozen=True)
class Study:
    """Everything a run needs: the N-coil base config, the validated spec, where tables are cached."""

    name: str
    source: str  # config file
    raw: dict  # the config with N coils, the optimise section removed
    spec: OptimiseSpec
    coils: int
    cache_dir: str
    n_constraints: int  # requirement results and optimise.constraints bounds (NSGA-II constraints)

    def params(self, x: Sequence[float]) -> dict[str, Any]:
        """The config values (config units) at one search point."""
        return {v.key: v.value(xi) for v, xi in zip(self.spec.variables, x, strict=True)}

    def start(self) -> np.ndarray | None:
        """The config's own design as a search point, when every variable lies within its bounds."""
        out = []
        for v in self.spec.variables:
            x = v.coordinate(get_key(self.raw, v.key))
            if x is None:
                return None
            out.append(x)
        return np.array(out)


def load_study(config_path: str | Path, coils: int, cache_dir: str | Path) -> Study:
    """Read a config and its ``optimise:`` section for `coils` coils (errors name file, line and key).

    A mistake every design would share (``tables:``, the evaluation's
    sections) fails here, with its file and line, rather than in every evaluation.
    """
    check_count("--coils", coils)
    root = load_yaml(config_path)
    if not isinstance(root.data, dict) or not root.has("coils") or not root.items("coils"):
        raise root.error("needs a coils: list to optimise", "coils")
    for coil in root.items("coils"):
        if not isinstance(coil.data, dict):
            raise coil.error("each coil must be a mapping with name, turns and wire")
        coil.string("name")
    if not root.has("optimise"):
        raise root.error("is required by mrvalve optimise: give variables (key path: {min, max} or "
                         "{choices: [...]}) and objectives", "optimise")
    templates = _coil_templates(root)
    raw = {k: v for k, v in root.data.items() if k != "optimise"}
    raw, coil_map, state_map = coils_for(raw, coils, templates)
    raw = _strut_coils(raw, coil_map, coils, root)
    spec = optimise_spec(root, raw, coils, (coil_map, state_map))
    raw = _one_wire_size(raw, spec.variables)
    study = Study(str(raw.get("name", Path(config_path).stem)), str(config_path), raw, spec, coils,
                  str(cache_dir), _count_constraints(raw) + len(spec.constraints))
    check_shared_settings((design_config(raw, p) for p in _trial_params(study)), [v.key for v in spec.variables],
                          root.source.where)
    return study


def _strut_coils(raw: dict, coil_map: dict[str, str], coils: int, root: Section) -> dict:
    """The ``strut:`` section's damping and blocking coils renamed for `coils` coils (they must stay two)."""
    strut = raw.get("strut")
    if not isinstance(strut, dict) or not coil_map:
        return raw
    names = [c["name"] for c in raw["coils"]]
    old = list(coil_map)
    chosen = {key: strut.get(key, old[k] if k < len(old) else None)
              for k, key in enumerate(("damping_coil", "blocking_coil"))}
    renamed = {key: coil_map.get(name, name) for key, name in chosen.items() if isinstance(name, str)}
    if len(set(renamed.values())) < 2:
        raise ConfigError("--coils", f"{coils} coil{'s' if coils > 1 else ''} leave the strut's damping and "
                                     f"blocking coils the same coil ({', '.join(names)}); the strut needs two",
                          root.source.where("strut"))
    return {**raw, "strut": {**strut, **renamed}}


def _trial_params(study: Study) -> list[dict[str, Any]]:
    """The designs the shared settings are checked on: the config's own (when in bounds), the middle of the box."""
    start = study.start()
    middle = study.params([sum(v.bounds) / 2 for v in study.spec.variables])
    return ([study.params(start)] if start is not None else []) + [middle]


def _coil_templates(root: Section) -> list[dict] | None:
    sec = root.mapping("optimise")
    if not sec.has("coil_templates"):
        return None
    items = sec.items("coil_templates")
    if not items:
        raise sec.error("must list at least one coil", "coil_templates")
    for item in items:
        if not isinstance(item.data, dict):
            raise item.error("each coil template must be a coil mapping with name, turns and wire")
        item.string("name")
    return [item.data for item in items]


def _one_wire_size(raw: dict, variables: Sequence[Variable]) -> dict:
    """A wire-size variable replaces the other way of giving the size (awg ↔ diameter_mm)."""
    out = copy.deepcopy(raw)
    for v in variables:
        parent, _, last = v.key.rpartition(".")
        other = {"diameter_mm": "awg", "awg": "diameter_mm"}.get(last)
        if other and parent.endswith("wire"):
            wire = get_key(out, parent)
            if isinstance(wire, dict):
                wire.pop(other, None)
    return out


def _count_constraints(raw: dict) -> int:
    count = 0
    for req in raw.get("requirements") or []:
        if not isinstance(req, dict):
            continue
        kind = req.get("kind")
        if kind == "envelope":
            count += sum(k in req for k in ("max_radius_mm", "max_length_mm"))
        elif kind == "dp_band":
            count += sum(k in req for k in ("lower", "upper"))
        else:
            count += 1
    return count


def design_config(raw: dict, params: dict[str, Any]) -> dict:
    """The complete config of one design: `params` set, and the table grid spanned to its currents (A)."""
    out = with_params(raw, params)
    try:
        design = design_from_dict(out, source="<design point>")
    except MrvalveError:
        return out  # evaluate_point records why it cannot be built
    tables = dict(out["tables"]) if isinstance(out.get("tables"), dict) else {}
    tables["currents"] = table_currents(out, design)
    out["tables"] = tables
    return out


def best_config(study: Study, params: dict[str, Any]) -> dict:
    """The complete config of a design, as best.yaml holds it (no optimise section)."""
    return design_config(study.raw, params)
