# friction: a Dahl (rate-independent) element in parallel: sliding force 10 N, slip 0.2 mm.
# Base: the paper's Table 2 bushing (d in mm, force in N, t in s; see ../table2_axial.yaml).
# 10 N is ~6 % of the peak force at 4 mm (~170 N), <1 % at 8 mm; loops keep ~20 N width at slow rates.
bushing_node:
  ros__parameters:
    units:
      displacement: mm
      force: "N"
      time: s
    model:
      basis: [d, d3]
      calibrated_range: 8.0
      d: {g_inf: 1.6222, g: [0.0586, 0.1860], tau: [33.9885, 2.8163]}
      d3: {g_inf: 2.0179, g: [0.1994, 0.2814], tau: [38.3531, 1.4039]}
      friction: {force: 10.0, slip: 0.2}
