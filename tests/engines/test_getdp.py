"""mrvalve's magnetics against an independent engine: Gmsh + GetDP (tests/engines/getdp.py).

Slow tier; every test is skipped, with the reason, where getdp or gmsh is not on PATH (.ci/run installs
Debian's packages when it runs as root). Run with `-s` to see the numbers each test prints.

1. The harness on its own: a long air-cored solenoid against closed forms.
2. The harness against mrvalve's fd backend on the shipped dual-coil valve (2 %, for now).
3. A GetDP mesh-convergence series on the two shipped valves: observed orders and the extrapolated
   reference values with their error estimates.
4. `test_builtin_solver_agrees_with_getdp`: the backend named BACKEND (fe) against that reference,
   within 0.3 % (skipped where mrvalve has no such backend).
"""

from __future__ import annotations

import functools
import math

import pytest
import shipped

import mrvalve
import mrvalve.design.solve
from engines.getdp import ConvergenceSeries, convergence_series, missing, solve_getdp
from mrvalve.base.units import MU0
from mrvalve.design.model import with_currents
from mrvalve.design.parser import design_from_dict

pytestmark = [pytest.mark.slow, pytest.mark.skipif(missing() is not None, reason=f"GetDP engine: {missing()}")]

CONFIGS = {"dual_coil_051": shipped.DUAL, "original_single_coil": shipped.ORIGINAL}
REFERENCE_RTOL = 5e-4  # the GetDP reference must be this good: a sixth of the 0.3 % it is used to check
FE_RTOL = 3e-3  # the built-in solver against GetDP's converged answer


@functools.cache
def _design(config: str):
    return mrvalve.load_design(CONFIGS[config])


@functools.cache
def _converged(config: str) -> ConvergenceSeries:
    """GetDP on mesh-size factors 2√2, 2, √2, 1 (about 7k to 70k unknowns), two levels at a time."""
    design = _design(config)
    return convergence_series(design.geometry, design.materials, with_currents(design, {}))


# --------------------------------------------------------------------------------------------- 1. closed form


def _solenoid(a_mm: float, t_mm: float, length_mm: float, turns: int, amps: float):
    raw = {
        "name": "solenoid",
        "geometry": {
            "regions": [{"name": "winding", "material": "copper", "rect": [a_mm, a_mm + t_mm, -length_mm / 2,
                                                                           length_mm / 2]}],
            "background": "air",
            "box": [30 * a_mm, -4 * length_mm, 4 * length_mm],
        },
        "coils": [{"name": "c", "region": "winding", "turns": turns, "wire": {"diameter_mm": 0.1}, "current": amps}],
        "probes": [{"name": "inside", "r": a_mm / 4, "z": [-length_mm / 20, length_mm / 20]}],
    }
    return design_from_dict(raw)


def _nagaoka(radius: float, length: float) -> float:
    """Nagaoka's coefficient of a current sheet: L = μ0 π a² N² K / ℓ (K → 1 for a long one)."""
    from scipy.special import ellipe, ellipk

    k2 = 4 * radius**2 / (4 * radius**2 + length**2)
    k, kp = math.sqrt(k2), math.sqrt(1 - k2)
    return 4 / (3 * math.pi * kp) * (kp**2 / k2 * (ellipk(k2) - ellipe(k2)) + ellipe(k2) - k)


def _thickness_factor(a: float, b: float) -> float:
    """λ of a uniform winding a ≤ r ≤ b over λ of a sheet at (a + b)/2, for an infinitely long solenoid.

    Inside the winding B falls linearly to 0 at r = b, so the flux within r is
    Φ(r) ∝ a² + ∫_a^r 2ρ (b − ρ)/(b − a) dρ, and λ ∝ the mean of Φ over the winding."""
    w = b - a
    integral = b * ((b**3 - a**3) / 3 - a**2 * w) - 2 / 3 * ((b**4 - a**4) / 4 - a**3 * w)  # ∫_a^b of the ∫ term
    return (a**2 + integral / w**2) / (0.5 * (a + b)) ** 2


