# slack: a specimen that buckles at 50 N of compression instead of carrying more (a bonded
# strip or a film held at its ends). Base: the paper's Table 2 bushing (d in mm, force in N,
# t in s; see ../table2_axial.yaml). Unloaded faster than it recovers, the force stays at
# -50 N while the grips move back; in tension the model is Table 2's exactly.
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
      slack: {buckling_force: 50.0}
