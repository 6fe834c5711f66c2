"""Doubtful operating points: a current density no enamelled wire survives, steel driven far past its B–H data.

Both checks look at a solved point and return plain messages; `mrvalve.design.solve` turns them into
`MrvalveWarning`s, at most one per coil and one per steel material for each solve or table.

Wire current density.  With no cooling at all, copper at current density J heats at
dT/dt = ρ·J² / c_v (ρ = 1.72e-8 Ω·m at 20 °C, c_v = 3.45e6 J/(m³·K), 8960 kg/m³ × 385 J/(kg·K)).
At `WIRE_J_LIMIT` = 100 A/mm² that is 50 K/s (faster as ρ rises), so a winding at 20 °C passes the
240 °C of the hottest enamel class in under 5 s: a valve coil held on that long is destroyed,
however it is cooled.  Continuous ratings of enamelled windings are 2–6 A/mm² and short-time ones
some tens of A/mm², so the limit is far above any real design; the shipped configs run at up to
19 A/mm², and the sweep and optimiser designs at 12 V stay below 80 A/mm².

Steel flux density.  Past its last tabulated point (H_last, B_last) a B–H curve continues with
slope μ0, so 1 T more (`FLUX_MARGIN`) needs another 1/μ0 ≈ 800 kA/m, several times the H_last of
every library steel (35–325 kA/m).  A part whose peak |B| is that far out is driven by an absurd
current or sits on a curve that stops far too early; the result rests on the extrapolation alone.
"""

from __future__ import annotations

from collections.abc import Mapping

from ..base.units import MM2
from ..geometry.model import Coil, Geometry
from ..materials.library import Material
from .solution import FieldSolution, PartSaturation

WIRE_J_LIMIT: float = 100.0 / MM2
"""Wire current density (A/m², 100 A/mm²) above which no enamelled winding survives a DC operating point."""

FLUX_MARGIN: float = 1.0
"""How far (T) a steel part's peak |B| may pass its B–H curve's last point before the point is doubtful."""


def wire_current_doubt(coil: Coil, current: float) -> str | None:
    """Why `current` (A) is doubtful in `coil`'s wire, or None when the current density is survivable."""
    j = abs(current) / coil.wire.copper_area
    if j <= WIRE_J_LIMIT:
        return None
    return (f"coil {coil.name!r}: {current:g} A gives a current density of {j * MM2:.4g} A/mm² in the "
            f"{coil.wire.label} wire, beyond the {WIRE_J_LIMIT * MM2:g} A/mm² no enamelled winding survives "
            "(copper then heats by more than 50 K/s)")


def steel_flux_doubt(part: PartSaturation, material: Material) -> str | None:
    """Why `part`'s peak |B| is doubtful, or None when it stays within `FLUX_MARGIN` of the last B–H point."""
    if not material.bh_points:
        return None
    h_last, b_last = material.bh_points[-1]
    if part.b_peak <= b_last + FLUX_MARGIN:
        return None
    return (f"steel {material.name!r} (part {part.region!r}): peak |B| = {part.b_peak:.4g} T, far beyond the "
            f"B–H curve's last point ({h_last:g} A/m, {b_last:g} T); the result rests on extrapolation at slope μ0")


def doubts(geometry: Geometry, materials: Mapping[str, Material], solution: FieldSolution) -> dict[str, str]:
    """Messages about a solved point, one per doubtful coil ("coil:NAME") and steel material ("steel:NAME").

    For a material in several parts the part with the highest peak |B| speaks for it.
    """
    out: dict[str, str] = {}
    for coil, current in zip(geometry.coils, solution.currents, strict=True):
        message = wire_current_doubt(coil, float(current))
        if message:
            out[f"coil:{coil.name}"] = message
    for part in sorted(solution.saturation, key=lambda p: -p.b_peak):
        message = steel_flux_doubt(part, materials[part.material])
        if message:
            out.setdefault(f"steel:{part.material}", message)
    return out
