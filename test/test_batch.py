"""`bushing batch` on a small generated fleet (three clean campaigns, one with friction hidden,
one corrupt log): the per-log figures are the single commands' --json bit for bit; a corrupt
log is an error row with its one-line error; a worker killed by SIGKILL mid-run leaves the
table complete, each job once; a batch stopped by SIGINT and started again does not redo the
jobs it had finished."""

import contextlib
import csv
import io
import json
import os
import re
import signal
import threading
import time

import pytest
from conftest import BUSHING, ROOT

from bushing_ros.cli import main
from bushing_ros.fleet.keys import input_sha256

DATASHEET = "--frequencies 0.1,1 --amplitudes 0.5 --preloads 2"
CALIBRATE = "--that-grid 0:30:0.1 --max-modes 2"      # the holds are 30 s: a reduced fleet
TIMING = re.compile(r"(.*_time_s|wall_s|wall_time_s)")


def _json(argv):
    """main(argv + --json) in this process: its summary (the last stdout line)."""
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main([*map(str, argv), "--json"])
    assert rc == 0, buf.getvalue()
    return json.loads(buf.getvalue().strip().splitlines()[-1])


def _synth(path, seed, *more):
    _json(["synth", path, "--program", "table1+validation", "--hold", "30", "--rate", "5",
           "--seed", seed, *more])


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    d = tmp_path_factory.mktemp("fleet")
    for s in (1, 2, 3):
        _synth(d / f"part{s}.mcap", s)
    _synth(d / "part4.mcap", 4, "--effect", "friction=force_N:12,slip_m:1e-4")
    for t in d.glob("*.truth.yaml"):
        t.unlink()
    (d / "part5.mcap").write_bytes((d / "part1.mcap").read_bytes()[:3000])   # cut short
    return d


@pytest.fixture(scope="module")
def batch(fleet, tmp_path_factory):
    out = tmp_path_factory.mktemp("out")
    return out, _json(["batch", fleet, "-o", out, "--workers", "2", "--datasheet-args",
                       DATASHEET, "--calibrate-args", CALIBRATE])


