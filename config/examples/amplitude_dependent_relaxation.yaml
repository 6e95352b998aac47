# amplitude_dependent_relaxation: Schapery shift factor log10 a(d) = -c (d/d_ref)^2.
# Base: the paper's Table 2 bushing (d in mm, force in N, t in s; see ../table2_axial.yaml).
# c = 0.5 at d_ref = 8 mm: relaxation ~3x faster at 8 mm than at small d, ~1.3x at 4 mm.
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
      amplitude_dependent_relaxation: {c: 0.5, d_ref: 8.0}
