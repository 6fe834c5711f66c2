"""Figures, one module per stage; matplotlib loads on first use (`figure.pyplot`)."""
