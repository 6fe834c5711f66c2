"""Many designs: one design point as a unit of work, parallel maps, sweeps and the optimiser."""
