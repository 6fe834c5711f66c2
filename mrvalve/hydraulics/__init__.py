"""Fluid mechanics of the valve: MR-fluid rheology, the annular-gap pressure drop, and the pressure build-up lags."""
