# EXAMPLE, not measured data: the 8 rubber bushings of a double-wishbone front axle, for one
# bushing_node serving every joint (issue 15). Stiffnesses are plausible passenger-car orders of
# magnitude (a front lower-arm bushing ~3 kN/mm radially, a hydro-like rear one ~0.8 kN/mm, a
# strut top mount ~0.3 kN/mm), relaxation times taken from the paper's Table 2 family plus a fast
# mode for the dynamic stiffening. Left and right are mirror images with the same parameters (written out: rcl's
# parameter parser takes no YAML aliases).
# Each joint is one direction of its bushing (the dominant radial or axial one), d in mm, F in N.
#   ros2 run bushing_ros bushing_node --ros-args --params-file config/vehicle_8.yaml
bushing_node:
  ros__parameters:
    joints: [lca_front_left, lca_rear_left, uca_left, strut_top_left,
             lca_front_right, lca_rear_right, uca_right, strut_top_right]
    joint_params:
      # lower control arm, front bushing (radial): stiff, hardening, three linear modes
      lca_front_left:
        units: {displacement: mm, force: "N", time: s}
        model:
          basis: [d, d3]
          calibrated_range: 4.0
          d: {g_inf: 3000.0, g: [450.0, 300.0, 600.0], tau: [0.02, 2.8, 34.0]}
          d3: {g_inf: 60.0, g: [6.0, 8.0], tau: [1.4, 38.0]}
      # lower control arm, rear bushing (radial, voided): soft, stiffer in one direction
      lca_rear_left:
        units: {displacement: mm, force: "N", time: s}
        model:
          basis: [d, d_abs_d]
          calibrated_range: 6.0
          d: {g_inf: 800.0, g: [250.0, 150.0], tau: [0.05, 3.0]}
          d_abs_d: {g_inf: 40.0, g: [10.0], tau: [20.0]}
      # upper control arm bushing (radial): linear viscoelastic
      uca_left:
        units: {displacement: mm, force: "N", time: s}
        model:
          basis: [d]
          calibrated_range: 3.0
          d: {g_inf: 2000.0, g: [400.0, 200.0], tau: [0.1, 10.0]}
      # strut (damper) top mount (axial): soft, long stroke, hardening
      strut_top_left:
        units: {displacement: mm, force: "N", time: s}
        model:
          basis: [d, d3]
          calibrated_range: 8.0
          d: {g_inf: 300.0, g: [60.0, 40.0], tau: [0.5, 30.0]}
          d3: {g_inf: 2.0, g: [0.3], tau: [5.0]}
      lca_front_right:
        units: {displacement: mm, force: "N", time: s}
        model:
          basis: [d, d3]
          calibrated_range: 4.0
          d: {g_inf: 3000.0, g: [450.0, 300.0, 600.0], tau: [0.02, 2.8, 34.0]}
          d3: {g_inf: 60.0, g: [6.0, 8.0], tau: [1.4, 38.0]}
      lca_rear_right:
        units: {displacement: mm, force: "N", time: s}
        model:
          basis: [d, d_abs_d]
          calibrated_range: 6.0
          d: {g_inf: 800.0, g: [250.0, 150.0], tau: [0.05, 3.0]}
          d_abs_d: {g_inf: 40.0, g: [10.0], tau: [20.0]}
      uca_right:
        units: {displacement: mm, force: "N", time: s}
        model:
          basis: [d]
          calibrated_range: 3.0
          d: {g_inf: 2000.0, g: [400.0, 200.0], tau: [0.1, 10.0]}
      strut_top_right:
        units: {displacement: mm, force: "N", time: s}
        model:
          basis: [d, d3]
          calibrated_range: 8.0
          d: {g_inf: 300.0, g: [60.0, 40.0], tau: [0.5, 30.0]}
          d3: {g_inf: 2.0, g: [0.3], tau: [5.0]}