@pytest.mark.filterwarnings("ignore::mrvalve.base.errors.MrvalveWarning")  # 80 A/mm² in 0.1 mm wire: a linear check
def test_getdp_long_solenoid_field_and_flux_linkage():
    """An air-cored solenoid, 20–20.5 mm radius, 200 mm long, 500 turns at 1 A, in a box 30 radii wide.

    * |H| inside (r = 5 mm, |z| ≤ 10 mm) against the exact centre field of a finite thick solenoid,
      μ0 J (ℓ/2) ln((b + √(b² + ℓ²/4)) / (a + √(a² + ℓ²/4))): 0.1 %.
    * λ against the thin long solenoid's μ0 π a_m² N² I/ℓ times Nagaoka's coefficient (0.919 here) and
      the winding's thickness factor (0.992, exact for an infinite solenoid): 0.2 %, the size of the end
      effects on the thickness factor that this product leaves out ((t/a)(a/ℓ) ≈ 0.25 %, times O(1)).
    """
    a, t, length, turns, amps = 20.0, 0.5, 200.0, 500, 1.0
    design = _solenoid(a, t, length, turns, amps)
    result = solve_getdp(design.geometry, design.materials, (amps,), mesh_size_factor=2.0)
    assert result.converged
    A, B, L = a * 1e-3, (a + t) * 1e-3, length * 1e-3
    j = turns * amps / ((B - A) * L)
    h_centre = j * L / 2 * math.log((B + math.hypot(B, L / 2)) / (A + math.hypot(A, L / 2)))
    a_mean = 0.5 * (A + B)
    lam = MU0 * math.pi * a_mean**2 * turns**2 * amps / L * _nagaoka(a_mean, L) * _thickness_factor(A, B)
    h_getdp, lam_getdp = result.probe("inside").mean_h, result.flux("c")
    print(f"\nsolenoid: |H| inside {h_getdp:.6g} A/m, exact centre {h_centre:.6g} ({h_getdp / h_centre - 1:+.2e}); "
          f"λ {lam_getdp:.6g} Wb-t, Nagaoka × thickness {lam:.6g} ({lam_getdp / lam - 1:+.2e}); "
          f"{result.unknowns} unknowns, {result.mesh_time + result.solve_time:.1f} s")
    assert h_getdp == pytest.approx(h_centre, rel=1e-3)
    assert lam_getdp == pytest.approx(lam, rel=2e-3)


# --------------------------------------------------------------------------------------------- 2. against fd


def test_getdp_agrees_with_fd_on_dual_coil_051():
    """The shipped dual-coil valve at its operating currents: fd at its default grid against GetDP's converged
    answer, within 2 % for now (gap mean |H|, each active segment's mean, each coil's λ)."""
    design = _design("dual_coil_051")
    fd = mrvalve.solve_design(design, backend="fd")
    reference = _converged("dual_coil_051")
    pairs = [("gap mean |H| (A/m)", fd.probe("gap").mean_h, reference.reference("gap.mean_H"))]
    pairs += [(f"active segment {k} mean |H| (A/m)", s.mean_h, reference.reference(f"gap.active_H[{k}]"))
              for k, s in enumerate(fd.probe("gap").segments)]
    pairs += [(f"λ {name} (Wb-t)", float(lam), reference.reference(f"lambda.{name}"))
              for name, lam in zip(fd.coil_names, fd.flux_linkage, strict=True)]
    print("\ndual_coil_051: fd (default grid) against GetDP (converged)")
    for label, ours, theirs in pairs:
        print(f"  {label:<34} fd {ours:<14.8g} GetDP {theirs:<14.8g} fd/GetDP − 1 = {ours / theirs - 1:+.3%}")
    for label, ours, theirs in pairs:
        assert ours == pytest.approx(theirs, rel=0.02), label


# --------------------------------------------------------------------------------------------- 3. convergence


@pytest.mark.parametrize("config", sorted(CONFIGS))
def test_getdp_mesh_convergence(config):
    """Four GetDP meshes (factors 2√2 … 1): every level converges (Newton), λ converges with an observed
    order ≥ 1.5, and every extrapolated quantity's estimated error is below REFERENCE_RTOL."""
    series = _converged(config)
    print(f"\n{config}: GetDP mesh-convergence series (order 2 elements)\n{series.table()}")
    assert all(r.converged for r in series.results)
    for name, q in series.quantities.items():
        assert q.relative_error < REFERENCE_RTOL, f"{name}: estimated error {q.relative_error:.1e}"
        if name.startswith("lambda.") and math.isfinite(q.order):
            assert q.order >= 1.5, f"{name}: observed order {q.order:.2f}"


# --------------------------------------------------------------------------------------------- 4. built-in solver

# ---- The check the new finite-element backend must pass: set BACKEND to the backend under test. ----
BACKEND = "fe"


@pytest.mark.skipif(BACKEND not in mrvalve.design.solve.BACKENDS, reason=f"backend {BACKEND} not yet available")
@pytest.mark.parametrize("config", sorted(CONFIGS))
def test_builtin_solver_agrees_with_getdp(config):
    """`solve_design(design, backend=BACKEND)` at the operating currents against GetDP's converged answer:
    gap mean |H|, each active segment's mean |H| and each coil's λ within 0.3 %."""
    design = _design(config)
    ours = mrvalve.solve_design(design, backend=BACKEND)
    reference = _converged(config)
    checks = [("gap.mean_H", ours.probe("gap").mean_h)]
    checks += [(f"gap.active_H[{k}]", s.mean_h) for k, s in enumerate(ours.probe("gap").segments)]
    checks += [(f"lambda.{name}", float(lam)) for name, lam in zip(ours.coil_names, ours.flux_linkage, strict=True)]
    assert {name for name, _ in checks} == set(reference.quantities)
    print(f"\n{config}: {BACKEND} against GetDP (converged)")
    for name, value in checks:
        print(f"  {name:<18} {BACKEND} {value:<14.8g} GetDP {reference.reference(name):<14.8g}"
              f" ({value / reference.reference(name) - 1:+.3%})")
    for name, value in checks:
        assert value == pytest.approx(reference.reference(name), rel=FE_RTOL), name
