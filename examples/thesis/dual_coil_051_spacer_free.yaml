# The shipped dual_coil_051 valve with the conductivity of its aluminium spacer ring left free for
# reconciliation: the thesis does not say whether the spacer was a closed ring (a shorted turn around
# the small coil) or slotted. Everything else is configs/dual_coil_051.yaml.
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
  materials: {core: en3a, poles: en3a, housing: en3a, spacer: spacer_aluminium, fluid: mrhccs4_b}
materials:
  spacer_aluminium: {like: aluminium, conductivity: 3.5e+7}   # S/m, the library value: a closed ring
coils:
  - name: small
    turns: 200
    wire: {diameter_mm: 0.2, insulation: grade1}
    fill: 0.75
    supply: {voltage: 12}
  - name: large
    turns: 350
    wire: {diameter_mm: 0.4, insulation: grade1}
    fill: 0.75
    supply: {voltage: 12}
fluid:
  yield_stress: {model: carlson, phi: 0.32, saturate_at: 40000}
hydraulics: {model: bingham, c: yang}
reconcile:
  free:
    materials.spacer_aluminium.conductivity: [0, 4.0e+7]   # S/m: 0 (slotted) … 40 MS/m (a closed ring)
