# Built-in material library of mrvalve.
#
# Units: conductivity in S/m; bh pairs are [H in A/m, B in T]; viscosity in Pa*s,
# density in kg/m^3.  Every entry cites its source tag (docs/data_sources.md §0) and origin:
#   [FEMM]     cenit/FEMM bin/matlib.dat, points thinned (docs/data_sources.md §1b)
#   [Modelica] Modelica FluxTubes soft-magnetic fit, inverted (docs/data_sources.md §1c)
#   [MatWeb]   ASM/MatWeb handbook values (docs/data_sources.md §1a)
#   [Kubik23]  Kubik et al. 2023 via Forum29/MR-Fluid-Quantitative-Research (docs/data_sources.md §2a)
#   [MEM]      not checked against a source: verify before relying on it.
# Steel conductivities are the handbook values docs/data_sources.md §1a prefers over FEMM's generic
# 5.8 MS/m placeholder for 10xx steels.
# Numbers with exponents are written with a signed exponent (6.99e+6): YAML 1.1, as
# read by PyYAML, treats 6.99e6 as a string (mrvalve would still accept it).
#
# Keys per entry: kind (steel | fluid | nonmagnetic | air), conductivity, source, and
# one of bh / mu_r / carlson / like (see mrvalve.materials.library.material_from_spec).

