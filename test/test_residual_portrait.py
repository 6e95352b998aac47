"""What an `unexplained` residual follows (diagnosis/residual_portrait.py), on residuals built
to follow one feature each, on white noise (nothing), and through `diagnose` and its report
on a campaign no member explains (backlash)."""

import numpy as np
import pytest

from bushing_ros import synth
from bushing_ros.diagnosis import dataset, diagnose, residual_portrait
from bushing_ros.report.diagnosis_report import write_report

SEED = 20261226


@pytest.fixture(scope="module")
def record():
    camp, _truth = synth.generate([], seed=SEED, rate_hz=10.0, noise_n=0.0)
    return dataset.to_record(camp)


def _portrait(rec, residual, noise=0.5, seed=1):
    rng = np.random.default_rng(seed)
    r = residual + rng.normal(0.0, noise, residual.size)
    mask = rec.mask_of([s.test_id for s in rec.segments])
    return residual_portrait.portrait(rec, rec.f - r, mask)


FEATURES = [f[0] for f in residual_portrait.FEATURES]


def _top(p):
    return max((k for k in FEATURES if k in p), key=lambda k: p[k]["share"])


def test_a_residual_that_follows_the_rate_in_the_motions_sense(record):
    v = residual_portrait._rates(record)
    # a viscous force left out: 3 N at the median moving rate
    p = _portrait(record, 3.0 * v / np.median(np.abs(v[v != 0.0])))
    assert _top(p) == "rate" and p["rate"]["direction"] == "rises"
    assert p["sentence"].startswith("The held-out residual follows the displacement rate")


def test_a_missing_stiffening_odd_in_the_force_is_seen(record):
    """r ~ d^3 (a stiffening left out) is odd: read by |force| it would cancel in each bin."""
    p = _portrait(record, 2.0 * (record.d / np.max(np.abs(record.d))) ** 3)
    assert _top(p) == "force" and p["force"]["direction"] == "rises"
    assert p["force"]["share"] >= residual_portrait.FOLLOWS


@pytest.mark.parametrize("odd", [True, False])
def test_a_residual_that_decays_after_each_reversal(record, odd):
    """A transient after each reversal, its sign following the new motion (odd) or not."""
    since, last = residual_portrait._since_reversal(record, residual_portrait._rates(record))
    p = _portrait(record, 5.0 * np.exp(-since / 1.0) * (last if odd else 1.0))
    assert p["since_reversal"]["share"] >= residual_portrait.FOLLOWS
    assert p["since_reversal"]["label"] in p["sentence"].split("Not:")[0]
    # not asserted: which of the two leads. In these programs the motion goes on after each
    # reversal and holds come later, so a transient after a reversal also follows the rate
    # (moving against holding, and its sign): the sentence names both


def test_a_residual_that_grows_from_test_to_test(record):
    index = np.zeros(len(record.t))
    for k, seg in enumerate(record.segments):
        index[seg.rows] = k
    p = _portrait(record, 0.5 * index)
    assert _top(p) == "position" and p["position"]["direction"] == "rises"
    ids = [b["test_id"] for b in p["position"]["bins"]]
    assert ids == [s.test_id for s in record.segments]


def test_white_noise_follows_nothing(record):
    p = _portrait(record, np.zeros(len(record.t)), noise=2.0, seed=5)
    assert all(p[k]["share"] < residual_portrait.FOLLOWS for k in FEATURES + ["offset"])
    assert p["sentence"].startswith("The held-out residual follows none of")


def test_a_common_offset_is_said_first_and_not_counted_for_the_features(record):
    p = _portrait(record, np.full(len(record.t), 3.0))
    assert p["offset"]["share"] > 0.9 and abs(p["offset"]["mean_N"] - 3.0) < 0.05
    assert all(p[k]["share"] < residual_portrait.FOLLOWS for k in FEATURES)
    assert p["sentence"].startswith("The held-out residual has a common offset of +")
    assert f"{p['offset']['mean_N']:+.3g} N" in p["sentence"]


def test_one_pull_one_way_says_what_it_cannot_tell_apart():
    """A single slow pull held out (as a tensile test to failure): the force level and the
    time since the motion started move together, and a force against the motion is the
    offset; the sentence says both instead of crediting them."""
    tests = [synth.TestSpec("pull", "unknown", [(0.0, 0.0), (60.0, 8e-3)], {}, rest_s=0.0)]
    camp, _truth = synth.generate([], seed=SEED, rate_hz=10.0, noise_n=0.0, tests=tests)
    rec = dataset.to_record(camp)
    p = _portrait(rec, 0.02 * np.abs(rec.f))
    assert p["rate"].get("one_direction") is True
    assert ["force", "since_reversal"] in p["together"]
    assert "move together" in p["sentence"] and "goes one way only" in p["sentence"]


def test_since_reversal_counts_from_the_last_change_of_direction():
    class Rec:
        t = np.arange(8, dtype=float)
        from_rest = [0]
        segments = []

    v = np.array([0.0, 1.0, 1.0, 0.0, 0.0, -1.0, -1.0, 1.0])
    # reversals between samples 4-5 (the hold continues the last motion's time) and 6-7
    since, last = residual_portrait._since_reversal(Rec, v)
    assert since.tolist() == [0, 1, 2, 3, 4, 1, 2, 1]
    assert last.tolist() == [0, 1, 1, 1, 1, -1, -1, 1]


def test_an_unexplained_diagnosis_carries_the_portrait_to_json_and_report(tmp_path):
    camp, _truth = synth.generate(["backlash"], seed=SEED + 13, rate_hz=10.0, noise_n=0.5)
    diag = diagnose.run(camp)
    s = diag.summary
    assert s["verdict"] == ["unexplained"]
    (e,) = s["effects"]
    p = e["residual"]
    assert p["sentence"] in e["evidence"]
    # backlash: the force is lost right after each reversal, while the gap is crossed
    assert p["since_reversal"]["share"] >= residual_portrait.FOLLOWS
    text = write_report(diag, tmp_path).read_text()
    assert "residual_portrait.png" in text and (tmp_path / "residual_portrait.png").stat().st_size
