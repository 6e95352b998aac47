# The paper's Table 2 (Lee, Shin, Wineman, axial mode): R(d, t) = d G1(t) + d^3 G3(t),
# G_i(t) = C_i1 + C_i2 exp(-t/tau_i2) + C_i3 exp(-t/tau_i3), d in mm, force in N (assumed:
# the paper does not state its force unit), t in s. Calibrated over d = 4..8 mm (Table 1).
bushing_node:
  ros__parameters:
    units:
      displacement: mm
      force: "N"   # quoted: rcl reads a bare N as the boolean false
      time: s
    model:
      basis: [d, d3]
      calibrated_range: 8.0
      d:
        g_inf: 1.6222
        g: [0.0586, 0.1860]
        tau: [33.9885, 2.8163]
      d3:
        g_inf: 2.0179
        g: [0.1994, 0.2814]
        tau: [38.3531, 1.4039]
