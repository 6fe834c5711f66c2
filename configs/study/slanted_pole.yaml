# Convergence-study valve: a pot core whose two poles meet the 0.8 mm gap over 30° slants, closed by a
# steel housing; one coil of 150 turns at 2.5 A (tests/magnetics/test_fe_convergence.py,
# benchmarks/bench_solve.py).
name: slanted_pole
geometry:
  background: air
  box: [80, -80, 80]    # mm: r_max, z_min, z_max
  regions:
    - {name: core, material: en3a, rect: [0, 12, -15, 15]}
    - {name: gap, material: mrhccs4_b, rect: [12, 12.8, -10, 10]}
    - name: pole
      material: en3a
      polygon: [[12.8, 4], [20, 4], [20, 15], [12, 15], [12, 10], [12.8, 8.6144]]     # 0.8·√3 below z = 10
    - name: pole_low
      material: en3a
      polygon: [[12.8, -4], [12.8, -8.6144], [12, -10], [12, -15], [20, -15], [20, -4]]
    - {name: housing, material: en3a, rect: [20, 24, -15, 15]}
    - {name: coil, material: copper, rect: [13.5, 20, -3.5, 3.5]}
coils:
  - {name: coil, region: coil, turns: 150, wire: {diameter_mm: 0.4}, current: 2.5}
probes:
  - {name: gap, r: 12.4, z: [-10, 10]}
