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
  steel_conductivity_MS_m: 13.98143516308929
materials:
  aluminium:
    like: aluminium
    conductivity: 77798128.88841417
reconciled:
  data:
  - examples/thesis/dual051_large_current.csv
  - examples/thesis/dual051_small_current.csv
  verdict: 'partly explained: missing: eddy_currents; the gap shrank from 4.78 σ to 2.15 σ; 1 systematic
    regions remain (see the notes)'
  gap_before_sigma: 4.776015497015506
  gap_after_sigma: 2.1526597665186014
  effects:
  - id: eddy_currents
    meaning: 'induced currents in the solid steel: a fast initial current rise and a lagging field'
    parameters:
      sigma_MS_m:
        value: 13.98143516308929
        ci95:
        - 6.910609587594046
        - 28.287016759071015
        unit: MS/m
    delta_bic: 19.973099061675292
