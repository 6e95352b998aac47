# mullins: softening below the largest past |d|: up to 10 %, setting in over 2 mm below d_max.
# Base: the paper's Table 2 bushing (d in mm, force in N, t in s; see ../table2_axial.yaml).
# A 4 mm test repeated after an 8 mm one reads ~10 % lower; first loadings are unchanged.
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
      mullins: {softening: 0.1, width: 2.0}
