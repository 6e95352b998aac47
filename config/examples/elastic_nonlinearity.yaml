# elastic_nonlinearity: a smooth hardening law f = d_ref sinh(d/d_ref) (d_ref = 4 mm) added.
# Base: the paper's Table 2 bushing (d in mm, force in N, t in s; see ../table2_axial.yaml).
# Adds ~14 N at 4 mm (8 %) and ~43 N at 8 mm, and grows fast beyond the calibrated range.
bushing_node:
  ros__parameters:
    units:
      displacement: mm
      force: "N"
      time: s
    model:
      basis: [d, d3, sinh]
      calibrated_range: 8.0
      d: {g_inf: 1.6222, g: [0.0586, 0.1860], tau: [33.9885, 2.8163]}
      d3: {g_inf: 2.0179, g: [0.1994, 0.2814], tau: [38.3531, 1.4039]}
      sinh: {d_ref: 4.0, g_inf: 3.0}
