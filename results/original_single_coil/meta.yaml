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
config_hash: 49188ab47f75efbf9e673e8b118d30959b8cd150322886b610a4237a8e96f45a
magnetics_hash: 569bb1024c903fc5e55a850c00191d6104b8483ef8bf922954205968bead5ec8
config_source: configs/original_single_coil.yaml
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
date: '2026-12-23T16:51:24+00:00'
discretisation_error:
  currents_A:
    coil: 2.2033763067639196
  flux_linkage:
    coil: -0.00015813222899466412
  gap.mean_H: 0.0005969320863434779
  gap.active_H[0]: 0.0007706019319422044
  gap.active_H[1]: 0.000582612895492926