def _rows(out):
    with open(out / "results.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def _stored(out, key):
    return json.loads((out / "jobs" / f"{key}.json").read_text())


def _drop_times(x):
    if isinstance(x, dict):
        return {k: _drop_times(v) for k, v in x.items() if not TIMING.fullmatch(k)}
    if isinstance(x, list):
        return [_drop_times(v) for v in x]
    return x


def test_table_is_complete_and_the_corrupt_log_is_an_error_row(batch, fleet):
    out, s = batch
    rows = _rows(out)
    assert s["jobs"] == len(rows) == 25 and s["ran"] == 25 and s["lost"] == 0
    assert sorted({(r["part_id"], r["command"]) for r in rows}) == sorted(
        (f"part{i}", c) for i in range(1, 6) for c in ("calibrate-paper", "calibrate-direct",
                                                       "validate", "diagnose", "datasheet"))
    for r in rows:
        assert r["input_sha256"] == input_sha256(fleet / f"{r['part_id']}.mcap")
        assert r["version"] == "0.1.0"
        if r["part_id"] != "part5":
            assert r["status"] == "ok", r["error"]
    bad = [r for r in rows if r["part_id"] == "part5"]
    assert {r["status"] for r in bad} == {"error"}
    direct = {r["command"]: r["error"] for r in bad}
    assert "truncated or damaged MCAP" in direct["diagnose"]
    assert "\n" not in direct["diagnose"]
    assert direct["validate"].startswith("its model's calibration failed: ")
    # the friction part: named, and flagged against the fleet
    verdict = {r["part_id"]: r["verdict.0"] for r in rows if r["command"] == "diagnose"
               and r["status"] == "ok"}
    assert verdict == {"part1": "none", "part2": "none", "part3": "none", "part4": "friction"}
    assert s["verdicts"] == {"none": 3, "friction": 1}
    assert any(o["part_id"] == "part4" and o["column"] == "baseline_error_pct"
               for o in s["outliers"])
    # four good logs make a small fleet: the hidden effect stands out by orders of magnitude
    assert all(o["part_id"] == "part4" for o in s["outliers"] if abs(o["z"]) > 10)
    assert {o["command"] for o in s["outliers"] if o["part_id"] == "part4"} == {
        "calibrate-paper", "calibrate-direct", "validate", "diagnose", "datasheet"}
    md = (out / "fleet" / "report.md").read_text()
    assert "| part4 | diagnose | baseline_error_pct |" in md
    assert (out / "fleet" / "diagnose.png").stat().st_size > 1000


def test_parquet_holds_the_csv_figures_exactly(batch):
    pq = pytest.importorskip("pyarrow.parquet")
    out, _ = batch
    table = pq.read_table(out / "results.parquet").to_pylist()
    rows = _rows(out)
    assert len(table) == len(rows)
    for a, b in zip(table, rows):
        assert a["key"] == b["key"]
        for col in ("fit_error_pct_max", "baseline_error_pct", "overall_error_pct",
                    "fitted.d3.g_inf"):
            if b.get(col):
                assert a[col] == float(b[col])        # the CSV text round-trips the float


@pytest.mark.parametrize("part", ["part1", "part4"])
def test_each_job_gives_the_single_commands_figures_bit_for_bit(batch, part, tmp_path):
    """The row's own argv run as the single command (calibrate/diagnose writing elsewhere):
    the same --json, timings aside, and the same fitted parameters."""
    import shlex

    from bushing_ros.cli.batch_jobs import fitted_parameters

    out, _ = batch
    for r in (r for r in _rows(out) if r["part_id"] == part):
        argv = shlex.split(r["argv"])[1:]
        stored = _stored(out, r["key"])
        other = {}
        if "-o" in argv:
            i = argv.index("-o")
            other = {"old": argv[i + 1], "new": str(tmp_path / f"{r['command']}.yaml")}
            argv[i + 1] = other["new"]
        if "--datasheet" in argv:
            i = argv.index("--datasheet")
            other = {"old": argv[i + 1], "new": str(tmp_path / "ds")}
            argv[i + 1] = other["new"]
        single = _json(argv)
        if other:
            single = json.loads(json.dumps(single).replace(other["new"], other["old"]))
        assert _drop_times(single) == _drop_times(stored["summary"]), r["command"]
        if r["command"].startswith("calibrate"):
            assert fitted_parameters(other["new"]) == stored["fitted"]


def test_a_restart_reuses_every_finished_job(batch, fleet):
    out, _ = batch
    before = {p.name: p.stat().st_mtime_ns for p in (out / "jobs").glob("*.json")}
    s = _json(["batch", fleet, "-o", out, "--workers", "1", "--datasheet-args", DATASHEET,
               "--calibrate-args", CALIBRATE, "--no-fleet-report"])
    assert s["reused"] == 25 and s["ran"] == 0 and s["workers"] == 0     # no cluster
    assert {p.name: p.stat().st_mtime_ns for p in (out / "jobs").glob("*.json")} == before
    # another option is another job: only those run
    s = _json(["batch", fleet / "part1.mcap", "-o", out, "--workers", "1", "--commands",
               "calibrate-direct,datasheet", "--calibrate-args", CALIBRATE,
               "--datasheet-args", "--frequencies 0.1 --amplitudes 0.5 --preloads 2",
               "--no-fleet-report"])
    assert s["reused"] == 1 and s["ran"] == 1 and s["workers"] == 1


def _job_files(out):
    return {p.name: p.stat().st_mtime_ns for p in (out / "jobs").glob("*.json")}


def test_a_worker_killed_mid_job_leaves_the_table_complete(batch, fleet, tmp_path):
    """`--scheduler` on a cluster of the test's own; one worker SIGKILLed while it runs a
    diagnosis: the scheduler gives the job to a worker again, the table has every job once,
    and the killed job's figures are those of the undisturbed batch."""
    import logging

    from distributed import Client, LocalCluster

    out, ref = tmp_path / "out", batch[0]
    killed = {}
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                           dashboard_address=None, host="127.0.0.1", silence_logs=logging.ERROR)
    try:
        with Client(cluster) as client:
            def kill_one():
                deadline = time.monotonic() + 300
                while time.monotonic() < deadline:
                    busy = {w: ks for w, ks in client.processing().items()
                            if any(k.startswith("diagnose-") for k in ks)}
                    if busy:
                        time.sleep(0.5)         # inside the job, not before it
                        worker, keys = next(iter(busy.items()))
                        pid = client.run(os.getpid, workers=[worker])[worker]
                        os.kill(pid, signal.SIGKILL)
                        killed.update(pid=pid, keys=list(keys))
                        return
                    time.sleep(0.05)

            thread = threading.Thread(target=kill_one, daemon=True)
            thread.start()
            s = _json(["batch", fleet, "-o", out, "--scheduler", cluster.scheduler_address,
                       "--commands", "diagnose"])
            thread.join(timeout=10)
            client.wait_for_workers(2, timeout=120)             # the nanny's new worker
            pids = set(client.run(os.getpid).values())
    finally:
        cluster.close()
    assert killed, "no worker was busy with a diagnosis"
    assert killed["pid"] not in pids and len(pids) == 2        # the nanny started another
    rows = _rows(out)
    assert s["jobs"] == len(rows) == 5 and s["lost"] == 0 and s["ran"] == 5
    assert len({r["key"] for r in rows}) == 5
    assert [r["status"] for r in rows] == ["ok"] * 4 + ["error"]
    for r in rows:
        got = json.loads(json.dumps(_stored(out, r["key"])).replace(str(out), str(ref)))
        assert _drop_times(got) == _drop_times(_stored(ref, r["key"]))
    assert set(killed["keys"]) <= {r["key"] for r in rows}


