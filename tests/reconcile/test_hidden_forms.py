"""The independent hidden-effect generator (tests/hidden_forms.py): each form does what it says.

Closed forms where there are any (Newtonian and power-law slot flow, a lagged
ramp, an RL step, a constant-compliance lag), else the property that defines
the effect. The noise generators are checked for their stated σ, ρ and tails.
No model is built: the effects run on hand-made baseline parts.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import bench_reconcile as bench  # noqa: E402
import hidden_forms as hf  # noqa: E402

from mrvalve.hydraulics.annulus import Annulus  # noqa: E402
from mrvalve.reconcile.measured import CurrentStep, FlowCurve, PressureStep  # noqa: E402

ETA, RHO_F = 0.112, 3050.0  # Pa·s, kg/m³
GAP = 0.9e-3  # m


# --- pure forms ---------------------------------------------------------------------------------------
def test_slot_flow_integral_matches_newtonian_and_power_law_closed_forms():
    q = np.array([1e-4, 1e-3, 1e-2])  # m²/s
    newton = hf.slot_gradient(q, GAP, hf.carreau_yasuda(ETA, 0.0, 1.0))
    assert newton == pytest.approx(12 * ETA * q / GAP**3, rel=2e-3)
    k, n, h = 2.0, 0.5, GAP / 2
    power = hf.slot_gradient(q, GAP, lambda g: k * g ** (n - 1))
    closed = k * ((1 / n + 2) * q / (2 * h ** (1 / n + 2))) ** n  # q = 2(G/k)^(1/n) h^(1/n+2)/(1/n+2)
    assert power == pytest.approx(closed, rel=5e-3)


def test_carreau_yasuda_thins_more_at_higher_flow_and_not_at_all_with_n_1():
    q = np.array([1e-4, 1e-3, 5e-3])
    base = hf.slot_gradient(q, GAP, hf.carreau_yasuda(ETA, 0.0, 1.0))
    same = hf.slot_gradient(q, GAP, hf.carreau_yasuda(ETA, 1e-4, 1.0))
    thin = hf.slot_gradient(q, GAP, hf.carreau_yasuda(ETA, 1e-4, 0.5)) / base
    assert same == pytest.approx(base, rel=1e-6)
    assert np.all(np.diff(thin) < 0) and thin[-1] < 0.8


def test_first_order_lag_of_a_ramp_is_exact():
    t = np.linspace(0, 0.05, 300)
    tau = 4e-3
    assert hf.first_order_lag(t, t, tau) == pytest.approx(t - tau * (1 - np.exp(-t / tau)), abs=1e-12)


def test_delay_shifts_by_exactly_the_delay_and_holds_the_start():
    t = np.linspace(0, 0.1, 1001)
    y = 1 + t**2
    out = hf.delayed(t, y, 6e-3)
    late = t >= 6e-3
    assert out[late] == pytest.approx(1 + (t[late] - 6e-3) ** 2, abs=1e-6)  # linear interpolation of t²
    assert np.all(out[~late] == 1.0)


def test_stretched_response_of_a_step_is_the_kohlrausch_curve_and_beta_1_the_first_order_lag():
    t = np.linspace(0, 0.2, 4001)
    step = np.where(t > 0, 1.0, 0.0)
    tau = 10e-3
    out = hf.stretched_response(t, step, tau, 0.6)
    later = t > 5e-3  # the sampled step rises over 50 µs: half a sample late where S is steep
    assert out[later] == pytest.approx(1 - np.exp(-(t[later] / tau) ** 0.6), abs=2e-3)
    assert hf.stretched_response(t, step, tau, 1.0)[later] == pytest.approx(
        hf.first_order_lag(t, step, tau)[later], abs=3e-3)


def test_compliance_lag_is_first_order_with_tau_rh_c_and_faster_when_the_bulk_modulus_rises():
    t = np.linspace(0, 0.1, 2001)
    target = np.where(t > 0, 20e5, 1e5)
    r_h, c0 = 1e9, 5e-12  # Pa·s/m³, m³/Pa: τ = 5 ms
    constant = hf.compliant_pressure(t, target, r_h, c0, p_ref=1e12)
    late = t - t[1] / 2  # the sampled step rises over the first interval: half of it late
    assert constant[1:] == pytest.approx(20e5 - 19e5 * np.exp(-late[1:] / 5e-3), abs=1e-3 * 19e5)
    stiffening = hf.compliant_pressure(t, target, r_h, c0, p_ref=5e5)
    t63 = [t[np.argmax(p > 1e5 + 0.632 * 19e5)] for p in (constant, stiffening)]
    assert t63[0] == pytest.approx(5e-3, rel=0.02) and t63[1] < 0.5 * t63[0]


def _linear_coil(L=0.5, points=200):
    i = np.linspace(0, 3, points)
    return i, L * i


def test_coil_ode_with_a_linear_inductance_is_the_rl_step_and_a_source_resistance_lowers_the_current():
    t = np.linspace(0, 0.5, 501)
    i_grid, flux = _linear_coil()
    out = hf.coil_current(t, i_grid, flux, 12.0, 6.0)
    assert out == pytest.approx(2.0 * (1 - np.exp(-t * 6.0 / 0.5)), abs=2e-5)
    with_source = hf.coil_current(t, i_grid, flux, 12.0, 6.0, r_source=2.0)
    assert with_source[-1] == pytest.approx(12 / 8 * (1 - math.exp(-0.5 * 8 / 0.5)), rel=1e-4)


def test_self_heating_settles_at_the_thermal_fixed_point_with_its_time_constant():
    t = np.linspace(0, 60, 601)
    i_grid, flux = _linear_coil(L=0.05)
    v, r20, dt_ss, tau = 12.0, 6.0, 80.0, 8.0
    out = hf.coil_current(t, i_grid, flux, v, r20, dT_ss=dt_ss, tau_th=tau)
    # fixed point: ΔT = ΔT_ss·i²R/P0, i = V/R, R = R20(1 + αΔT)  →  ΔT = ΔT_ss·R20/R
    d_t = dt_ss
    for _ in range(100):
        d_t = dt_ss / (1 + hf.ALPHA_CU * d_t)
    assert out[-1] == pytest.approx(v / (r20 * (1 + hf.ALPHA_CU * d_t)), rel=1e-4)
    drop = out[10] - out[10:]  # t ≥ 1 s: only the heating acts
    k63 = np.argmax(drop > 0.632 * drop[-1])
    assert 0.7 * tau < t[10 + k63] - t[10] < 1.2 * tau  # ΔT's time constant, shortened a little by the falling power


# --- effects on hand-made baseline parts ---------------------------------------------------------------
def _bench(templates, parts):
    fluid = SimpleNamespace(density=RHO_F, viscosity=ETA)
    context = SimpleNamespace(spec=SimpleNamespace(fluid=fluid), annulus=Annulus(GAP, 0.01545, 0.05))
    design = SimpleNamespace(geometry=SimpleNamespace(coils=[SimpleNamespace(operating_current=2.0)]))
    return hf.Bench(design, tuple(templates), None, context, dict(parts))


def _sweep():
    """Off, on at 2 A, off again: 4 flows each."""
    q = np.tile(np.linspace(0.1e-3, 0.4e-3, 4), 3)
    currents = np.repeat([0.0, 2.0, 0.0], 4)[:, None]
    m = FlowCurve("f.csv", q, np.zeros(12), currents, np.arange(12))
    viscous = 1e9 * q
    fieldpart = np.where(currents[:, 0] > 0, 10e5, 0.0)
    return m, hf.Signal(viscous, fieldpart, np.zeros(12))


def _steps():
    t = np.linspace(0, 0.1, 1001)
    i = 2 * (1 - np.exp(-t / 0.02))
    c = CurrentStep("i.csv", t, np.zeros_like(t), "coil", {"coil": 12.0}, np.arange(len(t)))
    p = PressureStep("p.csv", t, np.zeros_like(t), 2e-4, {"coil": 12.0}, np.arange(len(t)))
    return (c, p), {0: hf.Signal.of(i), 1: hf.Signal(np.full_like(t, 2e5), 10e5 * i / 2, np.zeros_like(t))}


def test_reynolds_minor_losses_are_quadratic_in_k_inf_and_linear_in_a():
    m, s = _sweep()
    b = _bench([m], {0: s})
    quadratic = hf.HIDDEN["minor_losses_re"].apply(b, {0: s}, {"K_inf": 4.0, "A": 0.0})[0].extra
    area = b.context.annulus.width * GAP
    assert quadratic == pytest.approx(4.0 * RHO_F / 2 * (m.flow / area) ** 2, rel=1e-12)
    linear = hf.HIDDEN["minor_losses_re"].apply(b, {0: s}, {"K_inf": 0.0, "A": 200.0})[0].extra
    assert linear / m.flow == pytest.approx(200.0 * ETA / (2 * 2 * GAP * area), rel=1e-9)  # A·η·v/(2·D_h)


def test_field_losses_and_weaker_fluid_scale_only_the_field_part():
    m, s = _sweep()
    b = _bench([m], {0: s})
    q_c = m.flow[5] / 1e-3  # L/s
    exp = hf.HIDDEN["field_loss_exp"].apply(b, {0: s}, {"Q_c_lps": q_c, "m": 1.5})[0]
    assert exp.field[5] == pytest.approx(10e5 / math.e) and exp.base == pytest.approx(s.base)
    tanh = hf.HIDDEN["field_loss_tanh"].apply(b, {0: s}, {"Q_c_lps": q_c})[0]
    assert tanh.field[5] == pytest.approx(10e5 * math.tanh(1.0))
    weak = hf.HIDDEN["weaker_fluid"].apply(b, {0: s}, {"s_sat": 0.7, "r0": 0.5})[0]
    assert weak.field[4:8] == pytest.approx(10e5 * (0.7 + 0.3 * math.exp(-2.0)))
    assert weak.total[:4] == pytest.approx(s.total[:4])


def test_remanence_offsets_only_the_off_rows_recorded_after_the_energised_state():
    m, s = _sweep()
    out = hf.HIDDEN["remanence"].apply(_bench([m], {0: s}), {0: s}, {"r": 0.05})[0]
    assert out.total[:8] == pytest.approx(s.total[:8])  # virgin off state and on state unchanged
    assert out.total[8:] - s.total[8:] == pytest.approx(np.full(4, 0.05 * 10e5))


def test_warming_thins_the_viscous_part_along_the_record():
    m, s = _sweep()
    out = hf.HIDDEN["warming"].apply(_bench([m], {0: s}), {0: s}, {"dT_end_K": 10.0, "b_per_K": 0.025})[0]
    ratio = out.base / s.base
    assert ratio[0] == 1.0 and ratio[-1] == pytest.approx(math.exp(-0.25)) and np.all(np.diff(ratio) < 0)
    assert out.field == pytest.approx(s.field)


def test_zero_drift_and_quadratic_sensor():
    m, s = _sweep()
    b = _bench([m], {0: s})
    drift = hf.HIDDEN["zero_drift"].apply(b, {0: s}, {"z0_bar": 0.8, "drift_bar": 0.4})[0].total - s.total
    assert drift.mean() == pytest.approx(0.8e5) and drift[-1] - drift[0] == pytest.approx(0.4e5)
    quad = hf.HIDDEN["quadratic_sensor"].apply(b, {0: s}, {"c": 0.05})[0].total
    top = s.total.max()
    assert quad == pytest.approx(s.total + 0.05 * s.total**2 / (1.25 * top))


def test_late_supply_shifts_current_and_pressure_by_the_delay():
    templates, parts = _steps()
    out = hf.HIDDEN["late_supply"].apply(_bench(templates, parts), parts, {"delay_ms": 6.0})
    t = templates[0].t
    shift = 60  # samples of 0.1 ms
    assert out[0].total[shift:] == pytest.approx(parts[0].total[:-shift], abs=1e-9)
    assert out[1].total[shift:] == pytest.approx(parts[1].total[:-shift], abs=1e-3)
    assert np.all(out[0].total[t < 6e-3] == 0.0) and np.all(out[1].total[t < 6e-3] == 2e5)


def test_sensor_dead_time_and_lag_act_on_their_channel_only():
    templates, parts = _steps()
    b = _bench(templates, parts)
    dead = hf.HIDDEN["dead_time_dp"].apply(b, parts, {"delay_ms": 3.0})
    assert dead[0].total == pytest.approx(parts[0].total)
    assert dead[1].total[30:] == pytest.approx(parts[1].total[:-30], abs=1e-3)
    lag = hf.HIDDEN["lag_current"].apply(b, parts, {"tau_ms": 5.0})
    assert lag[1].total == pytest.approx(parts[1].total)
    t = templates[0].t  # i = 2(1 − e^(−t/τ1)) through a lag τ2: 2(1 − (τ1 e^(−t/τ1) − τ2 e^(−t/τ2))/(τ1 − τ2))
    closed = 2 * (1 - (0.02 * np.exp(-t / 0.02) - 0.005 * np.exp(-t / 0.005)) / 0.015)
    assert lag[0].total == pytest.approx(closed, abs=2e-4)


def test_two_time_constant_chains_lag_the_field_part_only():
    templates, parts = _steps()
    out = hf.HIDDEN["chain_two_tau"].apply(_bench(templates, parts), parts,
                                           {"tau1_ms": 2.0, "tau2_ms": 30.0, "w": 0.6})
    assert out[1].base == pytest.approx(parts[1].base) and out[0].total == pytest.approx(parts[0].total)
    assert np.all(out[1].field[1:] < parts[1].field[1:])


# --- noise ------------------------------------------------------------------------------------------
N = 40000


def _noise(kind, sigma=1.0, t=None, seed=3):
    return hf.NOISES[kind](N, sigma, np.random.default_rng(seed), t)


def test_white_and_ar1_have_the_stated_sigma_and_correlation():
    white = _noise("white", 2.0)
    assert white.std() == pytest.approx(2.0, rel=0.02)
    ar = _noise("ar1", 2.0)
    assert ar.std() == pytest.approx(2.0, rel=0.04)
    assert np.corrcoef(ar[:-1], ar[1:])[0, 1] == pytest.approx(hf.RHO, abs=0.02)
    assert abs(np.corrcoef(white[:-1], white[1:])[0, 1]) < 0.02


def test_student_t_has_unit_variance_scale_and_heavy_tails():
    x = _noise("student_t")
    iqr = np.subtract(*np.percentile(x, [75, 25]))
    assert iqr == pytest.approx(2 * 0.7649 / math.sqrt(3), rel=0.03)  # t(3) quartile 0.7649, scaled to σ = 1
    assert np.mean(np.abs(x) > 4) > 50 * 6.3e-5  # Gaussian: 6.3e-5 beyond 4σ


def test_hum_is_50_hz_with_a_drift_and_zero_errors_are_0_2_percent_of_range():
    t = np.arange(N) / 2000.0
    x = _noise("hum", t=t)
    spectrum = np.abs(np.fft.rfft(x - np.polyval(np.polyfit(t, x, 1), t)))
    assert np.fft.rfftfreq(N, 1 / 2000.0)[np.argmax(spectrum)] == pytest.approx(50.0, abs=0.1)
    assert abs(np.polyfit(t, x, 1)[0] * t[-1]) == pytest.approx(2.0, rel=0.05)  # ±σ over the record
    clean = np.linspace(0, 10, N)
    zero = hf.noise("zero", clean, 0.001, np.random.default_rng(1))
    assert abs(zero.mean()) == pytest.approx(0.02, rel=0.05)  # 0.2 % of the range 10
    assert abs(np.polyfit(clean, zero, 1)[0] * 10) == pytest.approx(0.02, rel=0.05)


def test_outliers_are_a_few_gross_errors():
    x = _noise("outliers")
    gross = np.abs(x) > 7
    assert gross.sum() == pytest.approx(hf.OUTLIER_FRACTION * N, rel=0.05)
    assert x[~gross].std() == pytest.approx(1.0, rel=0.02)


# --- the batch ------------------------------------------------------------------------------------------
def test_every_case_is_well_formed_and_draws_are_seeded():
    names = [c.name for c in hf.CASES]
    assert len(names) == len(set(names))
    for c in hf.CASES:
        assert c.group in hf.GROUPS and c.campaign in hf.CAMPAIGNS and c.noise in hf.NOISES
        assert all(h in hf.HIDDEN for h in c.hidden)
    assert {c.group for c in hf.CASES if not c.in_library} == {"outside"}
    assert hf.draw("minor_losses_re", np.random.default_rng(5)) == hf.draw("minor_losses_re",
                                                                           np.random.default_rng(5))


def test_classes_of_the_readme_table():
    control, outside = hf.Case("c", "controls", "sweep"), hf.Case("o", "outside", "steps", ("late_supply",))
    pair = hf.Case("p", "circuit", "heating", ("self_heating", "source_resistance_ode"))
    assert bench.classify(control, "explained", {"friction_offset"}, set()) == "false alarm"
    assert bench.classify(control, "agrees", set(), set()) == "quiet"
    assert bench.classify(outside, "explained", {"chain_formation"}, set()) == "overclaimed"
    assert bench.classify(outside, "partly explained", {"chain_formation"}, set()) == "honest"
    assert bench.classify(outside, "explained", {"current_sensor", "pressure_sensor"}, set()) == "honest"
    assert bench.classify(pair, "explained", {"coil_heating", "source_resistance"}, set()) == "identified"
    assert bench.classify(pair, "explained", {"coil_heating"}, set()) == "misnamed"
    assert bench.classify(pair, "unexplained", set(), set()) == "unexplained"
