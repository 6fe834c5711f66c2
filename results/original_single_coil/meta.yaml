config:
  name: original_single_coil
  description: Thesis ch. 3 original single-coil MR valve, 0.9 mm gap (dimensions
    reconstructed)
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
config_hash: b42a17df6ad5c6cd7ee0f4f587ad119624b228a300186ab3a5f92501688fdeee
magnetics_hash: 140934a9645f830803929c124fdf3968f8c93201318f75f04053eab85ff7b416
config_source: configs/original_single_coil.yaml
backend: fd
solver_settings:
  grid:
    h_max: 0.001
    h_far: 0.008
    min_cells: 3
    growth: 1.4
  newton:
    tolerance: 1.0e-07
    step_tolerance: 1.0e-08
    stall_step_tolerance: 1.0e-06
    max_iterations: 60
mrvalve_version: 0.1.0
date: '2026-12-13T02:52:44+00:00'
