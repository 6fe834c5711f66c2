"""Effects act on the built valve (`change`) exactly as their config keys act through the design parser."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from mrvalve.reconcile.effects import EFFECTS, base_of, config_of, valve_of
from mrvalve.reconcile.forward import build, is_transient, with_lumped
from mrvalve.reconcile.synthetic import case_design


def _view(valve) -> tuple:
    """What the forward model reads of a valve, as exact text (repr round-trips floats)."""
    d = valve.design
    return (repr(valve.spec.fluid), repr(valve.spec.hydraulics), repr(valve.spec.response), repr(d.geometry.coils),
            repr({k: (m.conductivity, m.mu_r, m.bh_points) for k, m in d.materials.items()}),
            valve.yield_scale, valve.saturate_at)


def _values(effect_id: str, rng: np.random.Generator) -> dict[str, float]:
    return {p.name: p.from_fit(rng.uniform(*p.fit_bounds)) for p in EFFECTS[effect_id].parameters}


@pytest.mark.parametrize("which", ["configs/original_single_coil.yaml", "configs/dual_coil_051.yaml", "linear"])
def test_a_change_of_the_built_valve_equals_its_config_parsed(which):
    base = base_of(case_design(which))
    rng = np.random.default_rng(0)
    ids = [e.id for e in EFFECTS.values() if e.observe is None and not e.applies(base.valve)]
    singles = [(e,) for e in ids if EFFECTS[e].change is not None]
    pairs = [c for c in itertools.combinations(ids, 2) if EFFECTS[c[0]].family_id != EFFECTS[c[1]].family_id]
    for combo in singles + pairs[::5]:
        switched = {e: _values(e, rng) for e in combo}
        parsed = build(config_of(base, switched), base.design.source)
        assert _view(valve_of(base, switched)) == _view(parsed), combo


def test_the_step_model_is_read_in_one_place():
    base = base_of(case_design("configs/original_single_coil.yaml"))
    eddy = valve_of(base, {"eddy_currents": {"sigma_MS_m": 3.0}})
    assert not is_transient(base.valve.spec) and is_transient(eddy.spec)
    lumped = with_lumped(eddy.spec)
    assert not is_transient(lumped) and lumped.response.steel_conductivity is None
    assert eddy.field_key == base.valve.field_key  # the field is the same: its table is reused
