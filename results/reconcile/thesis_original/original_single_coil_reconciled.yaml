# written by mrvalve reconcile: the config with the named effects switched on
name: original_single_coil
description: Thesis ch. 3 original single-coil MR valve, 0.9 mm gap (dimensions reconstructed)
geometry:
  template: annular_housing_coil
  core_radius: 15
  gap: 0.9
  pole_length: 20
  spacer_length: 10
  window_height: 40
  spacer_thickness: 3
  window_depth: 35
  housing_thickness: 8
  materials:
    core: en24
    poles: en24
    housing: en24
    spacer: aluminium
    fluid: mrhccs4_b
coils:
- name: coil
  turns: 1035
  wire:
    diameter_mm: 0.9
    insulation: grade1
  fill: 0.7
  supply:
    voltage: 13.94
fluid:
  yield_stress:
    model: carlson
    phi: 0.32
    saturate_at: 40000
hydraulics:
  model: bingham
  c: yang
  flow_lps:
    min: 0
    max: 0.5
    steps: 26
  blocking_flow_lps: 0.005
  response_flow_lps: 0.2
reconciled:
  data:
  - examples/thesis/original_12V_current.csv
  - examples/thesis/original_6V_current.csv
  verdict: 'the model agrees with the data within the noise (gap 1.29 σ): no effect is missing'
  gap_before_sigma: 1.28960126102111
  gap_after_sigma: 1.28960126102111
  effects: []
