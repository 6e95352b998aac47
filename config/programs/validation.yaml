# Histories the paper did not fit, chosen so that each entry of the discrepancy catalogue
# (design.md) would show in the residuals:
#   negative ramps            -> asymmetry (force not odd in d)
#   triangles, 3 rates x 2 amplitudes -> friction (loop width that does not shrink when slow)
#   sines 0.05..5 Hz, 2 amplitudes, with and without preload -> fast_relaxation, dynamic stiffness
#   a 600 s hold              -> slow_relaxation (force still falling late)
#   a staircase               -> elastic_nonlinearity, amplitude_dependent_relaxation
#   a repeat of an early test after the largest ones -> mullins (repeats read lower)
#   rests at zero             -> sensor_drift (non-zero force at rest)
name: validation
sample_rate: 100 Hz
rest: 300 s
lead_in: 1 s
tests:
  - {id: v_ramp_4mm_T2s, kind: ramp_hold, amplitude: 4 mm, rise_time: 2 s, hold_until: 120 s}
  - {id: v_ramp_neg4mm_T2s, kind: ramp_hold, amplitude: -4 mm, rise_time: 2 s, hold_until: 120 s}
  - {id: v_ramp_neg8mm_T1s, kind: ramp_hold, amplitude: -8 mm, rise_time: 1 s, hold_until: 120 s}
  - {id: v_tri_3mm_slow, kind: triangle, amplitude: 3 mm, rate: 0.1 mm/s, cycles: 2}
  - {id: v_tri_3mm_mid, kind: triangle, amplitude: 3 mm, rate: 1 mm/s, cycles: 3}
  - {id: v_tri_3mm_fast, kind: triangle, amplitude: 3 mm, rate: 10 mm/s, cycles: 5}
  - {id: v_tri_7mm_slow, kind: triangle, amplitude: 7 mm, rate: 0.1 mm/s, cycles: 1}
  - {id: v_tri_7mm_mid, kind: triangle, amplitude: 7 mm, rate: 1 mm/s, cycles: 3}
  - {id: v_tri_7mm_fast, kind: triangle, amplitude: 7 mm, rate: 10 mm/s, cycles: 5,
     symmetric: true}
  # sine blocks: every frequency x amplitude is its own test (ids v_sine_free_01, ...)
  - {id: v_sine_free, kind: sine, amplitude: [0.5 mm, 2 mm],
     frequency: [0.05 Hz, 0.2 Hz, 1 Hz, 5 Hz], cycles: 10, rest: 120 s}
  - {id: v_sine_pre, kind: sine, amplitude: [0.5 mm, 1 mm], frequency: [0.1 Hz, 1 Hz, 5 Hz],
     cycles: 10, offset: 4 mm, preload_rise_time: 2 s, preload_hold: 60 s, rest: 300 s}
  - {id: v_hold_600s, kind: ramp_hold, amplitude: 6 mm, rise_time: 1 s, hold: 600 s}
  - {id: v_staircase, kind: staircase, levels: [2 mm, 4 mm, 6 mm, 8 mm, 4 mm, 0 mm],
     rise_time: 1 s, dwell: 60 s}
  - {id: v_repeat_4mm_T2s, kind: ramp_hold, amplitude: 4 mm, rise_time: 2 s, hold_until: 120 s}