def test_a_restart_after_sigint_does_not_redo_finished_jobs(fleet, tmp_path, processes):
    out = tmp_path / "out"
    argv = ["batch", str(fleet), "-o", str(out), "--workers", "1", "--commands",
            "calibrate-paper,calibrate-direct", "--calibrate-args", CALIBRATE]
    # Ctrl-C as a terminal sends it: the default disposition in the child, whatever this
    # process inherited (a suite started in the background ignores SIGINT, and a Python
    # started with SIGINT ignored keeps ignoring it)
    proc = processes.start([*BUSHING, *argv], cwd=ROOT,
                           preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None:
        # 3: the corrupt log's two error rows are stored at once, before any worker has run
        # a job; the third is a calibration done, the cluster up and busy with the others
        if (out / "jobs").is_dir() and len(_job_files(out)) >= 3:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)                 # Ctrl-C: the batch and its cluster
    proc.wait(timeout=120)
    assert proc.returncode == 130, proc.stderr.read()[-2000:]
    done = _job_files(out)
    assert 3 <= len(done) < 10
    s = _json(argv)
    assert s["reused"] == len(done) and s["ran"] == 10 - len(done) and s["lost"] == 0
    after = _job_files(out)
    assert {k: after[k] for k in done} == done           # not written again
    rows = _rows(out)
    assert len({r["key"] for r in rows}) == len(rows) == 10
    assert [r["status"] for r in rows] == ["ok"] * 8 + ["error"] * 2


