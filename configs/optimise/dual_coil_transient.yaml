# The new dual-coil valve of the thesis' chapter 4 (0.51 mm gap).
#
# Published and kept: gap 0.51 mm; small coil 200 turns of 0.2 mm wire; large
# coil 350 turns of 0.4 mm wire; EN3A steel; the same flow area as the
# original 0.9 mm valve (core radius 1.7647 x 15 + 0.539 = 27.01 mm, so
# gap x (2 r + gap) is equal) and the same flow-path length (50 mm of gap).
# Reconstructed (the thesis gives no drawings): every other dimension. They
# were chosen so the published field and time-constant figures are
# approached; README.md says how close they come.
name: dual_coil_thesis_transient
description: "The thesis design argument (§4.2) with eddy currents: the small coil's gap-field t95 from the eddy-current response"
geometry:
  template: annular_housing_coil
  core_radius: 27.01        # mm
  gap: 0.51                 # mm
  pole_length: 16           # mm, each of the two poles
  spacer_length: 18         # mm, aluminium spacer = coil window height
  spacer_thickness: 1.5     # mm
  window_depth: 6.5         # mm
  housing_thickness: 11     # mm, thick enough that only the core saturates (thesis §4.3)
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
response:                  # the eddy-current field lag, through the reduced model fitted per design
  model: transient         # (mrvalve/evaluation/eddy_reduced.py; the solver where it does not apply)
  reduced: true
  reduced_grid_mm: 3       # h_max of the fitting runs: field t95 within 3 % of the 1 mm solver's (README)
requirements:              # the thesis' design targets (§4.2)
  - {kind: response_t95, coil: small, signal: field, max_ms: 500}  # control coil: gap field 95 % within 0.5 s
  - {kind: gap_field, state: all, min_kApm: 220}       # both coils: blocking field
  - {kind: power, state: all, max_W: 40}
  - {kind: envelope, max_radius_mm: 50}

# -- the optimisation (mrvalve optimise --coils 1 | 2): the thesis' §4.2 question
tables:                      # a coarse current grid per design (re-spanned to each design's currents)
  currents:
    small: {min: -0.15, max: 0.6, steps: 4}
    large: {min: -0.3, max: 1.2, steps: 4}
optimise:
  variables:
    geometry.pole_length: {min: 16, max: 24}              # mm
    geometry.window_depth: {min: 5, max: 10}              # mm
    coils[{k}].turns: {min: 50, max: 400, integer: true}  # {k}: every coil k < N
    coils[{k}].wire.diameter_mm: {choices: [0.2, 0.25, 0.315, 0.4]}
  objectives: {score: max}
