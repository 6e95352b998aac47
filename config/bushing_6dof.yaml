# EXAMPLE, not measured data: one cylindrical rubber bushing (a subframe mount) as six joints,
# three translations (mm, N) and three rotations (rad, N.m), each with its own model (issue 15).
# The bushing axis is x: axial tx and torsion rx are soft, radial ty/tz stiff, conical ry/rz
# stiff and hardening. Cross-coupling between directions is not modelled (each joint has its
# own memory), as in the uncoupled Adams BUSHING element.
bushing_node:
  ros__parameters:
    joints: [tx, ty, tz, rx, ry, rz]
    joint_params:
      tx:    # axial
        units: {displacement: mm, force: "N", time: s}
        model:
          basis: [d, d3]
          calibrated_range: 8.0
          d: {g_inf: 600.0, g: [120.0, 80.0], tau: [0.05, 20.0]}
          d3: {g_inf: 3.0, g: [0.5], tau: [2.0]}
      ty:
        units: {displacement: mm, force: "N", time: s}
        model:
          basis: [d, d3]
          calibrated_range: 5.0
          d: {g_inf: 2500.0, g: [400.0, 300.0], tau: [0.03, 5.0]}
          d3: {g_inf: 40.0, g: [8.0], tau: [1.0]}
      tz:
        units: {displacement: mm, force: "N", time: s}
        model:
          basis: [d, d3]
          calibrated_range: 5.0
          d: {g_inf: 2500.0, g: [400.0, 300.0], tau: [0.03, 5.0]}
          d3: {g_inf: 40.0, g: [8.0], tau: [1.0]}
      rx:    # torsion about the axis: linear, slow relaxation
        units: {displacement: rad, force: "N.m", time: s}
        model:
          basis: [d]
          calibrated_range: 0.2
          d: {g_inf: 570.0, g: [90.0, 60.0], tau: [0.2, 30.0]}
      ry:
        units: {displacement: rad, force: "N.m", time: s}
        model:
          basis: [d, d3]
          calibrated_range: 0.05
          d: {g_inf: 5700.0, g: [900.0, 600.0], tau: [0.05, 10.0]}
          d3: {g_inf: 700000.0, g: [100000.0], tau: [1.5]}
      rz:
        units: {displacement: rad, force: "N.m", time: s}
        model:
          basis: [d, d3]
          calibrated_range: 0.05
          d: {g_inf: 5700.0, g: [900.0, 600.0], tau: [0.05, 10.0]}
          d3: {g_inf: 700000.0, g: [100000.0], tau: [1.5]}
