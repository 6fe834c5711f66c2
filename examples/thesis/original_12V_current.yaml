coil: coil
voltage_V: 13.94   # the charged battery: 2.213 A × 6.3 Ω (Table 3.3)
noise_A: 0.066     # 3 % of the steady current: the repeats with and without fluid differ by ~10 % in time
notes: thesis Tables 3.2 and 3.3
