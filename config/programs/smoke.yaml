# A tiny campaign for tests and quick looks: three short tests, low rate.
name: smoke
sample_rate: 20 Hz
rest: 5 s
lead_in: 1 s
tests:
  - {id: ramp_4mm, kind: ramp_hold, amplitude: 4 mm, rise_time: 1 s, hold: 4 s}
  - {id: tri_neg, kind: triangle, amplitude: -3 mm, rate: 3 mm/s, cycles: 2}
  - {id: sine_pre, kind: sine, amplitude: 1 mm, frequency: 0.5 Hz, cycles: 2, offset: 2 mm,
     preload_rise_time: 1 s, preload_hold: 2 s}
