# The paper's Table 1: ramp-hold tests, d = 4..8 mm x T* = 8, 6, 4, 2, 1, 0.5 s, each held
# to t = 120 s after the start of its ramp (Eq. 12). The rest between tests (300 s at zero) is
# long against the slowest relaxation time (tau ~ 38 s: exp(-300/38) < 4e-4), so every test
# starts from a specimen whose memory has faded. Rise times fall on samples at 100 Hz.
name: paper_table1
sample_rate: 100 Hz
rest: 300 s
lead_in: 1 s
tests:
  - {id: d4mm_T8s, kind: ramp_hold, amplitude: 4 mm, rise_time: 8 s, hold_until: 120 s}
  - {id: d4mm_T6s, kind: ramp_hold, amplitude: 4 mm, rise_time: 6 s, hold_until: 120 s}
  - {id: d4mm_T4s, kind: ramp_hold, amplitude: 4 mm, rise_time: 4 s, hold_until: 120 s}
  - {id: d4mm_T2s, kind: ramp_hold, amplitude: 4 mm, rise_time: 2 s, hold_until: 120 s}
  - {id: d4mm_T1s, kind: ramp_hold, amplitude: 4 mm, rise_time: 1 s, hold_until: 120 s}
  - {id: d4mm_T0p5s, kind: ramp_hold, amplitude: 4 mm, rise_time: 0.5 s, hold_until: 120 s}
  - {id: d5mm_T8s, kind: ramp_hold, amplitude: 5 mm, rise_time: 8 s, hold_until: 120 s}
  - {id: d5mm_T6s, kind: ramp_hold, amplitude: 5 mm, rise_time: 6 s, hold_until: 120 s}
  - {id: d5mm_T4s, kind: ramp_hold, amplitude: 5 mm, rise_time: 4 s, hold_until: 120 s}
  - {id: d5mm_T2s, kind: ramp_hold, amplitude: 5 mm, rise_time: 2 s, hold_until: 120 s}
  - {id: d5mm_T1s, kind: ramp_hold, amplitude: 5 mm, rise_time: 1 s, hold_until: 120 s}
  - {id: d5mm_T0p5s, kind: ramp_hold, amplitude: 5 mm, rise_time: 0.5 s, hold_until: 120 s}
  - {id: d6mm_T8s, kind: ramp_hold, amplitude: 6 mm, rise_time: 8 s, hold_until: 120 s}
  - {id: d6mm_T6s, kind: ramp_hold, amplitude: 6 mm, rise_time: 6 s, hold_until: 120 s}
  - {id: d6mm_T4s, kind: ramp_hold, amplitude: 6 mm, rise_time: 4 s, hold_until: 120 s}
  - {id: d6mm_T2s, kind: ramp_hold, amplitude: 6 mm, rise_time: 2 s, hold_until: 120 s}
  - {id: d6mm_T1s, kind: ramp_hold, amplitude: 6 mm, rise_time: 1 s, hold_until: 120 s}
  - {id: d6mm_T0p5s, kind: ramp_hold, amplitude: 6 mm, rise_time: 0.5 s, hold_until: 120 s}
  - {id: d7mm_T8s, kind: ramp_hold, amplitude: 7 mm, rise_time: 8 s, hold_until: 120 s}
  - {id: d7mm_T6s, kind: ramp_hold, amplitude: 7 mm, rise_time: 6 s, hold_until: 120 s}
  - {id: d7mm_T4s, kind: ramp_hold, amplitude: 7 mm, rise_time: 4 s, hold_until: 120 s}
  - {id: d7mm_T2s, kind: ramp_hold, amplitude: 7 mm, rise_time: 2 s, hold_until: 120 s}
  - {id: d7mm_T1s, kind: ramp_hold, amplitude: 7 mm, rise_time: 1 s, hold_until: 120 s}
  - {id: d7mm_T0p5s, kind: ramp_hold, amplitude: 7 mm, rise_time: 0.5 s, hold_until: 120 s}
  - {id: d8mm_T8s, kind: ramp_hold, amplitude: 8 mm, rise_time: 8 s, hold_until: 120 s}
  - {id: d8mm_T6s, kind: ramp_hold, amplitude: 8 mm, rise_time: 6 s, hold_until: 120 s}
  - {id: d8mm_T4s, kind: ramp_hold, amplitude: 8 mm, rise_time: 4 s, hold_until: 120 s}
  - {id: d8mm_T2s, kind: ramp_hold, amplitude: 8 mm, rise_time: 2 s, hold_until: 120 s}
  - {id: d8mm_T1s, kind: ramp_hold, amplitude: 8 mm, rise_time: 1 s, hold_until: 120 s}
  - {id: d8mm_T0p5s, kind: ramp_hold, amplitude: 8 mm, rise_time: 0.5 s, hold_until: 120 s}
