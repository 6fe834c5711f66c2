coil: small
voltage_V: 12
noise_A: 0.018     # 3 % of the steady current
notes: thesis §5.8.1 (L872-880) and ch. 8 (L1437, "within 31ms")
