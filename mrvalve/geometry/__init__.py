"""The valve geometry: regions, coils, probes (model.py) and the parametric templates (templates.py)."""
