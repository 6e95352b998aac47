"""Records as labs make them: rosbag2 bag directories (ours and laid out as rosbag2 lays them
out), files written by the official mcap writer with rosbag2's keys, topics chosen by type,
history across files (from_rest / --chain), bad stamps, mixed-rate records, test tables."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import CONTRACT_CHECKER
from mcap.reader import make_reader
from mcap.writer import Writer
from mcap_ros2._dynamic import serialize_dynamic
from mixed_rate import mixed_rate

from bushing_ros.errors import BadInput
from bushing_ros.logs import read_logs
from bushing_ros.logs.bag_dirs import read_bag, write_bag
from bushing_ros.logs.campaign_layout import qos_yaml
from bushing_ros.logs.mcap_io import read_campaign, write_campaign_file
from bushing_ros.logs.msgdefs import full_text, type_hash
from bushing_ros.model import paper_model
from bushing_ros.rig.config import RigConfig
from bushing_ros.rig.program import load_program
from bushing_ros.rig.runner import simulate_campaign

ROOT = Path(__file__).resolve().parent.parent
JS, WS = "sensor_msgs/msg/JointState", "geometry_msgs/msg/WrenchStamped"


@pytest.fixture(scope="module")
def smoke():
    rig = RigConfig(noise_sigma_N=0.5)
    return simulate_campaign(load_program(ROOT / "config/programs/smoke.yaml"), paper_model(),
                             rig, seed=5)


def _same(a, b):
    assert np.array_equal(a.t_ns, b.t_ns) and np.array_equal(a.d, b.d)
    assert np.array_equal(a.f, b.f)
    assert [t.id for t in a.tests] == [t.id for t in b.tests]
    for x, y in zip(a.tests, b.tests):
        assert (x.kind, x.start_ns, x.end_ns) == (y.kind, y.start_ns, y.end_ns)
        assert x.meta == y.meta


def test_bag_dir_of_three_split_files_is_one_record(tmp_path, smoke):
    c = smoke.to_campaign()
    one = tmp_path / "one.mcap"
    write_campaign_file(one, c, windows=smoke.windows, meta=smoke.campaign_meta())
    files = write_bag(tmp_path / "bag", c, smoke.windows, split_tests=1,
                      meta=smoke.campaign_meta())
    assert [f.name for f in files] == ["bag_0.mcap", "bag_1.mcap", "bag_2.mcap"]
    whole = read_campaign(one)
    bag = read_logs(tmp_path / "bag")
    _same(bag, whole)
    assert bag.from_rest == [0]          # split boundaries are not rests
    assert read_logs(tmp_path / "bag" / "metadata.yaml").t_ns.size == whole.t_ns.size
    # metadata.yaml as rosbag2 (Jazzy) writes it
    info = yaml.safe_load((tmp_path / "bag/metadata.yaml").read_text())[
        "rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == [f.name for f in files]
    assert sum(f["message_count"] for f in info["files"]) == info["message_count"]
    assert info["files"][0]["starting_time"]["nanoseconds_since_epoch"] == int(c.t_ns[0])
    for f in files:  # every split file keeps the shared contract
        out = subprocess.run([sys.executable, str(CONTRACT_CHECKER), str(f)],
                             capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stdout + out.stderr
        with open(f, "rb") as fh:
            for ch in make_reader(fh).get_summary().channels.values():
                assert ch.metadata["topic_type_hash"].startswith("RIHS01_")
                assert "type_description_hash" not in ch.metadata
    # a split file alone: its samples, tests that do not run past it, a note for the others
    alone = read_campaign(files[1])
    assert [t.id for t in alone.tests] == ["tri_neg"]
    assert alone.tests[0].start_ns == whole.test("tri_neg").start_ns
    # files given one by one: separate records, each from rest
    sep = read_logs(files)
    assert sep.from_rest == [0, len(read_campaign(files[0]).t_ns),
                             len(read_campaign(files[0]).t_ns) + len(alone.t_ns)]
    assert read_logs(files, chain=True).from_rest == [0]


def test_split_by_bytes_and_cli(tmp_path):
    out = subprocess.run([sys.executable, "-m", "bushing_ros", "simulate", "--program",
                          str(ROOT / "config/programs/smoke.yaml"), "-o", str(tmp_path / "b"),
                          "--split-bytes", "4096"], capture_output=True, text=True,
                         timeout=120, cwd=str(ROOT))
    assert out.returncode == 0, out.stderr
    files = sorted((tmp_path / "b").glob("*.mcap"))
    assert len(files) >= 3 and "split files" in out.stdout
    c = read_bag(tmp_path / "b")
    assert [t.id for t in c.tests] == ["ramp_4mm", "tri_neg", "sine_pre"]
    assert np.all(np.diff(c.t_ns) == c.t_ns[1] - c.t_ns[0])


def _rosbag2_metadata(files, counts, version=8):
    """metadata.yaml laid out as rosbag2 writes it (rosbag2_storage/yaml.hpp, convert<>
    encode: field order, nesting, `nanoseconds` / `nanoseconds_since_epoch`, topic
    metadata keys, offered_qos_profiles as a string before version 9)."""
    topics = "".join(
        f"    - topic_metadata:\n        name: {name}\n        type: {tname}\n"
        f"        serialization_format: cdr\n        offered_qos_profiles: "
        f"{yaml.safe_dump(qos_yaml(), default_style=chr(34)).strip()}\n"
        f"        type_description_hash: {type_hash(tname)}\n      message_count: {n}\n"
        for name, tname, n in counts)
    per_file = "".join(
        f"    - path: {f}\n      starting_time:\n        nanoseconds_since_epoch: {t0}\n"
        f"      duration:\n        nanoseconds: {dur}\n      message_count: {n}\n"
        for f, t0, dur, n in files)
    return ("rosbag2_bagfile_information:\n"
            f"  version: {version}\n  storage_identifier: mcap\n"
            "  duration:\n    nanoseconds: 1\n"
            "  starting_time:\n    nanoseconds_since_epoch: 1700000000000000000\n"
            f"  message_count: {sum(n for *_, n in files)}\n"
            f"  topics_with_message_count:\n{topics}"
            "  compression_format: \"\"\n  compression_mode: \"\"\n"
            "  relative_file_paths:\n" + "".join(f"    - {f}\n" for f, *_ in files) +
            f"  files:\n{per_file}  custom_data: ~\n  ros_distro: humble\n")


def _foreign(path, t_ns, d, f, d_topic="joint_states", f_topic="/load_cell/wrench",
             extra=()):
    """An MCAP as `ros2 bag record` writes it, with the official writer: no project
    metadata, rosbag2's channel keys, other topic names."""
    w = Writer(str(path))
    w.start(profile="ros2", library="rosbag2")
    enc, ids = {}, {}
    for topic, tname in ((d_topic, JS), (f_topic, WS)) + tuple(extra):
        sid = w.register_schema(tname, "ros2msg", full_text(tname).encode())
        enc[topic] = serialize_dynamic(tname, full_text(tname))[tname]
        ids[topic] = w.register_channel(topic, "cdr", sid, {
            "offered_qos_profiles": qos_yaml(), "topic_type_hash": type_hash(tname)})
    for t, x, y in zip(t_ns.tolist(), d.tolist(), f.tolist()):
        st = {"sec": t // 10**9, "nanosec": t % 10**9}
        w.add_message(ids[d_topic], t, enc[d_topic]({
            "header": {"stamp": st, "frame_id": "rig"}, "name": ["axial"], "position": [x],
            "velocity": [], "effort": []}), t)
        w.add_message(ids[f_topic], t, enc[f_topic]({
            "header": {"stamp": st, "frame_id": "load_cell"},
            "wrench": {"force": {"x": y, "y": 0.0, "z": 0.0},
                       "torque": {"x": 0.0, "y": 0.0, "z": 0.0}}}), t)
    w.finish()


def test_rosbag2_layout_official_writer_topics_by_type(tmp_path, smoke):
    c = smoke.to_campaign()
    t0 = 1_700_000_000_000_000_000
    t = c.t_ns + t0
    bag = tmp_path / "rosbag2_2026_12_16-10_00_00"
    bag.mkdir()
    cut = [0, len(t) // 3, 2 * len(t) // 3, len(t)]
    rows = []
    for k in range(3):
        name = f"{bag.name}_{k}.mcap"
        sl = slice(cut[k], cut[k + 1])
        _foreign(bag / name, t[sl], c.d[sl], c.f[sl])
        rows.append((name, int(t[sl][0]), int(t[sl][-1] - t[sl][0]), 2 * (cut[k + 1] - cut[k])))
    (bag / "metadata.yaml").write_text(_rosbag2_metadata(
        rows, [("joint_states", JS, len(t)), ("/load_cell/wrench", WS, len(t))]))
    got = read_logs(bag)
    assert np.array_equal(got.t_ns, t) and np.array_equal(got.f, c.f)
    assert np.array_equal(got.d, c.d) and got.from_rest == [0]
    assert any("the only JointState topic" in n for n in got.notes)
    # recognition from the signal: the same tests as the generator's table, one record
    assert [x.kind for x in got.tests] == ["ramp_hold", "triangle", "sine"]
    assert [x.start_ns - t0 for x in got.tests] == [w.start_ns for w in smoke.windows]
    # named topics with or without the slash
    named = read_logs(bag, displacement_topic="/joint_states", force_topic="load_cell/wrench")
    assert np.array_equal(named.f, got.f)
    # a metadata.yaml naming a missing file says which
    (bag / rows[1][0]).rename(bag / "moved.mcap")
    with pytest.raises(BadInput, match=f"{rows[1][0]} is missing from"):
        read_logs(bag)


def test_ambiguous_topics_listed(tmp_path):
    t = np.arange(50, dtype=np.int64) * 10_000_000
    p = tmp_path / "two.mcap"
    _foreign(p, t, np.zeros(50), np.ones(50), extra=(("/wrench_b", WS),))
    with pytest.raises(BadInput, match=r"2 WrenchStamped topics could be the force "
                                       r"\(/load_cell/wrench, /wrench_b\): choose one with "
                                       r"--force-topic") as err:
        read_campaign(p)
    assert "\n" not in str(err.value)
    assert len(read_campaign(p, force_topic="/load_cell/wrench").t_ns) == 50


def test_bad_stamps_refused_or_dropped_naming_the_place(tmp_path):
    t = np.arange(100, dtype=np.int64) * 10_000_000
    d, f = np.linspace(0, 1e-3, 100), np.arange(100.0)

    def write(name, tt, dd, ff):
        p = tmp_path / name
        _foreign(p, tt, dd, ff)
        return p

    back = t.copy()
    back[40] = back[38]
    with pytest.raises(BadInput, match=r"back.mcap: joint_states: stamps go backwards at "
                                       r"sample 40 \(t = 0.38 s\)"):
        read_campaign(write("back.mcap", back, d, f))
    rep_t = np.insert(t, 30, t[30])
    rep = read_campaign(write("rep.mcap", rep_t, np.insert(d, 30, d[30]),
                              np.insert(f, 30, f[30])))
    assert np.array_equal(rep.t_ns, t) and np.array_equal(rep.f, f)
    assert any("1 exact repeat(s)" in n for n in rep.notes)
    with pytest.raises(BadInput, match="two different samples at one stamp, sample 31"):
        read_campaign(write("conf.mcap", rep_t, np.insert(d, 30, d[30]),
                            np.insert(f, 30, -1.0)))
    jump = t.copy()
    jump[60:] += 2 * 3600 * 10**9
    with pytest.raises(BadInput, match=r"jump.mcap: joint_states: stamps jump by 7200.* at "
                                       r"sample 60.*--max-gap 3600"):
        read_campaign(write("jump.mcap", jump, d, f))
    assert len(read_campaign(tmp_path / "jump.mcap", max_gap_s=8000).t_ns) == 100
    csv = tmp_path / "back.csv"
    csv.write_text("time_s,displacement_m,force_N\n0,0,0\n1,0,1\n0.5,0,2\n")
    with pytest.raises(BadInput, match=r"back.csv: line 4 .t = 0.5 s.: |back.csv: stamps go "
                                       r"backwards at line 4"):
        read_logs(csv)


def test_csv_tests_restarting_time_start_from_rest_unless_chained(tmp_path):
    p = tmp_path / "runs.csv"
    p.write_text("time_s,displacement_m,force_N,test_id\n0,0,0,r1\n1,0.001,1,r1\n2,0,0,r1\n"
                 "0,0,0,r2\n1,-0.001,-1,r2\n2,0,0,r2\n")
    c = read_logs(p)
    assert c.from_rest == [0, 3] and np.all(np.diff(c.t_ns) > 0)
    assert read_logs(p, chain=True).from_rest == [0]
    # a continuous record (time goes on across groups) carries its history
    q = tmp_path / "cont.csv"
    q.write_text("time_s,displacement_m,force_N,test_id\n0,0,0,r1\n1,0.001,1,r1\n2,0,0,\n"
                 "3,0,0,r2\n4,-0.001,-1,r2\n")
    assert read_logs(q).from_rest == [0]


def test_mixed_rate_record_keeps_every_stamp(tmp_path, smoke):
    c = smoke.to_campaign()
    m = mixed_rate(c, smoke.windows, rest_rate_hz=1.0)
    assert len(m.t_ns) < len(c.t_ns)
    p = tmp_path / "mixed.mcap"
    write_campaign_file(p, m, windows=smoke.windows)
    got = read_logs(p)
    assert np.array_equal(got.t_ns, m.t_ns) and np.array_equal(got.f, m.f)
    steps = np.unique(np.diff(got.t_ns))
    assert steps.min() == 50_000_000 and steps.max() > 500_000_000   # 20 Hz tests, 1 Hz rests
    for a, b in zip(got.tests, c.tests):
        assert np.array_equal(a.t_ns, b.t_ns) and np.array_equal(a.f, b.f)
    # and without test records, the tests are found at their own stamps
    q = tmp_path / "mixed_bare.mcap"
    write_campaign_file(q, m, windows=[])
    bare = read_logs(q)
    assert [x.kind for x in bare.tests] == [w.kind for w in smoke.windows]
    assert [x.start_ns for x in bare.tests] == [w.start_ns for w in smoke.windows]


def test_test_table_overrides_recognition(tmp_path, smoke):
    c = smoke.to_campaign()
    p = tmp_path / "bare.mcap"
    write_campaign_file(p, c, windows=[])
    w = smoke.windows
    table = tmp_path / "plan.csv"
    table.write_text("id,kind,start_ns,end_ns,amplitude_m\n"
                     f"up,ramp_hold,{w[0].start_ns},{w[0].end_ns},0.004\n"
                     f"tri,triangle,{w[1].start_ns},{w[1].end_ns},\n")
    got = read_logs(p, tests=table)
    assert [x.id for x in got.tests] == ["up", "tri"]
    assert got.tests[0].meta["rise_time_s"] == pytest.approx(1.0)   # filled from the signal
    assert got.tests[1].meta["rate_m_per_s"] == pytest.approx(w[1].meta["rate_m_per_s"])
    assert got.tests[1].start_ns == w[1].start_ns and got.tests[1].end_ns == w[1].end_ns
    ytab = tmp_path / "plan.yaml"
    ytab.write_text(yaml.safe_dump({"tests": [
        {"id": "s", "kind": "sine", "start_s": w[2].start_ns * 1e-9,
         "end_s": w[2].end_ns * 1e-9, "frequency_hz": 0.5}]}))
    s = read_logs(p, tests=ytab).tests[0]
    assert s.meta["frequency_hz"] == 0.5 and s.meta["sine_start_s"] == pytest.approx(3.0)
    bad = tmp_path / "bad.csv"
    bad.write_text("id,kind,start_s,end_s\nx,ramp_hold,5000,6000\n")
    with pytest.raises(BadInput, match="bad.csv: test x: fewer than 2 samples"):
        read_logs(p, tests=bad)
    bad.write_text("id,kind,start\nx,ramp_hold,1\n")
    with pytest.raises(BadInput, match="line 2: fields 'start_s'/'end_s'"):
        read_logs(p, tests=bad)


def _bag(tmp_path, smoke, name="b"):
    root = tmp_path / name
    write_bag(root, smoke.to_campaign(), smoke.windows, split_tests=1)
    return root


@pytest.mark.parametrize("edit,match", [
    (lambda s: s.replace("version: 9", "version: 12"), r"field 'version': 12"),
    (lambda s: s.replace("storage_identifier: mcap", "storage_identifier: sqlite3"),
     r"'relative_file_paths\[0\]': 'b_0.mcap' is not a .db3 file"),
    (lambda s: s.replace("storage_identifier: mcap", "storage_identifier: hdf5"),
     r"'storage_identifier': 'hdf5'; read: mcap, sqlite3"),
    (lambda s: s.replace("- b_1.mcap", "- ../b_1.mcap", 1), r"not a path inside"),
    (lambda s: s.replace("compression_mode: ''", "compression_mode: FILE"),
     r"field 'compression_format': '': only zstd"),
    (lambda s: s.replace("compression_mode: ''", "compression_mode: FILE").replace(
        "compression_format: ''", "compression_format: zstd"),
     r"'b_0.mcap' is not a .mcap.zstd file"),
    (lambda s: s.replace("compression_mode: ''", "compression_mode: sometimes"),
     r"field 'compression_mode': 'sometimes'"),
    (lambda s: "rosbag2_bagfile_information: [1, 2", r"not valid YAML"),
    (lambda s: "other: 1\n", r"'rosbag2_bagfile_information': missing"),
])
def test_bad_bag_directories_one_line(tmp_path, smoke, edit, match):
    root = _bag(tmp_path, smoke)
    meta = root / "metadata.yaml"
    meta.write_text(edit(meta.read_text()))
    with pytest.raises(BadInput, match=match) as err:
        read_logs(root)
    assert "\n" not in str(err.value) and "metadata.yaml" in str(err.value)


def test_bag_without_metadata_and_stamps_across_splits(tmp_path, smoke):
    root = _bag(tmp_path, smoke)
    whole = read_logs(root)
    (root / "metadata.yaml").unlink()
    got = read_logs(root)
    assert np.array_equal(got.t_ns, whole.t_ns) and "order of their split index" in got.notes[0]
    # metadata.yaml that lists the splits in the wrong order: the second file goes back in
    # time, named with its own sample index
    names = [p.name for p in sorted(root.glob("*.mcap"))]
    (root / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: mcap\n"
        "  relative_file_paths:\n" + "".join(f"  - {n}\n" for n in (names[1], names[0],
                                                                     names[2])))
    with pytest.raises(BadInput, match=rf"{names[0]}: /displacement: stamps go backwards at "
                                       r"sample 0 "):
        read_logs(root)


def test_cli_notes_from_rest_and_chain(tmp_path, smoke, capsys):
    from bushing_ros.cli import main
    from bushing_ros.paths import default_params

    files = write_bag(tmp_path / "s", smoke.to_campaign(), smoke.windows, split_tests=1)
    cmd = ["validate", "--params", str(default_params())]
    assert main(cmd + [str(f) for f in files]) == 0
    err = capsys.readouterr().err
    assert "2 record(s) after the first start from rest" in err
    assert main(cmd + [str(f) for f in files] + ["--chain"]) == 0
    err = capsys.readouterr().err
    assert "start from rest" not in err
    assert main(cmd + [str(files[0]), "--max-gap", "0.01"]) == 2
    assert "over --max-gap 0.01 s" in capsys.readouterr().err


def test_channel_type_hash_keys_old_and_new(tmp_path):
    """rosbag2 writes `topic_type_hash`; older writers `type_description_hash`. Either is
    read; a hash that is not the standard type's is said (the file's own schema decodes)."""
    t = np.arange(20, dtype=np.int64) * 10_000_000
    for key in ("topic_type_hash", "type_description_hash"):
        for value, noted in ((type_hash(WS), False), ("RIHS01_" + "0" * 64, True)):
            p = tmp_path / f"{key}_{noted}.mcap"
            w = Writer(str(p))
            w.start(profile="ros2", library="x")
            ids = {}
            for topic, tname in (("/displacement", JS), ("/force", WS)):
                sid = w.register_schema(tname, "ros2msg", full_text(tname).encode())
                meta = {"offered_qos_profiles": qos_yaml()}
                meta[key] = value if tname == WS else type_hash(JS)
                ids[topic] = (w.register_channel(topic, "cdr", sid, meta),
                              serialize_dynamic(tname, full_text(tname))[tname])
            for x in t.tolist():
                st = {"sec": 0, "nanosec": x}
                cid, enc = ids["/displacement"]
                w.add_message(cid, x, enc({"header": {"stamp": st, "frame_id": ""},
                                           "name": ["axial"], "position": [0.0],
                                           "velocity": [], "effort": []}), x)
                cid, enc = ids["/force"]
                w.add_message(cid, x, enc({"header": {"stamp": st, "frame_id": ""},
                                           "wrench": {"force": {"x": 1.0, "y": 0.0, "z": 0.0},
                                                      "torque": {"x": 0.0, "y": 0.0,
                                                                 "z": 0.0}}}), x)
            w.finish()
            c = read_campaign(p)
            assert len(c.t_ns) == 20
            assert any("type hash" in n for n in c.notes) == noted, (key, value)


def test_tests_option_is_a_table_or_calibrate_ids(tmp_path):
    from argparse import Namespace

    from bushing_ros.cli.log_input import _table_of, test_selection

    table = tmp_path / "plan.yaml"
    table.write_text("[]\n")
    cal = Namespace(command="calibrate", tests="d4mm_T8s, d5mm_T8s")
    assert test_selection(cal) == {"d4mm_T8s", "d5mm_T8s"} and _table_of(cal) is None
    cal.tests = str(table)
    assert test_selection(cal) is None and _table_of(cal) == str(table)
    val = Namespace(command="validate", tests=str(table))
    assert _table_of(val) == str(table)
    with pytest.raises(BadInput, match="plan.yaml: expected a list of tests|has no tests"):
        from bushing_ros.logs.sidecar import read_table

        read_table(table)


def test_bag_with_an_unfinished_split_file(tmp_path, smoke):
    root = _bag(tmp_path, smoke)
    whole = read_logs(root)
    last = root / "b_2.mcap"
    data = last.read_bytes()
    last.write_bytes(data[:len(data) // 2])       # the recorder killed: its last file cut
    got = read_logs(root)
    assert got.recovered and len(read_logs(root / "b_0.mcap").t_ns) < len(got.t_ns)
    assert np.array_equal(got.t_ns, whole.t_ns[:len(got.t_ns)])
    mid = root / "b_1.mcap"
    data = mid.read_bytes()
    mid.write_bytes(data[:len(data) // 2])        # a hole in the middle: refused
    with pytest.raises(BadInput, match=r"b_1.mcap: split file 1 of 3 is unfinished"):
        read_logs(root)


def test_test_table_seconds_exact_at_epoch_times(tmp_path):
    """Stamps from a real clock (1.7e9 s): the table's decimal seconds hit the very sample."""
    t0 = 1_700_000_000_123_456_789
    t = t0 + np.arange(600, dtype=np.int64) * 10_000_000
    d = np.zeros(600)
    d[50:151] = np.linspace(0, 1e-3, 101)
    d[151:450] = 1e-3
    p = tmp_path / "epoch.mcap"
    _foreign(p, t, d, np.zeros(600))
    table = tmp_path / "plan.csv"
    table.write_text("id,kind,start_s,end_s\nr,ramp_hold,1700000000.613456789,"
                     "1700000004.613456789\n")
    r = read_logs(p, tests=table).tests[0]
    assert r.start_ns == t[49] and r.end_ns == t[449]
    assert r.meta["rise_time_s"] == pytest.approx(1.0)   # from the signal