@pytest.mark.parametrize("more, says", [
    ([], "give the logs"),
    (["{fleet}", "--commands", "calibrate,diagnose"], "--commands: 'calibrate' is not one of"),
    (["{fleet}", "--calibrate-args=--output=x.yaml --report r"],
     "--calibrate-args: --output is set by the batch"),
    (["{fleet}", "--calibrate-args", "--max-modes nan"],
     "--calibrate-args: bushing calibrate: error: argument --max-modes"),
    (["{fleet}", "--diagnose-args", "'unclosed"], "--diagnose-args: No closing quotation"),
    (["{fleet}", "--commands", "validate", "--model", "paper"],
     "--commands validate: needs a model: calibrate-paper in --commands"),
    (["{fleet}", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "--workers: a local"),
    (["{fleet}/nothing*.mcap"], "the pattern matches no log"),
])
def test_bad_batch_options_are_one_line_before_any_cluster(fleet, tmp_path, capsys, more,
                                                           says):
    argv = ["batch", "-o", str(tmp_path / "o")] + [m.replace("{fleet}", str(fleet))
                                                   for m in more]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and says in err, err
    assert not (tmp_path / "o" / "jobs").exists()


def test_a_manifest_gives_fit_tests_and_a_held_out_error(fleet, tmp_path):
    """part1 through a manifest (';' separated, relative path, an extra column): calibrate
    fits the Table-1 tests only, validate scores the others as held-out — the figures of
    `validate --params <that file>` on its own, and the extra column is in the table."""
    from bushing_ros.logs import read_logs

    ids = [t.id for t in read_logs([fleet / "part1.mcap"]).tests]
    fit = [i for i in ids if i.startswith("T1_")]
    assert 0 < len(fit) < len(ids)
    m = tmp_path / "week.csv"
    m.write_text("log;part_id;fit_tests;operator\n"
                 f"{fleet / 'part1.mcap'};A-17;{' '.join(fit)};Jo\n")
    out = tmp_path / "out"
    s = _json(["batch", "--manifest", m, "-o", out, "--workers", "1", "--commands",
               "calibrate-direct,validate", "--calibrate-args", CALIBRATE,
               "--no-fleet-report"])
    assert s["ok"] == 2
    rows = {r["command"]: r for r in _rows(out)}
    assert rows["validate"]["part_id"] == "A-17" and rows["validate"]["manifest.operator"] == "Jo"
    params = out / "A-17" / "calibrate-direct" / "params.yaml"
    assert rows["calibrate-direct"]["output_dir"] == str(params.parent)
    assert [rows["calibrate-direct"][f"tests_used.{k}"] for k in range(len(fit))] == fit
    single = _json(["validate", fleet / "part1.mcap", "--params", params])
    assert single["heldout_error_pct"] is not None
    assert float(rows["validate"]["heldout_error_pct"]) == single["heldout_error_pct"]
    assert _drop_times(_stored(out, rows["validate"]["key"])["summary"]) == _drop_times(single)


def test_what_a_job_said_reaches_the_table_and_a_recovered_log_is_flagged(tmp_path):
    """A log cut in half as a crashed recording leaves it: the reader recovers what it can and
    says so; that note is a column of the row (`recovered`, `notes`, `notes_count`) and the
    fleet report counts and lists the recovered log."""
    from bushing_ros.cli.batch_jobs import job_notes

    d = tmp_path / "fleet"
    d.mkdir()
    _synth(d / "whole.mcap", 7)
    raw = (d / "whole.mcap").read_bytes()
    (d / "cut.mcap").write_bytes(raw[: len(raw) // 2])
    for t in d.glob("*.truth.yaml"):
        t.unlink()
    out = tmp_path / "out"
    s = _json(["batch", d, "-o", out, "--workers", "1", "--commands", "calibrate-direct",
               "--calibrate-args", CALIBRATE])
    rows = {r["part_id"]: r for r in _rows(out)}
    assert s["ok"] == 2 and rows["cut"]["status"] == "ok"
    assert rows["cut"]["recovered"] == "true" and rows["whole"]["recovered"] == "false"
    notes = rows["cut"]["notes"].split(" | ")
    assert int(rows["cut"]["notes_count"]) == len(notes)
    assert any(n.startswith("note: recovered ") and "from an unfinished file" in n
               for n in notes)
    md = (out / "fleet" / "report.md").read_text()
    assert "## Recovered logs" in md and "| cut | calibrate-direct |" in md
    assert "| calibrate-direct | 2 | 0 | 0 | 1 |" in md
    # the notes are the command's own stderr lines, in order, each once
    said = ("bushing calibrate: note: a\nfit ...\nbushing calibrate: warning: b\n"
            "bushing calibrate: note: a\n")
    assert job_notes(said) == ["note: a", "warning: b"]


def test_identical_parts_are_not_flagged_and_a_changed_part_is(tmp_path):
    """Six Table-2 parts that differ only in their load cell's noise seed (their fitted time
    constants and coefficients trade off from seed to seed) and one with a d^5 elastic term:
    none of the six is flagged on any command; the changed part is, on its behaviour (the
    data sheet, with its own uncertainty) and on its errors, and never on a fitted
    parameter. The 1 Hz cell lies above the parts' fastest test: shown, not judged."""
    d = tmp_path / "fleet"
    d.mkdir()
    for s in range(11, 17):
        _synth(d / f"same{s}.mcap", s)
    _synth(d / "d5.mcap", 7, "--effect", "elastic_nonlinearity")
    for t in d.glob("*.truth.yaml"):
        t.unlink()
    out = tmp_path / "out"
    s = _json(["batch", d, "-o", out, "--workers", "2", "--commands",
               "calibrate-paper,calibrate-direct,validate,datasheet",
               "--datasheet-args", DATASHEET, "--calibrate-args", CALIBRATE])
    assert s["ok"] == 28
    assert {o["part_id"] for o in s["outliers"]} == {"d5"}
    assert {o["command"] for o in s["outliers"]} == {
        "calibrate-paper", "calibrate-direct", "validate", "datasheet"}
    assert not any(o["column"].startswith("fitted.") for o in s["outliers"])
    sheet = [o for o in s["outliers"] if o["command"] == "datasheet"]
    assert sheet and all(o["column"].startswith(("cell.f0.1Hz", "cell.ramp_")) and o["u"] > 0
                         and abs(o["value"] - o["median"]) > 3.5 * o["u"] for o in sheet)
    # its force on the standard ramp-and-hold (Table 1's 8 mm step) is judged too
    assert any(o["column"] == "cell.ramp_d8mm_1s.held_force_N" for o in sheet)
    rows = _rows(out)
    assert {r["cell.f1Hz_A0.5mm_d02mm.in_calibrated_range"] for r in rows
            if r["command"] == "datasheet"} == {"false"}
    md = (out / "fleet" / "report.md").read_text()
    assert "| datasheet | cell.f0.1Hz_A0.5mm_d02mm.K_abs_N_per_mm | behaviour |" in md
    assert "| calibrate-direct | fitted.d.g_inf | shown |" in md
