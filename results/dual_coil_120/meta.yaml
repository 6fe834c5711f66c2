config:
  name: dual_coil_120
  description: "Thesis \xA75.7 modified dual-coil valve, core turned down to a 1.2\
    \ mm gap (dimensions reconstructed)"
  geometry:
    template: annular_housing_coil
    core_radius: 26.31
    gap: 1.21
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
config_hash: c541d67124dc383a0b134e416d279d0e7719c1b4e3a74622bcc735fbbd337106
magnetics_hash: 3aa26915016b9467de1779ac7976a73746854bfb92a32db70c436216a2a2fe5b
config_source: configs/dual_coil_120.yaml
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
date: '2026-12-13T02:53:27+00:00'
