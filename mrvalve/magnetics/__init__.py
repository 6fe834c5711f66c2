"""Field solutions of the valve: the built-in finite-difference (reluctance-network) solver, the FEMM
backend, the transient eddy-current solver, and the report of a solution. Imports only maths, geometry and
materials."""
