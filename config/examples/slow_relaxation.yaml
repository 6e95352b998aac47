# slow_relaxation: an extra Prony mode (tau = 600 s) beyond the 120 s fitted window.
# Base: the paper's Table 2 bushing (d in mm, force in N, t in s; see ../table2_axial.yaml).
# The force keeps falling late in long holds: ~5 % of the force at 8 mm relaxes over ten minutes.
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
      d3: {g_inf: 2.0179, g: [0.1994, 0.2814, 0.12], tau: [38.3531, 1.4039, 600.0]}
