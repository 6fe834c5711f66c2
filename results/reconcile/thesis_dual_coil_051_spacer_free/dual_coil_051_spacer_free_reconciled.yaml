# written by mrvalve reconcile: the config with the named effects switched on
name: dual_coil_051_spacer_free
description: Thesis ch. 4 dual-coil MR valve, 0.51 mm gap, spacer conductivity unknown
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
    spacer: spacer_aluminium
    fluid: mrhccs4_b
materials:
  spacer_aluminium:
    like: aluminium
    conductivity: 35000000.0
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
response:
  model: transient
  steel_conductivity_MS_m: 29.999999993185785
reconciled:
  data:
  - examples/thesis/dual051_large_current.csv
  - examples/thesis/dual051_small_current.csv
  verdict: 'partly explained: missing: eddy_currents; the gap shrank from 4.78 σ to 1.92 σ; 1 systematic
    regions remain (see the notes)'
  gap_before_sigma: 4.776015497015506
  gap_after_sigma: 1.9163793640767308
  effects:
  - id: eddy_currents
    meaning: 'induced currents in the solid steel: a fast initial current rise and a lagging field'
    parameters:
      sigma_MS_m:
        value: 29.999999993185785
        ci95:
        - 10.06014027563487
        - 29.99999999999999
        unit: MS/m
    delta_bic: 18.640750357020018
  free_parameters:
    materials.spacer_aluminium.conductivity:
      value: 35000000.0
      ci95:
      - 35000000.0
      - 35000000.0
