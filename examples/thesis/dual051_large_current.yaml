coil: large
voltage_V: 12
noise_A: 0.037     # 3 % of the steady current
notes: thesis §5.8.1 (L872-880)
