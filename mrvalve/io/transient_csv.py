"""The time series of a transient run as CSV (SI units in the column names)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..magnetics.transient import TransientResult


def write_csv(result: TransientResult, path: str | Path) -> Path:
    """One row per sample: t, each coil's current, flux linkage and emf, gap |H|, field ΔP, powers (SI)."""
    path = Path(path)
    names = result.coil_names
    header = (["t_s"] + [f"i_{n}_A" for n in names] + [f"lambda_{n}_Wb" for n in names]
              + [f"emf_{n}_V" for n in names]
              + ["gap_H_active_Apm", "gap_H_mean_Apm", "field_dp_Pa", "eddy_power_W", "stored_energy_J"])
    columns = [result.t[:, None], result.currents, result.flux_linkage, result.emf,
               np.column_stack([result.gap_h_active, result.gap_h_mean, result.field_dp, result.eddy_power,
                                result.stored_energy])]
    table = np.hstack(columns)
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        writer.writerows([[f"{x:.10g}" for x in row] for row in table])
    return path
