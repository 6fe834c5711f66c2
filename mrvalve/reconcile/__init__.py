"""Reconciliation with measured data: rig CSVs (measured, records), the forward model, the noise and the
residuals, the effect library, the fits and the model selection (fit, selection).

>>> from mrvalve.design import load_design
>>> from mrvalve.reconcile import describe, read_measurements
>>> valve = load_design("configs/original_single_coil.yaml")
>>> coils = [coil.name for coil in valve.geometry.coils]
>>> describe(read_measurements(["examples/thesis/original_12V_current.csv"], coils)[0])
'current step of coil coil at 13.94 V, 4 samples, 0–1 s'
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..base.exports import lazy_exports

_WHERE = {  # public name → the module of this package that defines it
    "run_reconcile": "fit", "fit_model": "fit", "Reconciliation": "fit", "reconcile_settings": "fit", "Settings": "fit",
    "read_measurements": "measured", "read_measurement": "measured",
    "write_measurement": "records", "describe": "records",
    "FlowCurve": "measured", "CurrentStep": "measured", "PressureStep": "measured", "FieldCurve": "measured",
    "DataError": "measured",
    "EFFECTS": "effects", "FAMILIES": "effects",
    "diagnose": "diagnosis",
    "summary": "report", "report_text": "report", "reconciled_config": "report",
    "synthesise": "synthetic", "campaign": "synthetic",
}
__all__ = [  # = the keys of _WHERE (tests/test_architecture.py checks)
    "campaign", "CurrentStep", "DataError", "diagnose", "EFFECTS", "FAMILIES", "FieldCurve", "fit_model", "FlowCurve",
    "PressureStep", "read_measurement", "read_measurements", "reconcile_settings", "reconciled_config",
    "Reconciliation", "report_text", "run_reconcile", "Settings", "summary", "synthesise", "write_measurement",
    "describe",
]
__getattr__, __dir__ = lazy_exports(__name__, _WHERE)

if TYPE_CHECKING:  # for type checkers and IDEs; at run time each name loads on first use
    from .diagnosis import diagnose
    from .effects import EFFECTS, FAMILIES
    from .fit import Reconciliation, Settings, fit_model, reconcile_settings, run_reconcile
    from .measured import (
        CurrentStep,
        DataError,
        FieldCurve,
        FlowCurve,
        PressureStep,
        read_measurement,
        read_measurements,
    )
    from .records import describe, write_measurement
    from .report import reconciled_config, report_text, summary
    from .synthetic import campaign, synthesise
