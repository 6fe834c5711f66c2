"""The strut's coil settings: the 14 of the thesis' Table 6.1 by name, or explicit currents.

Each setting gives the four coils' currents: (damping, blocking) of the valve on the large
accumulator's path and of the valve on the small accumulator's path. In Table 6.1 "100 %" is a
coil's operating current, its supply's steady current V/(R + R_s) (`design.with_currents`).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..base.errors import ConfigError
from ..design.model import Design, with_currents
from .spec import StrutSpec

# name → fractions of (large damping, large blocking, small damping, small blocking); thesis Table 6.1
TABLE_6_1: dict[str, tuple[float, float, float, float]] = {
    "soft_0": (0.0, 0.0, 0.0, 0.0),
    "soft_30": (0.3, 0.0, 0.3, 0.0),
    "soft_70": (0.7, 0.0, 0.7, 0.0),
    "soft_100": (1.0, 0.0, 1.0, 0.0),
    "medium_0": (0.0, 0.0, 1.0, 1.0),
    "medium_30": (0.3, 0.0, 1.0, 1.0),
    "medium_70": (0.7, 0.0, 1.0, 1.0),
    "medium_100": (1.0, 0.0, 1.0, 1.0),
    "hard_0": (1.0, 1.0, 0.0, 0.0),
    "hard_30": (1.0, 1.0, 0.3, 0.0),
    "hard_70": (1.0, 1.0, 0.7, 0.0),
    "hard_100": (1.0, 1.0, 1.0, 0.0),
    "large_coils": (0.0, 1.0, 0.0, 1.0),
    "lock": (1.0, 1.0, 1.0, 1.0),
}
SETTING_NAMES: tuple[str, ...] = tuple(TABLE_6_1)


@dataclass(frozen=True)
class Setting:
    """A coil setting: (damping, blocking) currents in A of the large path's and the small path's valve."""

    name: str
    large: tuple[float, float]
    small: tuple[float, float]

    @property
    def paths(self) -> tuple[tuple[float, float], tuple[float, float]]:
        return (self.large, self.small)

    @property
    def blocking_levels(self) -> tuple[float, ...]:
        """A: the blocking-coil currents this setting uses (the valve map's levels)."""
        return tuple(sorted({self.large[1], self.small[1]}))


def operating_currents(design: Design, strut: StrutSpec) -> tuple[float, float]:
    """A: (damping, blocking) coils' operating currents, V/(R + R_s) of their supplies."""
    names = [c.name for c in design.geometry.coils]
    on = with_currents(design, {})
    return on[names.index(strut.damping_coil)], on[names.index(strut.blocking_coil)]


def named_setting(design: Design, strut: StrutSpec, name: str, option: str = "--setting") -> Setting:
    """A setting of Table 6.1 by name; an unknown name raises ConfigError at `option`, listing the names."""
    if name not in TABLE_6_1:
        raise ConfigError(option, f"no setting named {name!r} (settings: {', '.join(SETTING_NAMES)})")
    ld, lb, sd, sb = TABLE_6_1[name]
    i_d, i_b = operating_currents(design, strut)
    return Setting(name, (ld * i_d, lb * i_b), (sd * i_d, sb * i_b))


def explicit_setting(design: Design, strut: StrutSpec, large_damping: float, large_blocking: float,
                     small_damping: float, small_blocking: float, name: str = "explicit") -> Setting:
    """A setting of explicit currents (A) for the four coils; each must lie in 0 … the coil's operating current."""
    i_d, i_b = operating_currents(design, strut)
    for key, value, top in (("large_damping", large_damping, i_d), ("large_blocking", large_blocking, i_b),
                            ("small_damping", small_damping, i_d), ("small_blocking", small_blocking, i_b)):
        if not 0.0 <= value <= top * (1 + 1e-9):
            raise ConfigError(key, f"{value:g} A lies outside 0 … {top:.4g} A (the coil's supply current)")
    return Setting(name, (float(large_damping), float(large_blocking)), (float(small_damping), float(small_blocking)))
