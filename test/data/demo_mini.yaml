# A small Table-1-like matrix for the demo test: 2 amplitudes x 3 rise times, short holds, 10 Hz.
name: demo_mini
sample_rate: 10 Hz
rest: 90 s
lead_in: 1 s
tests:
  - {id: d4mm_T2s, kind: ramp_hold, amplitude: 4 mm, rise_time: 2 s, hold_until: 65 s}
  - {id: d4mm_T1s, kind: ramp_hold, amplitude: 4 mm, rise_time: 1 s, hold_until: 65 s}
  - {id: d4mm_T0p5s, kind: ramp_hold, amplitude: 4 mm, rise_time: 0.5 s, hold_until: 65 s}
  - {id: d8mm_T2s, kind: ramp_hold, amplitude: 8 mm, rise_time: 2 s, hold_until: 65 s}
  - {id: d8mm_T1s, kind: ramp_hold, amplitude: 8 mm, rise_time: 1 s, hold_until: 65 s}
  - {id: d8mm_T0p5s, kind: ramp_hold, amplitude: 8 mm, rise_time: 0.5 s, hold_until: 65 s}
