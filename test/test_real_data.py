"""Measured data of a real elastomer: the held-out error of the diagnosis
baseline and of its extended model beside a plain direct fit (`calibrate --method direct` on
the same fit tests). Skips without a converted copy of the public data set:

    git clone https://github.com/Chongran-Zhao/VHB4910_data
    python tools/convert_vhb4910.py VHB4910_data /somewhere/vhb4910
    BUSHING_VHB4910_DIR=/somewhere/vhb4910 pytest test/test_real_data.py -s

8 single-step relaxations are fitted, the 16 loading-unloading cycles at three rates are held
out (what a lab would ask: do relaxation tests predict cycles?), diagnosed at 5 Hz, as
`bushing diagnose ... --max-rate 5`. Numbers: docs/diagnose.md.
"""

import os
from pathlib import Path

import numpy as np
import pytest

from bushing_ros import synth
from bushing_ros.calibration.direct_method import calibrate_direct
from bushing_ros.calibration.validation import pooled_error
from bushing_ros.diagnosis import diagnose
from bushing_ros.logs import read_logs

DATA = Path(os.environ.get("BUSHING_VHB4910_DIR", "/nonexistent"))
pytestmark = pytest.mark.skipif(not DATA.is_dir(), reason="BUSHING_VHB4910_DIR not set (a "
                                "converted copy of the VHB4910 data set, see the docstring)")
VOCABULARY = set(synth.CATALOGUE) | set(synth.RECORD) | {"none", "unexplained", "inconclusive"}


# the diagnosis of 81 k analysed samples takes ~30 min on the shared machine (docs/real_data.md):
# beyond the suite's default 600 s, and run only where the data are given
@pytest.mark.timeout(7200)
def test_vhb4910_relaxations_predict_cycles():
    files = sorted(DATA.glob("*.csv"))
    assert len(files) == 24, files
    camp = read_logs(files)
    # separate files are separate tests, each from rest (the specimen rested between them)
    camp.from_rest = sorted({0, *(int(np.searchsorted(camp.t_ns, t.t_ns[0]))
                                  for t in camp.tests)})
    fit_ids = [t.id for t in camp.tests if t.id.startswith("relax_")]
    ho_ids = [t.id for t in camp.tests if t.id.startswith("cycle_")]
    assert len(fit_ids) == 8 and len(ho_ids) == 16
    # 5 Hz: every 10th sample inside each run of the 50 Hz export (stated in the summary);
    # the slowest change in these tests is a 2 s ramp
    # gauge length 80 mm (the data set's README): the stretch-based elastic laws are offered
    diag = diagnose.run(camp, fit_ids, ho_ids, max_rate_hz=5.0, progress=print,
                        gauge_length_m=0.08)
    s = diag.summary
    direct = calibrate_direct([camp], ids=fit_ids)
    direct_pct = pooled_error(direct.model, [camp], ids=set(ho_ids))
    print(f"VHB 4910, held-out Eq. 20 error over the 16 cycles: plain direct fit "
          f"{direct_pct:.1f}%, diagnosis baseline ({s['baseline']}) "
          f"{s['baseline_error_pct']:.1f}%, extended {s['extended_error_pct']:.1f}%; "
          f"verdict {s['verdict']}; paper method: {s['paper_method']}")
    for e in s["effects"]:
        print(f"  {e['name']}: {e['evidence']}")
    assert set(s["verdict"]) <= VOCABULARY
    # no negative-displacement test in these data: asymmetry cannot be named
    assert "asymmetry" not in s["verdict"]
    assert s["excitation"]["heldout"]["negative"] == []
    # a named effect is one that lowers the held-out error
    if set(s["verdict"]) - {"none", "unexplained", "inconclusive"}:
        assert s["extended_error_pct"] < s["baseline_error_pct"]
    assert s["heldout_tests"] == ho_ids
    # every file starts at ~0 N at zero displacement and none has a rest: a load-cell offset is
    # what these records rule out (docs/real_data.md, record-level features)
    assert max(abs(float(camp.f[i])) for i in camp.from_rest) < 0.01
    # a load-cell offset is what these records rule out: it is never named (issue 22)
    assert "sensor_drift" not in s["verdict"]
    # every cause named is one its record shows (its own check, at its own place)
    checks = {t["name"]: t.get("record_check", {}).get("status") for t in s["tried"]
              if t["accepted"]}
    for name in set(s["verdict"]) - {"none", "unexplained", "inconclusive"}:
        assert checks.get(name) in (None, "shown"), (name, checks.get(name))
    # the film goes slack on unloading: the model that follows the grips predicts compression
    # the record never shows (its lowest force is -0.02 N)
    assert "slack" in s["verdict"]
    assert s["extended_error_pct"] <= direct_pct
    assert s["extended_error_pct"] <= 10.0
