"""The forward model of reconciliation: its table cache, the eddy-current step (grid, reduced model in σ) and
the ΔP–flow rows with their own currents."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import shipped

from mrvalve.base.risetime import LEVELS, first_crossing
from mrvalve.design.parser import design_from_dict, load_design
from mrvalve.evaluation.spec import eval_spec
from mrvalve.reconcile import eddy
from mrvalve.reconcile import forward as forward_module
from mrvalve.reconcile.forward import Forward, _drop_at, _flow_curve
from mrvalve.reconcile.measured import CurrentStep, FieldCurve, FlowCurve

ORIGINAL = str(shipped.CONFIGS / "original_single_coil.yaml")
DUAL = str(shipped.CONFIGS / "dual_coil_051.yaml")
EN24 = 6.206e6  # S/m, the original valve's steel in the library
EN3A = 6.29e6  # S/m, the dual-coil valve's
ALUMINIUM = 3.5e7  # S/m


def field_curve(top: float) -> FieldCurve:
    currents = np.linspace(0.0, top, 5)[:, None]
    return FieldCurve("field.csv", currents, np.zeros(5), np.arange(2, 7))


def current_step(volts: float, duration: float, n: int = 120) -> CurrentStep:
    t = np.unique(np.concatenate([np.geomspace(2e-4, duration, n // 2), np.linspace(0.0, duration, n // 2)]))
    return CurrentStep("step.csv", t, np.zeros(len(t)), "coil", {"coil": volts}, np.arange(2, len(t) + 2))


def eddy_config(design, steel_ms_m: float, scale_all: bool = True) -> dict:
    """The config with the eddy-current response at σ_steel (MS/m); with `scale_all` the aluminium too
    (materials: {aluminium: {like: aluminium, conductivity: …}}), in proportion to the library's steel."""
    raw = copy.deepcopy(design.raw)
    raw["response"] = {"model": "transient", "steel_conductivity_MS_m": steel_ms_m}
    if scale_all:
        steel = EN24 if "en24" in str(raw["geometry"]["materials"]) else EN3A
        raw.setdefault("materials", {})["aluminium"] = {"like": "aluminium",
                                                         "conductivity": ALUMINIUM * steel_ms_m * 1e6 / steel}
    return raw


def rise_times(t: np.ndarray, i: np.ndarray, steady: float) -> tuple[float, float]:
    return tuple(first_crossing(t, i / steady, level) for level in LEVELS)


@pytest.fixture(scope="module")
def original():
    return load_design(ORIGINAL)


# -- the table cache -----------------------------------------------------------------------------
def test_a_rerun_into_the_same_cache_with_higher_currents_gets_a_table_that_covers_them(original, tmp_path,
                                                                                        monkeypatch):
    monkeypatch.setattr(forward_module, "POSITIVE_POINTS", 4)  # small tables: the cache is under test
    low = Forward(original, [field_curve(1.0)], tmp_path)
    low.predict(original.raw)
    high = Forward(original, [field_curve(3.0)], tmp_path)
    (field,) = high.predict(original.raw).values()  # the old cache key (field_hash alone) failed here
    assert high.context(original.raw).table.axes[0][-1] >= 3.0
    assert np.all(np.diff(field) > 0)
    again = Forward(original, [field_curve(1.0)], tmp_path)  # the first table is reused, not rebuilt
    assert np.array_equal(again.context(original.raw).table.axes[0], low.axes[0])


# -- ΔP–flow rows at their own currents ---------------------------------------------------------------
def test_rows_with_ripple_on_their_currents_are_predicted_at_each_rows_current(original, tmp_path, monkeypatch):
    monkeypatch.setattr(forward_module, "POSITIVE_POINTS", 6)  # a coarse table: kinks 0.6 A apart
    rng = np.random.default_rng(3)
    nominal = np.repeat([0.0, 0.7, 1.5, 2.2], 12)
    currents = np.clip(nominal * (1 + 0.01 * rng.standard_normal(len(nominal))), 0.0, None)[:, None]
    flow = np.tile(np.linspace(0.02, 0.5, 12) * 1e-3, 4)
    m = FlowCurve("dp.csv", flow, np.zeros(len(flow)), currents, np.arange(2, len(flow) + 2))
    forward = Forward(original, [m], tmp_path)
    ctx = forward.context(original.raw)
    fast = _flow_curve(ctx, m)
    exact = np.array([_drop_at(ctx, flow[[k]], currents[k])[0] for k in range(len(flow))])
    span = float(np.ptp(exact))
    assert np.max(np.abs(fast - exact)) < 1e-4 * span  # 1 % ripple: the per-coil quadratic within 1e-4 of the range
    on = nominal > 0
    assert np.ptp(fast[on] - _flow_curve(ctx, FlowCurve("dp.csv", flow, flow, nominal[:, None], m.lines))[on]) > 0


