# Convergence-study valve: the thesis' dual-coil valve (dual_coil_051.yaml) with 45° chamfers of 0.4 mm
# on the four pole corners at the gap (tests/magnetics/test_fe_convergence.py, benchmarks/bench_solve.py).
# The new dual-coil valve of the thesis' chapter 4 (0.51 mm gap).
#
# Published and kept: gap 0.51 mm; small coil 200 turns of 0.2 mm wire; large
# coil 350 turns of 0.4 mm wire; EN3A steel; the same flow area as the
# original 0.9 mm valve (core radius 1.7647 x 15 + 0.539 = 27.01 mm, so
# gap x (2 r + gap) is equal) and the same flow-path length (50 mm of gap).
# Reconstructed (the thesis gives no drawings): every other dimension. They
# were chosen so the published field and time-constant figures are
# approached; README.md says how close they come.
name: chamfered_pole
description: Thesis ch. 4 dual-coil valve (0.51 mm gap) with rounded or cut pole corners, for the convergence study
geometry:
  template: annular_housing_coil
  core_radius: 27.01        # mm
  gap: 0.51                 # mm
  pole_length: 16           # mm, each of the two poles
  spacer_length: 18         # mm, aluminium spacer = coil window height
  spacer_thickness: 1.5     # mm
  window_depth: 6.5         # mm
  housing_thickness: 11     # mm, thick enough that only the core saturates (thesis §4.3)
  pole_chamfer: 0.4            # mm
  coil_stack: radial        # first coil innermost
  materials: {core: en3a, poles: en3a, housing: en3a, spacer: aluminium, fluid: mrhccs4_b}
coils:
  - name: small             # fast "control" coil
    turns: 200
    wire: {diameter_mm: 0.2, insulation: grade1}
    fill: 0.75
    supply: {voltage: 12}
  - name: large             # slow "blocking" coil
    turns: 350
    wire: {diameter_mm: 0.4, insulation: grade1}
    fill: 0.75
    supply: {voltage: 12}

# -- evaluation (mrvalve evaluate): units L/s, bar, ms, kA/m ------------------------
fluid:
  # MRHCCS4-B with MRF-132DG's data as proxy; the thesis scaled its yield-stress
  # curve down to saturate at 40 kPa to match its fluid (§6.1)
  yield_stress: {model: carlson, phi: 0.32, saturate_at: 40000}
hydraulics:
  model: bingham            # Phillips' parallel-plate model, eq. 2.5
  c: yang                   # flow-dependent c (Yang et al. 2002)
  flow_lps: {min: 0, max: 0.5, steps: 26}
  blocking_flow_lps: 0.005
  response_flow_lps: 0.2
requirements:              # the thesis' design targets (§4.2)
  - {kind: response_t95, coil: small, max_ms: 30}      # control coil: 95 % within 30 ms
  - {kind: gap_field, state: all, min_kApm: 220}       # both coils: blocking field
  - {kind: power, state: all, max_W: 40}
  - {kind: envelope, max_radius_mm: 50}