materials:
  steel_1010:
    kind: steel
    conductivity: 6.99e+6
    source: "B-H: FEMM matlib.dat '1010 Steel' via docs/data_sources.md §1b [FEMM]. Conductivity: handbook rho = 1.43e-7 ohm*m [MatWeb] via docs/data_sources.md §1a, preferred over FEMM's 5.8 MS/m."
    bh:
      - [0, 0.000]
      - [79.58, 0.212]
      - [126.1, 0.332]
      - [199.9, 0.514]
      - [316.8, 0.768]
      - [502.1, 1.070]
      - [1002, 1.423]
      - [1588, 1.517]
      - [2516, 1.571]
      - [3988, 1.638]
      - [6321, 1.727]
      - [10020, 1.825]
      - [15880, 1.911]
      - [25160, 1.982]
      - [50210, 2.093]
      - [79580, 2.162]
      - [126100, 2.230]
      - [199900, 2.324]
      - [316800, 2.471]

  steel_1018:
    kind: steel
    conductivity: 6.29e+6
    source: "B-H: FEMM matlib.dat '1018 Steel' (complete curve) via docs/data_sources.md §1b [FEMM]. Conductivity: handbook rho = 1.59e-7 ohm*m, annealed, 0 C [MatWeb] via docs/data_sources.md §1a, preferred over FEMM's 5.8 MS/m."
    bh:
      - [0, 0.000]
      - [238.7, 0.250]
      - [795.8, 0.925]
      - [1592, 1.250]
      - [2387, 1.390]
      - [3979, 1.525]
      - [7958, 1.710]
      - [15920, 1.870]
      - [23870, 1.955]
      - [39790, 2.020]
      - [79580, 2.110]
      - [159200, 2.225]
      - [318300, 2.430]

  steel_1020:
    kind: steel
    conductivity: 6.3e+6
    source: "B-H: FEMM matlib.dat '1020 Steel' via docs/data_sources.md §1b [FEMM]. Conductivity: assumed equal to 1018 [MEM] per docs/data_sources.md §1a (FEMM gives its generic 5.8 MS/m)."
    bh:
      - [0, 0.000]
      - [79.58, 0.166]
      - [126.1, 0.262]
      - [199.9, 0.407]
      - [316.8, 0.619]
      - [502.1, 0.893]
      - [1002, 1.287]
      - [1588, 1.438]
      - [2516, 1.538]
      - [3988, 1.650]
      - [6321, 1.775]
      - [10020, 1.891]
      - [15880, 1.999]
      - [25160, 2.106]
      - [50210, 2.229]
      - [79580, 2.280]
      - [126100, 2.340]
      - [199900, 2.433]
      - [316800, 2.580]

  en3a:
    kind: steel
    conductivity: 6.29e+6
    source: "EN3A (080M15, C ~ 0.15 %): alias of steel_1018, the primary EN3A proxy in docs/data_sources.md §1a (FEMM '1018 Steel' [FEMM], conductivity [MatWeb]). Alternative proxy: steel_1020. EN3A is not free-cutting; for EN1A use en1a."
    like: steel_1018

  en24:
    kind: steel
    conductivity: 4.03e+6
    source: "EN24 (817M40 ~ AISI 4340), annealed: B-H of FEMM matlib.dat 'Carbon steel forgings, annealed' (Metals Handbook DC curve) via docs/data_sources.md §1b [FEMM]. Conductivity: rho = 2.48e-7 ohm*m at 20 C for 4340 [MatWeb] via docs/data_sources.md §1a. Hardened EN24T is worse: see steel_castings."
    bh:
      - [0, 0.000]
      - [260.6, 0.228]
      - [334.1, 0.329]
      - [553.6, 0.667]
      - [862.3, 0.981]
      - [1570, 1.279]
      - [2141, 1.409]
      - [4704, 1.628]
      - [7270, 1.727]
      - [11960, 1.832]
      - [16320, 1.894]
      - [22980, 1.955]
      - [40680, 2.025]
      - [59740, 2.065]
      - [79910, 2.099]
      - [115000, 2.146]
      - [325000, 2.413]

  steel_castings:
    kind: steel
    conductivity: 6.206e+6
    source: "FEMM matlib.dat 'Steel castings, as cast' via docs/data_sources.md §1b [FEMM], the pessimistic EN24T stand-in; conductivity is FEMM's 6.206 MS/m (no handbook value in docs/data_sources.md §1a)."
    bh:
      - [0, 0.000]
      - [225.4, 0.222]
      - [358.7, 0.454]
      - [520.1, 0.670]
      - [723.7, 0.861]
      - [1071, 1.075]
      - [1571, 1.241]
      - [2776, 1.423]
      - [6291, 1.656]
      - [12340, 1.814]
      - [26300, 1.964]
      - [39020, 2.021]
      - [51120, 2.052]
      - [134300, 2.192]
      - [223500, 2.310]
      - [321500, 2.436]

  pure_iron:
    kind: steel
    conductivity: 10.44e+6
    source: "FEMM matlib.dat 'Pure Iron' via docs/data_sources.md §1b [FEMM] (high-purity ideal); conductivity is FEMM's 10.44 MS/m (docs/data_sources.md §1a has no handbook value for pure iron)."
    bh:
      - [0, 0.000]
      - [13.9, 0.227]
      - [27.8, 0.454]
      - [42.4, 0.681]
      - [61.42, 0.908]
      - [82.38, 1.135]
      - [144.7, 1.362]
      - [897.8, 1.589]
      - [4582, 1.812]
      - [17740, 2.010]
      - [41340, 2.133]
      - [68320, 2.200]
      - [95690, 2.255]
      - [179000, 2.379]
      - [318300, 2.560]

  armco:
    kind: steel
    conductivity: 10.15e+6
    source: "ARMCO-type iron: FEMM matlib.dat 'Ingot iron, annealed' (Metals Handbook) via docs/data_sources.md §1b [FEMM]; conductivity is FEMM's 10.15 MS/m (docs/data_sources.md §1a quotes ARMCO ~ 9.5-10 MS/m [MEM])."
    bh:
      - [0, 0.000]
      - [49.52, 0.073]
      - [82.94, 0.391]
      - [133.1, 0.785]
      - [179.5, 1.013]
      - [445.5, 1.452]
      - [515.1, 1.480]
      - [2180, 1.636]
      - [4063, 1.708]
      - [9413, 1.846]
      - [12850, 1.905]
      - [24700, 2.027]
      - [75770, 2.191]
      - [147300, 2.295]
      - [321200, 2.514]

  en1a:
    kind: steel
    conductivity: 5.8e+6
    source: "EN1A (230M07, free-cutting, ~ AISI 1215): Modelica FluxTubes 'Steel_9SMnPb28' mu_r(B) fit inverted to points, docs/data_sources.md §1c [Modelica]; points above ~1.9 T are extrapolation. Conductivity: FEMM's generic low-carbon 5.8 MS/m [MEM], no handbook value in docs/data_sources.md §1a."
    bh:
      - [398, 0.2]
      - [795, 0.4]
      - [1192, 0.6]
      - [1990, 1.0]
      - [2430, 1.2]
      - [3119, 1.4]
      - [5032, 1.6]
      - [7383, 1.7]
      - [11840, 1.8]
      - [20130, 1.9]
      - [35070, 2.0]

  mrf_132dg:
    kind: fluid
    conductivity: 0.0
    source: "LORD MRF-132DG, phi = 0.32 [Kubik23] via docs/data_sources.md §2a. B(H): Carlson's empirical fit (thesis eq. 2.4), docs/data_sources.md §2b [MEM form]. Conductivity 0: insulated particles in an oil carrier [MEM]. carrier_constant C = 1.0 (hydrocarbon carrier) for Carlson's yield-stress fit, docs/data_sources.md §2b. Plastic viscosity 0.112 Pa*s at 40 C (LORD datasheet [MEM]; Kubik22 measured 0.114); density 3050 kg/m^3 = middle of 2.95-3.15 g/cm^3 [MEM], docs/data_sources.md §2a."
    carlson: {phi: 0.32}
    viscosity_pa_s: 0.112
    density_kg_m3: 3050
    carrier_constant: 1.0

  mrf_122eg:
    kind: fluid
    conductivity: 0.0
    source: "LORD MRF-122EG, phi = 0.22 [Kubik23] via docs/data_sources.md §2a. B(H): Carlson's empirical fit (thesis eq. 2.4), docs/data_sources.md §2b [MEM form]. Conductivity 0: insulated particles in an oil carrier [MEM]. carrier_constant C = 1.0 (hydrocarbon carrier) for Carlson's yield-stress fit, docs/data_sources.md §2b. Plastic viscosity 0.042 Pa*s at 40 C [MEM]; density 2380 kg/m^3 = middle of 2.28-2.48 g/cm^3 [MEM], docs/data_sources.md §2a."
    carlson: {phi: 0.22}
    viscosity_pa_s: 0.042
    density_kg_m3: 2380
    carrier_constant: 1.0

  mrf_140cg:
    kind: fluid
    conductivity: 0.0
    source: "LORD MRF-140CG, phi = 0.40 [Kubik23] via docs/data_sources.md §2a. B(H): Carlson's empirical fit (thesis eq. 2.4), docs/data_sources.md §2b [MEM form]. Conductivity 0: insulated particles in an oil carrier [MEM]. carrier_constant C = 1.0 (hydrocarbon carrier) for Carlson's yield-stress fit, docs/data_sources.md §2b. Plastic viscosity 0.280 Pa*s at 40 C [MEM]; density 3640 kg/m^3 = middle of 3.54-3.74 g/cm^3 [MEM], docs/data_sources.md §2a. The fit under-predicts this fluid's B and yield stress at low field by up to ~30 % (docs/data_sources.md §2c)."
    carlson: {phi: 0.4}
    viscosity_pa_s: 0.28
    density_kg_m3: 3640
    carrier_constant: 1.0

  mrhccs4_b:
    kind: fluid
    conductivity: 0.0
    source: "Liquids Research MRHCCS4-B (the thesis fluid, 80 wt % active): no public data, so MRF-132DG is used as proxy (docs/thesis_numbers.md §4): phi = 0.32, viscosity and density of mrf_132dg. B(H): Carlson's empirical fit (thesis eq. 2.4), docs/data_sources.md §2b [MEM form]. Conductivity 0: insulated particles in an oil carrier [MEM]. carrier_constant C = 1.0 (hydrocarbon carrier) for Carlson's yield-stress fit, docs/data_sources.md §2b. The thesis scaled its yield curve to saturate at 40 kPa."
    carlson: {phi: 0.32}
    viscosity_pa_s: 0.112
    density_kg_m3: 3050
    carrier_constant: 1.0

  aluminium:
    kind: nonmagnetic
    conductivity: 35.0e+6
    source: "Wrought aluminium, mu_r = 1. Conductivity 35 MS/m is a generic value for commercially pure (1xxx) aluminium [MEM]; 6xxx alloys are lower (6061-T6 ~ 25 MS/m [MEM]) - override conductivity for the actual alloy."
    mu_r: 1.0

  copper:
    kind: nonmagnetic
    conductivity: 58.0e+6
    source: "Annealed copper, mu_r = 1; conductivity 1/rho20 with rho20 = 1.7241e-8 ohm*m (IEC 60028, 100 % IACS), docs/data_sources.md §3 [MEM]."
    mu_r: 1.0

  stainless_304:
    kind: nonmagnetic
    conductivity: 1.39e+6
    source: "AISI 304 austenitic stainless steel as a non-magnetic spacer, mu_r = 1.0 (annealed; cold work can make it weakly magnetic) [MEM]; conductivity from rho ~ 7.2e-7 ohm*m [MEM]."
    mu_r: 1.0

  brass:
    kind: nonmagnetic
    conductivity: 15.0e+6
    source: "Brass (e.g. CuZn37/CuZn39Pb3), mu_r = 1; conductivity ~ 15 MS/m (~ 26 % IACS) [MEM]."
    mu_r: 1.0

  air:
    kind: air
    conductivity: 0.0
    source: "Air / vacuum: mu_r = 1, non-conducting (as FEMM 'Air')."
    mu_r: 1.0