# -- the eddy-current step --------------------------------------------------------------------------
def test_step_grid_resolves_the_rise_and_ends_on_the_duration():
    t = eddy.step_grid(1.0, 0.14, 0.21)
    h = np.diff(t)
    assert t[0] == 0.0 and t[-1] == 1.0 and np.all(h > 0)
    assert np.max(h[1:] / h[:-1]) <= 2.0 + 1e-12  # variable BDF2 stays zero-stable
    rise = t[1:] <= eddy.HOLD * 0.21
    assert np.max(h[rise]) <= 0.14 / eddy.RISE_STEPS * (1 + 1e-9)
    assert h[0] <= 0.14 / eddy.FIRST_STEP_RATIO


def test_a_fit_sweeping_sigma_makes_the_lattice_runs_only(original, tmp_path, monkeypatch):
    """While `sweeping` (a fit varies σ alone) the first σ is served by the reduced model: the four lattice runs
    around it and no direct run that the fit's next σ would throw away; otherwise the first σ is one direct run."""
    monkeypatch.setattr(forward_module, "POSITIVE_POINTS", 4)  # a small table: the run bookkeeping is under test
    made = []

    def fake(design, spec, voltages, grid, direction, scale, fixed=None):  # a first-order rise, slower with σ
        made.append(scale)
        n, coils = len(grid), len(design.geometry.coils)
        i = 1.0 - np.exp(-grid / (1e-3 * (1.0 + math.log10(scale))))
        return eddy.EddyRun(grid, np.repeat(i[:, None], coils, axis=1), np.zeros(2), np.zeros((n, 2)),
                            np.ones(coils))

    monkeypatch.setattr(eddy, "solve_eddy", fake)
    m = current_step(13.94, 0.5, n=20)
    direct = Forward(original, [m], tmp_path / "direct", workers=1)
    direct.predict(eddy_config(original, 2.0))
    assert len(made) == 1 and not math.isclose(math.log10(made[0]) * eddy.NODES_PER_DECADE,
                                                     round(math.log10(made[0]) * eddy.NODES_PER_DECADE))
    made.clear()
    sweep = Forward(original, [m], tmp_path / "sweep", workers=1)
    sweep.sweeping = True
    (first,) = sweep.predict(eddy_config(original, 2.0)).values()
    family = next(iter(sweep._families.values()))
    assert family.reduced and family.first is None and len(made) == 4
    assert sorted(family.nodes) == sorted(round(math.log10(s) * eddy.NODES_PER_DECADE) for s in made)
    sweep.sweeping = False  # the family stays reduced: a fit's later σ reuse its nodes
    (again,) = sweep.predict(eddy_config(original, 2.0)).values()
    assert len(made) == 4 and np.array_equal(first, again)


@pytest.mark.slow
def test_the_eddy_current_step_settles_on_v_over_r_without_overshoot(original, tmp_path):
    """Original valve, 13.94 V: the old 40 geometric steps peaked 5.4 % above V/R (steps of a quarter of the
    elapsed time across the saturation knee); a physical RL(+eddy) step rises monotonically to V/R."""
    coil = original.geometry.coils[0]
    volts = 13.94
    steady = volts / (coil.resistance + coil.source_resistance)
    m = current_step(volts, 1.0)
    (current,) = Forward(original, [m], tmp_path).predict(eddy_config(original, 6.206, scale_all=False)).values()
    assert np.max(current) <= steady * (1 + 1e-4)
    assert abs(current[-1] / steady - 1) < 1e-3


