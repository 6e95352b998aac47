# fast_relaxation: an extra Prony mode (tau = 0.15 s) below the shortest rise time (0.5 s).
# Base: the paper's Table 2 bushing (d in mm, force in N, t in s; see ../table2_axial.yaml).
# Adds ~26 N (2 % of the ~1.3 kN peak) at 8 mm right after a fast ramp, gone within a second.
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
      d3: {g_inf: 2.0179, g: [0.1994, 0.2814, 0.05], tau: [38.3531, 1.4039, 0.15]}
