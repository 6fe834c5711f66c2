"""Reconciliation with measured data: rig CSVs, the forward model, residuals, the effect library and the fits."""
