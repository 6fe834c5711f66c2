config:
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
config_hash: ab1a9d4a0316b88fc42451f147670b0bf0422c1e0d5558a45427820aa4c06de4
magnetics_hash: a959bd831fa3502fd01e3dfa4af7b281f85c16c1669bf13bba1aab37d9a465a4
config_source: configs/dual_coil_051.yaml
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
date: '2026-12-13T02:53:21+00:00'
