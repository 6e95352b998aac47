"""A fixed-seed slice of the false-alarm sweep (bench/sweep_diagnose.py, `make sweep`): clean
campaigns must name no effect. The whole sweep and its tables are in docs/diagnose.md."""

import importlib.util
import re
import sys

import pytest
from conftest import ROOT

spec = importlib.util.spec_from_file_location("sweep_diagnose",
                                              ROOT / "bench" / "sweep_diagnose.py")
sweep = importlib.util.module_from_spec(spec)
sys.modules["sweep_diagnose"] = sweep      # the importlib recipe: Dask's pickling looks it up
spec.loader.exec_module(sweep)

SLICE = [job for job in sweep.jobs("clean")
         if job["seed"] == 100 and job["length"] == "hold30" and job["rate"] == "constant"
         and (job["program"], job["noise_N"]) in (("table1+validation", 0.1), ("small", 2.0))]


def test_the_slice_is_what_it_says():
    assert len(SLICE) == 2 and len(sweep.jobs("clean")) >= 20
    assert {j["noise_N"] for j in sweep.jobs("clean")} == {0.1, 0.5, 2.0}


@pytest.mark.parametrize("job", SLICE, ids=lambda j: f"{j['program']}-{j['noise_N']}N")
def test_clean_campaign_names_no_effect(job):
    res = sweep.run_job(job)
    print(res)
    assert sweep.named(res["verdict"]) == []
    assert res["noise_est_N"] == pytest.approx(job["noise_N"], rel=0.25)


def test_mixed_rate_keeps_measured_samples_only():
    job = dict(SLICE[0], rate="mixed")
    camp, _ = sweep.synth.generate([], seed=job["seed"], rate_hz=sweep.TEST_RATE_HZ,
                                   tests=sweep.program(job["program"], job["length"]))
    mixed = sweep.mixed_rate(camp)
    assert len(mixed.t_ns) < 0.8 * len(camp.t_ns)
    idx = sweep.np.searchsorted(camp.t_ns, mixed.t_ns)
    assert (camp.t_ns[idx] == mixed.t_ns).all() and (camp.f[idx] == mixed.f).all()
    steps = sweep.np.diff(mixed.t_ns)
    assert {int(x) for x in sweep.np.unique(steps)} >= {int(1e8), int(1e9)}


FORMER_FALSE_ALARM = {"part": "clean", "effect": None, "size": 0.0, "seed": 101, "noise_N": 2.0,
                      "rate": "constant", "program": "small", "length": "hold60"}


def test_baseline_the_fit_tests_do_not_determine_is_inconclusive_not_an_effect():
    """The draw that named elastic_nonlinearity on clean data: the direct fit of 4-6 mm tests
    misses the held-out 8 mm ramp-hold by ~5x the noise, yet the paper's structure fitted to
    all tests meets both at the noise (its fit-test SSE inside the 99 % confidence region)."""
    assert FORMER_FALSE_ALARM in sweep.jobs("clean")
    res = sweep.run_job(FORMER_FALSE_ALARM)
    assert res["verdict"] == ["inconclusive"], res
    # which of the baselines predicts the held-out tests best, and by how much, follows the
    # optimizer's path (it differs by CPU); either rule says the fit tests do not determine
    # the held-out misfit, which is there
    assert any(("fitted to all tests" in w and "confidence region" in w)
               or ("held-out misfit" in w and "do not determine it" in w) for w in res["why"])
    over = [float(m.group(1)) for w in res["why"]
            for m in [re.search(r"misfit \(([-+0-9.e]+) N\^2 over the noise\)", w)] if m]
    assert all(x > 0.0 for x in over)                       # the misfit is there


def test_the_same_program_still_names_an_effect_the_structure_cannot_fit():
    job = dict(FORMER_FALSE_ALARM, part="power", effect="elastic_nonlinearity", size=1.0,
               noise_N=0.5)
    res = sweep.run_job(job)
    assert "elastic_nonlinearity" in res["verdict"], res


def test_the_sweep_runs_on_the_batch_engine(tmp_path):
    """A job of the slice through the engine (a local cluster of one worker, results kept by
    key): the row of run_job in this process, timings aside; started again, it is not run."""
    from bushing_ros.fleet.engine import Store

    job = SLICE[1]
    store = Store(tmp_path / "jobs")
    rows, peak = sweep.run_sweep([job], workers=1, store=store)
    assert len(rows) == 1 and len(peak) == 1
    here = sweep.run_job(job)
    untimed = lambda r: {k: v for k, v in r.items() if k not in ("wall_s", "job_s")}  # noqa: E731
    assert untimed(rows[0]) == untimed(here)
    again, peak = sweep.run_sweep([job], workers=1, store=store)
    assert again == rows and peak == {}                      # from the store, no cluster
