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
config_hash: b6568ff13a8e941e1ff3cd139a365500b20cc43c77386e3ddc06642d4f6236de
magnetics_hash: 3c4c1f2395b25c44916ca368877bb1617b8d278cfc56dc301c5f04ebb004d6f5
config_source: configs/dual_coil_120.yaml
backend: fe
solver_settings:
  backend: fe
  grid:
    h_max: 0.001
    h_far: 0.008
    min_cells: 3
    growth: 1.4
    max_cells: 400000
  mesh:
    h_max: 0.006
    h_far: 0.03
    across: 1.5
    h_corner: 0.0002
    grading: 0.7
    min_angle: 28.0
    max_elements: 400000
  newton:
    tolerance: 1.0e-07
    step_tolerance: 1.0e-08
    stall_step_tolerance: 1.0e-06
    max_iterations: 60
  tolerance: null
mrvalve_version: 0.1.0
date: '2026-12-23T16:51:22+00:00'
discretisation_error:
  currents_A:
    small: 0.5918831597290805
    large: 1.2322976376011383
  flux_linkage:
    small: -0.0003568623891156199
    large: -0.00035494711639156494
  gap.mean_H: -0.00033582009916942497
  gap.active_H[0]: -0.00018836947614768606
  gap.active_H[1]: -0.00011084650952810695
