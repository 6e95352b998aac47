"""Each channel at its own stamps (two drivers, two clocks): the force compared at its own
stamps, the model stepped exactly to each (the displacement linear between its samples, as
the exact recursive update assumes), against the same campaign on one clock."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rosbags_bags import write_rosbags

from bushing_ros.logs import read_logs
from bushing_ros.model import BushingState, paper_model
from bushing_ros.model.params import load_model
from bushing_ros.rig.config import RigConfig
from bushing_ros.rig.program import load_program
from bushing_ros.rig.runner import simulate_campaign

ROOT = Path(__file__).resolve().parent.parent
PARAMS = ROOT / "config" / "table2_axial.yaml"
T0 = 1_700_000_000_000_000_000
SIGMA = 0.5


@pytest.fixture(scope="module")
def smoke():
    c = simulate_campaign(load_program(ROOT / "config/programs/smoke.yaml"), paper_model(),
                          RigConfig(noise_sigma_N=SIGMA), seed=5).to_campaign()
    return c.t_ns + T0, c.d


def _force_stamps(td, case, rng):
    period = int(td[1] - td[0])
    if case == "offset_3ms":
        return td + 3_000_000
    if case == "half_rate_13.7ms":
        return td[::2] + 13_700_000
    if case == "faster":
        return np.sort(np.concatenate((td + 1_000_000, td + 1_000_000 + period // 2)))
    # varying offsets, 0-9 ms, stamps still increasing
    return td + rng.integers(0, 9_000_000, len(td))


def _forces_at(td, d, tf, rng):
    """The model's force at the stamps tf, the displacement linear between its samples
    (td, d), plus load-cell noise: what a load cell on its own clock records."""
    model = load_model(PARAMS)
    u = np.union1d(td, tf)
    du = np.interp((u - td[0]).astype(float), (td - td[0]).astype(float), d)
    fu = BushingState(model).simulate_ns(u, du)
    return fu[np.isin(u, tf)] + rng.normal(0.0, SIGMA, len(tf))


@pytest.mark.parametrize("case", ["offset_3ms", "half_rate_13.7ms", "faster", "varying"])
def test_without_noise_the_force_at_its_own_stamps_is_the_model_there(tmp_path, smoke, case):
    """The reader hands validate each force sample at its stamp and the model is evaluated
    there: with a noise-free load cell the Eq. 20 error is zero (the bag's floats back)."""
    from bushing_ros.calibration.validation import model_forces, pooled_error

    td, d = smoke
    rng = np.random.default_rng(2)
    tf = _force_stamps(td, case, rng)
    model = load_model(PARAMS)
    u = np.union1d(td, tf)
    du = np.interp((u - td[0]).astype(float), (td - td[0]).astype(float), d)
    f = BushingState(model).simulate_ns(u, du)[np.isin(u, tf)]
    got = read_logs(write_rosbags(tmp_path / "two", td, d, tf, f))
    fm = model_forces(model, got)
    assert np.max(np.abs(fm[got.f_measured] - got.f[got.f_measured])) <= 1e-9 * np.max(
        np.abs(f))
    assert pooled_error(model, [got], None, [fm]) <= 1e-9


def _validate(log):
    out = subprocess.run([sys.executable, "-m", "bushing_ros", "validate", str(log),
                          "--params", str(PARAMS), "--json"], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1]), out.stderr


def test_inserted_force_stamps_leave_the_model_at_the_displacement_stamps(smoke):
    """Splitting a linear displacement step is exact for the recursive update: the model at
    the displacement's own stamps is the same with the force stamps inserted (to rounding)."""
    td, d = smoke
    model = load_model(PARAMS)
    rng = np.random.default_rng(1)
    tf = _force_stamps(td, "varying", rng)
    tf = tf[tf <= td[-1]]
    u = np.union1d(td, tf)
    du = np.interp((u - td[0]).astype(float), (td - td[0]).astype(float), d)
    alone = BushingState(model).simulate_ns(td, d)
    joined = BushingState(model).simulate_ns(u, du)[np.isin(u, td)]
    scale = np.max(np.abs(alone))
    assert np.max(np.abs(joined - alone)) <= 1e-9 * scale


@pytest.mark.parametrize("case", ["offset_3ms", "half_rate_13.7ms", "faster", "varying"])
def test_two_clock_campaign_validates_as_the_one_clock_one(tmp_path, smoke, case):
    td, d = smoke
    rng = np.random.default_rng(7)
    one = write_rosbags(tmp_path / "one", td, d, td, _forces_at(td, d, td, rng))
    tf = _force_stamps(td, case, rng)
    two = write_rosbags(tmp_path / "two", td, d, tf, _forces_at(td, d, tf, rng))
    got = read_logs(two)
    inside = (tf >= td[0]) & (tf <= td[-1])
    assert np.array_equal(got.t_ns[got.f_measured], tf[inside])
    assert np.array_equal(got.t_ns[got.d_measured], td) and np.array_equal(
        got.d[got.d_measured], d)
    ref, _ = _validate(one)
    res, err = _validate(two)
    assert "two clocks" in err
    a, b = ref["overall_error_pct"], res["overall_error_pct"]
    assert a < 1.0 and b <= 1.2 * a and a <= 1.2 * b, (a, b)


def test_one_clock_is_untouched_and_diagnose_reads_two_clocks(tmp_path, smoke):
    td, d = smoke
    rng = np.random.default_rng(3)
    one = read_logs(write_rosbags(tmp_path / "one", td, d, td, _forces_at(td, d, td, rng)))
    assert one.f_measured is None and one.d_measured is None
    two = write_rosbags(tmp_path / "two", td, d, td + 3_000_000,
                        _forces_at(td, d, td + 3_000_000, rng))
    out = subprocess.run([sys.executable, "-m", "bushing_ros", "diagnose", str(two), "-o",
                          str(tmp_path / "p.yaml")], capture_output=True, text=True,
                         timeout=300)
    # every command reads two clocks now (test_two_clock_consumers.py: what diagnose finds)
    assert out.returncode == 0, out.stderr
    assert "two clocks" in out.stderr and (tmp_path / "p.yaml").is_file()
