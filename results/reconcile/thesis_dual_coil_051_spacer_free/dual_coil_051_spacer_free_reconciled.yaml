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
    conductivity: 0.00014288127806594275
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
  steel_conductivity_MS_m: 29.999999999528153
reconciled:
  data:
  - examples/thesis/dual051_large_current.csv
  - examples/thesis/dual051_small_current.csv
  verdict: 'missing: eddy_currents; the gap shrank from 8.70 σ to 1.57 σ'
  gap_before_sigma: 8.703956704779696
  gap_after_sigma: 1.5749474012712228
  effects:
  - id: eddy_currents
    meaning: 'induced currents in the solid steel: a fast initial current rise and a lagging field'
    parameters:
      sigma_MS_m:
        value: 29.999999999528153
        ci95:
        - 16.671868269693455
        - 30.000000000000004
        unit: MS/m
    delta_bic: 25.520004424100044
  free_parameters:
    materials.spacer_aluminium.conductivity:
      value: 0.00014288127806594275
      ci95:
      - 0.0
      - 48511.516536322284