@pytest.mark.slow
def test_the_reduced_model_in_sigma_matches_direct_runs(original, tmp_path):
    """Between the lattice nodes (half a decade apart) the cubic in log σ reproduces the solver: t63 and t95
    within 0.5 % (measured ≤ 0.15 %), the current curve within 0.3 % of the steady current (measured ≤ 0.1 %)."""
    m = current_step(13.94, 0.5)
    reduced = Forward(original, [m], tmp_path, workers=2)
    reduced.predict(eddy_config(original, 2.0))  # a first scale, solved directly; the next ones are reduced
    steady = 13.94 / original.geometry.coils[0].resistance
    for steel in (0.45, 1.3):
        (interpolated,) = reduced.predict(eddy_config(original, steel)).values()
        (direct,) = Forward(original, [m], tmp_path / f"direct{steel}").predict(eddy_config(original, steel)).values()
        a, b = rise_times(m.t, direct, steady), rise_times(m.t, interpolated, steady)
        assert all(abs(y / x - 1) < 5e-3 for x, y in zip(a, b, strict=True)), (steel, a, b)
        assert np.max(np.abs(interpolated - direct)) < 3e-3 * steady
    family = next(iter(reduced._families.values()))
    assert family.reduced and len(family.nodes) == 6  # nodes 10^6 … 10^7.25 S/m serve both
    again = Forward(original, [m], tmp_path)  # a rerun reads the nodes from the cache folder
    again.predict(eddy_config(original, 2.0))
    jobs = [job for s in (0.45, 1.3) for job in next(iter(again._families.values())).missing(
        ALUMINIUM * s * 1e6 / EN24)]
    assert jobs == []


@pytest.mark.slow
def test_scaling_every_conductor_switches_the_dual_valves_eddy_currents_off():
    """Dual-coil valve, small coil at 12 V: with the aluminium spacer scaled with the steel (materials key) the
    response at the effect's lower bound (0.2 MS/m) approaches σ = 0 (the lumped model on the solver's mesh);
    with only the steel scaled, the spacer's 35 MS/m keeps it far off."""
    design = load_design(DUAL)
    grid = eddy.step_grid(0.1, 4e-3, 30e-3)
    voltages = {"small": 12.0}

    def t63_at(raw: dict) -> float:
        d = design_from_dict(raw, design.source)
        spec = eval_spec(d)
        sigma = eddy.region_conductivity(d, spec)
        scale = max(sigma.values(), default=0.0)
        run = eddy.solve_eddy(d, spec, voltages, grid, {k: v / scale for k, v in sigma.items()}, scale)
        i = run.currents[:, 0]
        return rise_times(run.t, i, run.steady_currents[0])[0]

    scaled = eddy_config(design, 0.2)
    d = design_from_dict(scaled, design.source)
    assert math.isclose(eddy.region_conductivity(d, eval_spec(d))["spacer"], ALUMINIUM * 0.2e6 / EN3A)
    lumped = t63_at({**copy.deepcopy(design.raw), "response": {"model": "transient", "steel_conductivity_MS_m": 0.0},
                     "materials": {"aluminium": {"like": "aluminium", "conductivity": 0.0}}})
    near = abs(t63_at(scaled) / lumped - 1)
    steel_only = abs(t63_at(eddy_config(design, 0.2, scale_all=False)) / lumped - 1)
    assert near < 0.03 and steel_only > 5 * near, (near, steel_only)



@pytest.mark.parametrize("target", [31.3, 27.2])
def test_a_sigma_fit_starts_at_the_lattice_node_of_least_misfit(original, tmp_path, target):
    """A fit of the eddy-current σ alone starts at the reduced model's lattice node of least misfit, walking
    downhill (either way) from the node nearest its start, one misfit per node: the nodes it asks for are those
    from the start to one past the best (a misfit whose minimum lies at node coordinate `target`)."""
    from mrvalve.reconcile.effects import base_of
    from mrvalve.reconcile.fit import SIGMA, _Fitter
    from mrvalve.reconcile.unitbox import UnitBox

    fitter = _Fitter(Forward(original, [current_step(13.94, 0.05, n=20)], tmp_path, workers=1), base_of(original), ())
    params = fitter.parameters(("eddy_currents",))
    box = UnitBox(params)
    ratio = fitter.forward.eddy_scale(fitter.valve(("eddy_currents",), {SIGMA: 3.0})) / 3.0  # s (S/m) per MS/m

    def x(u) -> float:  # node coordinate of a unit-box point
        return math.log10(ratio * box.value(0, float(u[0]))) * eddy.NODES_PER_DECADE

    asked = []

    def misfit(u) -> float:
        asked.append(round(x(u), 9))
        return (x(u) - target) ** 2

    u0 = box.unit([3.0])
    start = fitter._lattice_start(("eddy_currents",), params, box, u0, {}, misfit)
    first, best = round(x(u0)), round(target)
    assert x(start) == pytest.approx(best, abs=1e-9)
    assert 27 < first < 31  # σ = 3 MS/m lies between the two targets
    walked = list(range(first, best + 2)) if best > first else [first, first + 1, *range(first - 1, best - 2, -1)]
    assert asked == walked
