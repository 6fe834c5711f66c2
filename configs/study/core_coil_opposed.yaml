# Convergence-study valve: an MR-damper piston with two coil grooves wound in opposition, a steel
# housing outside the 0.8 mm gap; 100 turns at 5 A saturate the centre pole between the grooves.
# The probe runs over the whole gap including its ends (tests/magnetics/test_fe_convergence.py,
# benchmarks/bench_solve.py).
name: core_coil_opposed
geometry:
  template: annular_core_coil
  core_radius: 10       # mm
  gap: 0.8
  pole_length: 5
  groove_width: 6
  groove_depth: 3
  housing_thickness: 5
  stages: 2
coils:
  - {name: main, turns: 100, wire: {diameter_mm: 0.315}, current: 5.0}
