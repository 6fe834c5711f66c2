# The original single-coil (Grobler) valve of the thesis' chapter 3.
#
# Published and kept: gap 0.9 mm; 1035 turns; coil resistance 6.3 ohm
# (Table 3.3; reached with AWG 20 at the reconstructed mean turn radius);
# EN24 steel (implied by §3.3); aluminium spacer ("magnetic insulator");
# 50 mm of gap, as the dual-coil valve, whose flow area it shares.
# Reconstructed (the thesis gives no drawings): core radius, pole and spacer
# lengths, window and housing. The wire gauge is not published either: AWG 20
# is the size that gives 6.3 ohm with a window that fits behind the spacer.
# README.md compares the solution with Table 3.3.
name: original_single_coil
description: Thesis ch. 3 original single-coil MR valve, 0.9 mm gap (dimensions reconstructed)
geometry:
  template: annular_housing_coil
  core_radius: 12           # mm
  gap: 0.9                  # mm
  pole_length: 9            # mm
  spacer_length: 32         # mm
  spacer_thickness: 1.5     # mm
  window_depth: 29.5        # mm
  housing_thickness: 8      # mm
  materials: {core: en24, poles: en24, housing: en24, spacer: aluminium, fluid: mrhccs4_b}
coils:
  - name: coil
    turns: 1035
    wire: {awg: 20, insulation: grade1}
    fill: 0.8
    # Table 3.3 ran on charged batteries: 2.213 A at "12 V" (13.94 V over 6.3 ohm)
    # and 1.095 A at "6 V"; --current coil=1.095 gives the second row.
    supply: {voltage: 13.94}
