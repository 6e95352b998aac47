name: small
sample_rate: 5 Hz
lead_in: 5 s
tests:
  - {id: rh_d4, kind: ramp_hold, amplitude: 4 mm, rise_time: 1 s, hold: 60 s, return_time: 1 s, rest: 20 s}
  - {id: rh_d8, kind: ramp_hold, amplitude: 8 mm, rise_time: 1 s, hold: 60 s, return_time: 1 s, rest: 20 s}
  - {id: tri_fast, kind: triangle, amplitude: 6 mm, rate: 6 mm/s, cycles: 2, return_time: 0.2 s, rest: 19.8 s}
  - {id: tri_slow, kind: triangle, amplitude: 6 mm, rate: 1.5 mm/s, cycles: 2, return_time: 0.2 s, rest: 19.8 s}
  - {id: sine_1Hz, kind: sine, amplitude: 3 mm, frequency: 1 Hz, cycles: 5, return_time: 0.2 s, rest: 19.8 s}
