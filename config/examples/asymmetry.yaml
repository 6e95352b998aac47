# asymmetry: an even term f = d^2 (force not odd in d: tension stiffer than compression).
# Base: the paper's Table 2 bushing (d in mm, force in N, t in s; see ../table2_axial.yaml).
# |F| differs by ~2 x 8 N at 4 mm (10 %) and ~2 x 35 N at 8 mm between +d and -d.
bushing_node:
  ros__parameters:
    units:
      displacement: mm
      force: "N"
      time: s
    model:
      basis: [d, d3, d2]
      calibrated_range: 8.0
      d: {g_inf: 1.6222, g: [0.0586, 0.1860], tau: [33.9885, 2.8163]}
      d3: {g_inf: 2.0179, g: [0.1994, 0.2814], tau: [38.3531, 1.4039]}
      d2: {g_inf: 0.5, g: [0.05], tau: [2.0]}
