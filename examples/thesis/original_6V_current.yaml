coil: coil
voltage_V: 6.90    # 1.095 A × 6.3 Ω (Table 3.3)
noise_A: 0.033     # 3 % of the steady current
notes: thesis Tables 3.2 and 3.3
