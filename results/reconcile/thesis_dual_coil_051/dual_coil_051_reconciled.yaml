# written by mrvalve reconcile: the config with the named effects switched on
name: dual_coil_051
description: Thesis ch. 4 dual-coil MR valve, 0.51 mm gap (dimensions reconstructed)
geometry:
  template: annular_housing_coil
  core_radius: 27.01
  gap: 0.51
  pole_length: 16
  spacer_length: 18
  spacer_thickness: 1.5
  window_depth: 6.5
  housing_thickness: 11
  coil_stack: radial
  materials:
    core: en3a
    poles: en3a
    housing: en3a
    spacer: aluminium
    fluid: mrhccs4_b
coils:
- name: small
  turns: 200
  wire:
    diameter_mm: 0.2
    insulation: grade1
  fill: 0.75
  supply:
    voltage: 12
- name: large
  turns: 350
  wire:
    diameter_mm: 0.4
    insulation: grade1
  fill: 0.75
  supply:
    voltage: 12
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
requirements:
- kind: response_t95
  coil: small
  max_ms: 30
- kind: gap_field
  state: all
  min_kApm: 220
- kind: power
  state: all
  max_W: 40
- kind: envelope
  max_radius_mm: 50
response:
  model: transient
  steel_conductivity_MS_m: 27.36585754874545
reconciled:
  data:
  - examples/thesis/dual051_large_current.csv
  - examples/thesis/dual051_small_current.csv
  verdict: 'missing: eddy_currents; the gap shrank from 8.70 σ to 2.40 σ; 1 systematic regions remain'
  gap_before_sigma: 8.703956704779696
  gap_after_sigma: 2.396883783407993
  effects:
  - id: eddy_currents
    meaning: 'induced currents in the solid steel: a fast initial current rise and a lagging field'
    parameters:
      sigma_MS_m:
        value: 27.36585754874545
        ci95:
        - 7.275456937974737
        - 30.000000000000004
        unit: MS/m
    delta_bic: 24.702435821413196
