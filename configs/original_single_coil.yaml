# The original single-coil (Grobler) valve of the thesis' chapter 3.
#
# Published and kept: gap 0.9 mm; 1035 turns; coil resistance 6.3 ohm
# (Table 3.3; reached with AWG 20 at the reconstructed mean turn radius);
# EN24 steel (implied by §3.3); aluminium spacer ("magnetic insulator");
# 50 mm of gap, as the dual-coil valve, whose flow area it shares.
# Reconstructed (the thesis gives no drawings): core radius, pole and spacer
# lengths, window and housing, chosen so Table 3.3's inductances are
# approached. The wire is not published either: 0.9 mm (the wire of the
# thesis' §3.3 material test) gives 6.3 ohm at a winding that fits the window.
# README.md compares the solution with Table 3.3.
name: original_single_coil
description: Thesis ch. 3 original single-coil MR valve, 0.9 mm gap (dimensions reconstructed)
geometry:
  template: annular_housing_coil
  core_radius: 15           # mm
  gap: 0.9                  # mm
  pole_length: 20           # mm
  spacer_length: 10         # mm
  window_height: 40         # mm, the window reaches behind the poles
  spacer_thickness: 3       # mm, also the poles' sleeve beside the window
  window_depth: 35          # mm
  housing_thickness: 8      # mm
  materials: {core: en24, poles: en24, housing: en24, spacer: aluminium, fluid: mrhccs4_b}
coils:
  - name: coil
    turns: 1035
    wire: {diameter_mm: 0.9, insulation: grade1}
    fill: 0.7
    # Table 3.3 ran on charged batteries: 2.213 A at "12 V" (13.94 V over 6.3 ohm)
    # and 1.095 A at "6 V"; --current coil=1.095 gives the second row.
    supply: {voltage: 13.94}

# -- evaluation (mrvalve evaluate): units L/s, bar, ms, kA/m ------------------------
fluid:
  # MRHCCS4-B with MRF-132DG's data as proxy; the thesis scaled its yield-stress
  # curve down to saturate at 40 kPa to match its fluid (§6.1)
  yield_stress: {model: carlson, phi: 0.32, saturate_at: 40000}
hydraulics:
  model: bingham            # Phillips' parallel-plate model, eq. 2.5
  c: yang                   # flow-dependent c (Yang et al. 2002)
  flow_lps: {min: 0, max: 0.5, steps: 26}
  blocking_flow_lps: 0.005
  response_flow_lps: 0.2
