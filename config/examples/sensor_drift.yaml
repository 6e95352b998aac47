# sensor_drift: load-cell offset 2 N plus a drift of 0.005 N/s (instrument, not material).
# Base: the paper's Table 2 bushing (d in mm, force in N, t in s; see ../table2_axial.yaml).
# Over a ~2000 s campaign the reading at rest climbs from 2 N to ~12 N; the specimen is unchanged.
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
      sensor_drift: {offset: 2.0, rate: 0.005}
