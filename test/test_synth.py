"""`bushing synth`: campaigns with a known hidden effect, checked against independent paths:
the diagnosis names what was hidden, the paper's method gives Table 2 back from a clean one,
the truth file is a model the params loader (and so bushing_node) runs and reproduces the
log with, the rig's own runner (`bushing simulate`) gives the same forces from the same
program, and the log meets the contract (tools/check_log_contract.py)."""

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT

from bushing_ros import synth
from bushing_ros.cli import main
from bushing_ros.logs import read_logs
from bushing_ros.model.params import load_model
from bushing_ros.model.pipkin_rogers import BushingState, paper_model
from bushing_ros.synth.effects import DRAWN, check_value

SMOKE = ROOT / "config" / "programs" / "smoke.yaml"
CONTRACT = ROOT / "tools" / "check_log_contract.py"


def _synth(capsys, *args):
    capsys.readouterr()
    rc = main(["synth", *map(str, args), "--json"])
    out = capsys.readouterr().out
    assert rc == 0
    return json.loads(out.strip().splitlines()[-1])


def _contract(path, *flags):
    proc = subprocess.run([sys.executable, str(CONTRACT), str(path), *flags],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert " 0 problems" in proc.stdout
    return proc.stdout


def test_given_friction_is_named_by_diagnose(tmp_path, capsys):
    """The round trip a lab runs: synth with a friction of 12 N, diagnose sees only the log."""
    log = tmp_path / "friction.mcap"
    s = _synth(capsys, log, "--effect", "friction=force_N:12,slip_m:1e-4", "--seed", "5")
    assert s["effects"] == {"friction": {"force_N": 12.0, "slip_m": 1e-4}}
    capsys.readouterr()
    rc = main(["diagnose", str(log), "-o", str(tmp_path / "ext.yaml"), "--json", "--quiet"])
    d = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rc == 0 and d["verdict"] == ["friction"]
    fitted = d["effects"][0]["parameters"]
    assert fitted["force_N"] == pytest.approx(12.0, rel=0.2)     # test_diagnose's figures
    assert fitted["slip_m"] == pytest.approx(1e-4, rel=0.4)


def test_clean_lab_campaign_calibrates_back_to_table2(tmp_path, capsys):
    """Clean lab-like campaign (Table 1 in full) -> `calibrate --method paper`: Table 2 within
    the figures of test_paper_method's round trip."""
    log = tmp_path / "lab.mcap"
    s = _synth(capsys, log, "--program", "lab", "--rate", "10", "--noise", "0")
    assert s["tests"] == 33 and s["effects"] == {}
    params = tmp_path / "cal.yaml"
    capsys.readouterr()
    assert main(["calibrate", str(log), "--method", "paper", "-o", str(params), "--json"]) == 0
    c = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert len(c["tests_used"]) == 30
    assert c["E1_pct"] < 0.1 and c["E3_pct"] < 0.1
    assert max(v for row in c["table3_pct"].values() for v in row.values()) < 0.5
    for fit, true in zip(load_model(params).terms, paper_model().terms):
        r, q = fit.relaxation, true.relaxation
        assert r.g_inf == pytest.approx(q.g_inf, rel=0.01)
        np.testing.assert_allclose(r.g, q.g, rtol=0.01)
        np.testing.assert_allclose(r.tau, q.tau, rtol=0.02)


@pytest.mark.parametrize("effect", synth.CATALOGUE)
def test_truth_file_loads_and_reproduces_the_log(effect, tmp_path, capsys):
    """The truth file through the params loader: the same forces as the log (no noise), at
    the log's own stamps (rests at 1 Hz), up to the mm <-> m round trip of its numbers."""
    log, truth = tmp_path / "c.mcap", tmp_path / "truth.yaml"
    s = _synth(capsys, log, "--effect", effect, "--program", "small", "--hold", "20",
               "--rate", "5", "--rest-rate", "1", "--noise", "0", "--seed", "3",
               "--truth", truth)
    assert s["truth"] == str(truth) and set(s["effects"]) == {effect}
    camp = read_logs([log])
    assert {int(x) for x in np.unique(np.diff(camp.t_ns))} >= {int(2e8), int(1e9)}
    model = load_model(truth)
    f = BushingState(model).simulate_ns(camp.t_ns, camp.d)
    assert np.max(np.abs(f - camp.f)) < 1e-9 * np.max(np.abs(camp.f))
    assert effect not in ("friction", "mullins", "sensor_drift",
                          "amplitude_dependent_relaxation") or effect in model.extensions
    assert "Table 2 + " + effect in truth.read_text().splitlines()[0]


def test_backlash_truth_says_it_is_outside_the_parameters(tmp_path, capsys):
    truth = tmp_path / "t.yaml"
    _synth(capsys, tmp_path / "b.mcap", "--effect", "backlash=gap_m:2e-4", "--program",
           "small", "--rate", "5", "--truth", truth)
    text = truth.read_text()
    assert "backlash {'gap_m': 0.0002}: in the fixture, outside the model family" in text
    assert load_model(truth).extensions == {}


def test_cli_equals_the_package_and_the_log_is_the_contract(tmp_path, capsys):
    """`bushing synth --effect NAME --seed S` is synth.generate([NAME], seed=S) as recorded:
    stamps, displacement and force bit for bit; the log meets the contract."""
    log = tmp_path / "c.mcap"
    s = _synth(capsys, log, "--effect", "mullins", "--seed", "11")
    camp, truth = synth.generate(["mullins"], seed=11, rate_hz=10.0, noise_n=0.5)
    assert s["effects"] == truth.effects
    rec = read_logs([log])
    assert np.array_equal(rec.t_ns, camp.t_ns)
    assert np.array_equal(rec.d, camp.d) and np.array_equal(rec.f, camp.f)
    assert [t.id for t in rec.tests] == [t.id for t in camp.tests]
    assert "18 test records" in _contract(log, "--require-test-records")


def test_bare_log_and_csv(tmp_path, capsys):
    log, out = tmp_path / "bare.mcap", tmp_path / "csv"
    s = _synth(capsys, log, "--program", "table1", "--hold", "30", "--no-test-records",
               "--rest-rate", "1", "--csv", out)
    assert "0 test records" in _contract(log)
    lab = read_logs([out / "campaign.csv"])
    bare = read_logs([log])
    assert s["csv"] == str(out / "campaign.csv")
    # the CSV holds the log's samples (time from the first sample), floats as written
    assert np.array_equal(lab.d, bare.d) and np.array_equal(lab.f, bare.f)
    assert np.allclose((lab.t_ns - lab.t_ns[0]) * 1e-9, (bare.t_ns - bare.t_ns[0]) * 1e-9,
                       rtol=0, atol=1e-9)
    assert len(lab.tests) == 9


def test_program_file_gives_the_rigs_own_forces(tmp_path, capsys):
    """A rig program file: the samples and forces `bushing simulate` (the rig runner) gives
    with the truth file as its params, without noise."""
    log, truth = tmp_path / "s.mcap", tmp_path / "truth.yaml"
    _synth(capsys, log, "--program", SMOKE, "--effect",
           "sensor_drift=offset_N:5,rate_N_per_s:0.01", "--effect", "fast_relaxation",
           "--noise", "0", "--truth", truth)
    sim = tmp_path / "sim.mcap"
    capsys.readouterr()
    assert main(["simulate", "--params", str(truth), "--program", str(SMOKE), "-o",
                 str(sim)]) == 0
    a, b = read_logs([log]), read_logs([sim])
    assert np.array_equal(a.t_ns, b.t_ns) and np.array_equal(a.d, b.d)
    assert np.max(np.abs(a.f - b.f)) < 1e-9 * np.max(np.abs(b.f))
    assert [t.id for t in a.tests] == [t.id for t in b.tests]


def test_list_effects_names_every_parameter_with_its_unit(capsys):
    s = _synth(capsys, "--list-effects")
    assert list(s["effects"]) == list(synth.EFFECTS)
    for name, entry in s["effects"].items():
        assert [p["name"] for p in entry["parameters"]] == [p.name for p in synth.PARAMS[name]]
        assert all(p["unit"] for p in entry["parameters"])
    assert s["effects"]["backlash"]["catalogue"] is False


def test_given_values_and_sizes():
    a, _ = synth.generate(["friction"], seed=2, rate_hz=5.0, tests=synth.small_program(20))
    truth = synth.make_truth([("friction", {}, 0.5)], np.random.default_rng(2))
    drawn = synth.draw_truth(["friction"], np.random.default_rng(2))
    assert truth.effects["friction"]["force_N"] == 0.5 * drawn.effects["friction"]["force_N"]
    assert truth.effects["friction"]["slip_m"] == drawn.effects["friction"]["slip_m"]
    b, tb = synth.generate(seed=2, rate_hz=5.0, tests=synth.small_program(20),
                           requests=[("friction", {}, 1.0)])
    assert np.array_equal(a.f, b.f)        # requests without values: the same draw as effects
    given = synth.make_truth([("mullins", {"softening": 0.3}, 1.0)], np.random.default_rng(0))
    assert given.effects["mullins"]["softening"] == 0.3


BAD = [
    (["--effect", "stiction"], "unknown effect 'stiction'"),
    (["--effect", "friction=force:3"], "friction has no parameter 'force'"),
    (["--effect", "friction=force_N:-3"], "friction.force_N must be > 0 N"),
    (["--effect", "friction=force_N:nan"], "must be a finite number"),
    (["--effect", "friction=force_N:1e400"], "must be a finite number"),
    (["--effect", "friction=force_N:abc"], "'abc' is not a number"),
    (["--effect", "friction=force_N"], "'force_N' is not param:value"),
    (["--effect", "friction="], "expected param:value"),
    (["--effect", "friction=size:0"], "size must be > 0"),
    (["--effect", "mullins=size:10"], "mullins.softening must be < 1"),
    (["--effect", "friction", "--effect", "friction"], "named twice"),
    (["--effect", "mullins=softening:0.1,softening:0.2"], "softening is given twice"),
    (["--program", "nonesuch"], "neither a named program"),
    (["--program", "missing.yaml"], "missing.yaml"),
    (["--rate", "5", "--rest-rate", "10"], "above the test rate"),
    (["--truth", "{out}"], "is the output log itself"),
    (["--program", "lab", "--rig-program", "{out}.yaml"], "'lab' has no rig form here"),
    (["--rig-program", "{out}"], "is another output of this command"),
    (["--rate", "1e9"], "over the limit of 20000000; lower --rate or --hold"),
    (["--hold", "1e9", "--program", "small"], "(hold 1e+09 s), over the limit"),
    (["--program", "lab", "--rate", "2000"], "over the limit"),
    (["--program", "small", "--rate", "5", "--rig-program", "{out}.yaml"],
     "1.0 Hz has 5.0 samples per cycle at this sample rate, need >= 10"),
]


@pytest.mark.parametrize("argv,message", BAD, ids=[" ".join(a)[:40] for a, _ in BAD])
def test_bad_values_are_one_line_exit_2(argv, message, tmp_path, capsys):
    out = tmp_path / "x.mcap"
    capsys.readouterr()
    assert main(["synth", str(out), *(a.format(out=out) for a in argv)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], lines
    assert list(tmp_path.iterdir()) == []          # nothing written


def test_synth_and_the_parameter_file_share_the_registry_bounds(tmp_path):
    """A hidden truth is refused where a parameter file with the same value is: Mullins
    softening open at 1 (the member's bound), the friction slip open at 0, in both readers."""
    from bushing_ros.errors import BadInput

    for effect, param, key, value, unit_value in (
            ("mullins", "softening", "softening", 1.0, 1.0),
            ("friction", "slip_m", "slip", 0.0, 0.0)):
        with pytest.raises(BadInput, match=f"{effect}.{param} must be"):
            check_value(effect, param, value, "--effect")
        other = {"mullins": "width: 2.0", "friction": "force: 10.0"}[effect]
        path = tmp_path / f"{effect}.yaml"
        path.write_text("bushing_node:\n  ros__parameters:\n"
                        "    units: {displacement: mm, force: N, time: s}\n"
                        "    model:\n      basis: [d]\n"
                        "      d: {g_inf: 1.6, g: [], tau: []}\n"
                        f"      {effect}: {{{key}: {unit_value}, {other}}}\n")
        with pytest.raises(BadInput, match=f"model.{effect}.{key}"):
            load_model(path)
    assert check_value("mullins", "softening", 0.999, "--effect") == 0.999


def test_bad_value_from_the_shell(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "bushing_ros", "synth", str(tmp_path / "x.mcap"),
                           "--effect", "friction=slip_m:0"], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.strip() == ("bushing synth: error: --effect: friction.slip_m must be "
                                   "> 0 m, got 0.0")


def test_output_is_required(capsys):
    assert main(["synth"]) == 2
    assert "give the output MCAP path" in capsys.readouterr().err


def test_lab_program_is_the_benchmarks_campaign(tmp_path, capsys):
    """`--program lab` is synth.build_campaign over Table 1 + fast histories (the 250 k-sample
    benchmark's campaign at 50 Hz), recorded bit for bit: the truth path (clean Truth) and the
    model path agree, and the noise is the seed's stream."""
    log = tmp_path / "lab.mcap"
    _synth(capsys, log, "--program", "lab", "--rate", "5", "--rest-rate", "1", "--seed", "5")
    want = synth.build_campaign(paper_model(), synth.lab_program(), sample_rate_hz=5.0,
                                rest_s=300.0, noise_n=0.5, seed=5, rest_rate_hz=1.0)
    got = read_logs([log])
    assert np.array_equal(got.t_ns, want.t_ns) and np.array_equal(got.d, want.d)
    assert np.array_equal(got.f, want.f)
    assert [(t.id, t.start_ns, t.end_ns) for t in got.tests] == [
        (t.id, t.start_ns, t.end_ns) for t in want.tests]


def test_rig_program_plays_the_log_through_the_rig(tmp_path, capsys):
    """--rig-program: `bushing simulate` with the truth file and that program (the rig's
    runner, which rig_emulator drives over DDS) gives the log's samples and forces."""
    log, truth, prog = tmp_path / "c.mcap", tmp_path / "t.yaml", tmp_path / "p.yaml"
    _synth(capsys, log, "--effect", "friction", "--program", "small", "--hold", "20",
           "--rate", "10", "--noise", "0", "--truth", truth, "--rig-program", prog)
    sim = tmp_path / "sim.mcap"
    capsys.readouterr()
    assert main(["simulate", "--params", str(truth), "--program", str(prog), "-o",
                 str(sim)]) == 0
    a, b = read_logs([log]), read_logs([sim])
    # the program ends with a sine: the rig's record has one more sample at rest at the end
    # (programs.program_yaml); every sample before it is the log's
    n = len(a.t_ns)
    assert len(b.t_ns) == n + 1 and b.d[-1] == 0.0
    assert np.array_equal(a.t_ns, b.t_ns[:n])
    assert np.allclose(a.d, b.d[:n], rtol=0, atol=1e-15)
    assert np.max(np.abs(a.f - b.f[:n])) < 1e-9 * np.max(np.abs(a.f))
    # tests start at the same sample (a ramp-hold's window ends after its unload here, where
    # the rig's return_time follows its window)
    assert [(t.id, t.start_ns) for t in a.tests] == [(t.id, t.start_ns) for t in b.tests]


def test_effects_are_the_catalogue_and_backlash():
    """synth names the catalogue as shipped (one example params file per member) plus backlash,
    and every effect has its parameters, size keys and drawn range."""
    shipped = {p.stem for p in (ROOT / "config" / "examples").glob("*.yaml")}
    assert set(synth.CATALOGUE) == shipped and synth.OUTSIDE == ("backlash",)
    for name in synth.EFFECTS:
        keys = {p.name for p in synth.PARAMS[name]}
        assert set(synth.SIZE_KEYS[name]) <= keys and name in DRAWN
        drawn = synth.draw_truth([name], np.random.default_rng(0)).effects[name]
        assert set(drawn) == keys
        for key, value in drawn.items():       # a drawn value is a value one may give
            assert check_value(name, key, value, "drawn") == value


@pytest.mark.parametrize("effect, verdict", [(None, ["none"]),
                                             ("elastic_nonlinearity", ["elastic_nonlinearity"])])
def test_diagnose_on_a_bare_mixed_rate_log(effect, verdict, tmp_path, capsys):
    """The diagnosis on records as labs keep them: no test records (tests recognised from the
    signal), rests logged at 1 Hz between 10 Hz tests; clean is `none`, an effect is named."""
    log = tmp_path / "bare.mcap"
    args = ["--program", "table1+validation", "--no-test-records", "--rest-rate", "1",
            "--seed", "11"] + (["--effect", effect] if effect else [])
    _synth(capsys, log, *args)
    assert "0 test records" in _contract(log)
    capsys.readouterr()
    rc = main(["diagnose", str(log), "--json", "--quiet"])
    d = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rc == 0 and d["verdict"] == verdict, d["verdict"]
