"""`bushing diagnose` on generated campaigns with a hidden effect: it must name that effect.

Seed per run: random unless BUSHING_SEED is set; every scenario prints its seed and the drawn
magnitudes, so a failure is reproducible with BUSHING_SEED=<seed>.
"""

import json
import os
import random
import subprocess
import sys

import numpy as np
import pytest

from bushing_ros.diagnosis import dataset, fit, generator
from bushing_ros.model.params import load_model
from bushing_ros.model.pipkin_rogers import BushingState

SEED = int(os.environ.get("BUSHING_SEED", random.SystemRandom().randint(0, 2**31 - 1)))

# effect -> (parameter, relative tolerance) compared with the truth
PARAMS = {
    "fast_relaxation": [("tau_s", 0.3), ("g_d3_N_per_m3", 0.3)],
    "slow_relaxation": [("tau_s", 0.4), ("g_d3_N_per_m3", 0.4)],
    "elastic_nonlinearity": [("g_inf_d5_SI", 0.25)],
    "asymmetry": [("g_inf_d2_SI", 0.2)],
    "amplitude_dependent_relaxation": [("c", 0.25)],
    "friction": [("force_N", 0.2), ("slip_m", 0.4)],
    "mullins": [("softening", 0.3)],
    "sensor_drift": [("offset_N", 0.3), ("rate_N_per_s", 0.3)],
}
TRUTH_KEY = {"g_d3_N_per_m3": "g_d3", "g_inf_d5_SI": "g_inf_d5", "g_inf_d2_SI": "g_inf_d2"}


def _diagnose(tmp_path, effects, seed):
    camp, truth = generator.generate(effects, seed=seed)
    print(f"scenario {effects or 'clean'}: BUSHING_SEED={seed} truth {truth.describe()}")
    log = tmp_path / "campaign.mcap"
    generator.write_mcap(camp, log)
    out = tmp_path / "extended.yaml"
    proc = subprocess.run([sys.executable, "-m", "bushing_ros", "diagnose", str(log), "-o",
                           str(out), "--json", "--quiet"], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    print("named:", [e["name"] for e in summary["effects"]],
          f"error {summary['baseline_error_pct']:.3f}% -> {summary['extended_error_pct']:.3f}%")
    return summary, truth, camp, out




@pytest.mark.parametrize("effect", list(PARAMS))
def test_hidden_effect_is_named(effect, tmp_path):
    seed = SEED + sorted(PARAMS).index(effect)
    summary, truth, _camp, out = _diagnose(tmp_path, [effect], seed)
    names = [e["name"] for e in summary["effects"]]
    assert names == [effect]
    assert summary["extended_error_pct"] <= 0.5 * summary["baseline_error_pct"]
    params = summary["effects"][0]["parameters"]
    for key, tol in PARAMS[effect]:
        want = truth.effects[effect][TRUTH_KEY.get(key, key)]
        assert params[key] == pytest.approx(want, rel=tol), (key, params[key], want)
    assert set(summary) >= {"effects", "baseline_error_pct", "extended_error_pct", "gain_pct",
                            "heldout_tests", "extended_params"}


def test_clean_campaign_is_none_and_params_file_runs(tmp_path):
    summary, _truth, camp, out = _diagnose(tmp_path, [], SEED)
    assert [e["name"] for e in summary["effects"]] == ["none"]
    # the written file is a model of the family that the core (and bushing_node) runs
    model = load_model(out)
    f = BushingState(model).simulate_dt(np.full(len(camp.d), 0.05), camp.d)
    err = np.sqrt(np.mean((f - camp.f) ** 2))
    assert err < 1.2 * 0.5   # at the load-cell noise of the generator (0.5 N)


def test_two_effects_are_both_named(tmp_path):
    summary, *_ = _diagnose(tmp_path, ["fast_relaxation", "friction"], SEED + 11)
    assert sorted(e["name"] for e in summary["effects"]) == ["fast_relaxation", "friction"]


def test_backlash_is_unexplained_not_a_wrong_name(tmp_path):
    summary, *_ = _diagnose(tmp_path, ["backlash"], SEED + 13)
    assert [e["name"] for e in summary["effects"]] == ["unexplained"]


def test_columns_match_the_core_family(tmp_path):
    """The diagnosis's vectorised columns reproduce the core BushingState for every member."""
    for eff in ("amplitude_dependent_relaxation", "friction", "mullins", "sensor_drift",
                "fast_relaxation"):
        camp, truth = generator.generate([eff], seed=SEED, noise_n=0.0)
        rec = dataset.to_record(camp)
        m = generator.truth_model(truth)
        taus = [tau for t in m.terms for tau in t.relaxation.tau]
        st = fit.Structure(elastic=tuple(t.basis_name for t in m.terms),
                           modes=tuple((t.basis_name,) for t in m.terms
                                       for _ in t.relaxation.tau),
                           shift=eff == "amplitude_dependent_relaxation",
                           friction=eff == "friction", mullins=eff == "mullins",
                           drift=eff == "sensor_drift")
        shapes = {f"tau[{i}]": tau for i, tau in enumerate(taus)}
        p = truth.effects[eff]
        shapes.update({"shift_c": p.get("c"), "friction_slip_m": p.get("slip_m"),
                       "mullins_softening": p.get("softening"),
                       "mullins_width_m": p.get("width_m")})
        pred, _ = fit.evaluate(st, shapes, rec, np.ones(len(rec.t), bool))
        assert np.max(np.abs(pred - rec.f)) < 1e-9 * np.max(np.abs(rec.f))


def test_bad_input_exits_2(tmp_path):
    bad = tmp_path / "x.txt.mcap"
    bad.write_bytes(b"not an mcap")
    proc = subprocess.run([sys.executable, "-m", "bushing_ros", "diagnose", str(bad)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
