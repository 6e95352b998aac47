"""MCAP and CSV logs: the contract read raw with mcap / mcap_ros2, round trips, recovery after
SIGKILL, bad files, CSV variants, tests found from the signal."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from bushing_ros.errors import BadInput
from bushing_ros.logs import read_logs
from bushing_ros.logs.campaign_layout import qos_yaml
from bushing_ros.logs.csv_io import read_csv
from bushing_ros.logs.mcap_io import CampaignWriter, read_campaign, write_campaign_file
from bushing_ros.logs.mcap_writer import _Template
from bushing_ros.logs.msgdefs import full_text
from bushing_ros.model import paper_model
from bushing_ros.rig.config import RigConfig
from bushing_ros.rig.program import load_program
from bushing_ros.rig.runner import simulate_campaign

ROOT = Path(__file__).resolve().parent.parent
from conftest import CONTRACT_CHECKER as CHECKER  # noqa: E402

SHARE = Path(sys.prefix) / "share"


@pytest.fixture(scope="module")
def smoke_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("logs") / "smoke.mcap"
    rig = RigConfig(actuator_natural_frequency_hz=4.0, noise_sigma_N=0.1)
    r = simulate_campaign(load_program(ROOT / "config/programs/smoke.yaml"), paper_model(),
                          rig, seed=3)
    write_campaign_file(path, r.to_campaign(), windows=r.windows, command=True,
                        meta=r.campaign_meta(), clock=True)
    return path, r


def test_raw_contract_profile_schemas_qos_metadata(smoke_log):
    path, r = smoke_log
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        topics = {c.topic: c for c in summary.channels.values()}
        assert set(topics) == {"/displacement", "/displacement_command", "/force", "/clock"}
        for ch in topics.values():
            sc = summary.schemas[ch.schema_id]
            assert ch.message_encoding == "cdr" and sc.encoding == "ros2msg"
            assert yaml.safe_load(ch.metadata["offered_qos_profiles"])[0]["reliability"] == \
                "reliable"
            assert ch.metadata["topic_type_hash"].startswith("RIHS01_")  # rosbag2's key
        js = summary.schemas[topics["/displacement"].schema_id]
        assert js.name == "sensor_msgs/msg/JointState"
        text = js.data.decode()
        # rosbag2's layout, built here independently from the wheel's .msg files
        want = (SHARE / "sensor_msgs/msg/JointState.msg").read_text()
        for dep, f in (("std_msgs/Header", "std_msgs/msg/Header.msg"),
                       ("builtin_interfaces/Time", "builtin_interfaces/msg/Time.msg")):
            want += "\n" + "=" * 80 + "\nMSG: " + dep + "\n" + (SHARE / f).read_text()
        assert text == want
        ws = summary.schemas[topics["/force"].schema_id].data.decode()
        assert [ln for ln in ws.splitlines() if ln.startswith("MSG: ")] == [
            "MSG: geometry_msgs/Wrench", "MSG: geometry_msgs/Vector3", "MSG: std_msgs/Header",
            "MSG: builtin_interfaces/Time"]
        meta = list(reader.iter_metadata())
    tests = [m.metadata for m in meta if m.name == "bushing_ros.test"]
    camp = [m.metadata for m in meta if m.name == "bushing_ros.campaign"]
    assert len(camp) == 1 and camp[0]["program"] == "smoke"
    assert camp[0]["sample_rate_hz"] == "20.0" and camp[0]["seed"] == "3"
    assert [t["id"] for t in tests] == ["ramp_4mm", "tri_neg", "sine_pre"]
    t0 = tests[0]
    assert (t0["kind"], t0["amplitude_m"], t0["rise_time_s"], t0["hold_s"], t0["aborted"]) == (
        "ramp_hold", "0.004", "1.0", "4.0", "false")
    assert int(t0["start_ns"]) == r.windows[0].start_ns and int(t0["end_ns"]) == \
        r.windows[0].end_ns
    assert all(isinstance(v, str) for t in tests for v in t.values())


def test_shared_contract_checker_passes(smoke_log):
    out = subprocess.run([sys.executable, str(CHECKER), str(smoke_log[0]),
                          "--require-test-records"], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr


def test_decoded_with_mcap_ros2_equals_the_run(smoke_log):
    path, r = smoke_log
    got = {"/displacement": [], "/force": [], "/displacement_command": [], "/clock": []}
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _, ch, msg, dec in reader.iter_decoded_messages():
            if ch.topic == "/clock":
                stamp = dec.clock
                got["/clock"].append(stamp.sec * 10**9 + stamp.nanosec)
                continue
            ns = dec.header.stamp.sec * 10**9 + dec.header.stamp.nanosec
            assert msg.log_time == ns == msg.publish_time
            if ch.topic == "/force":
                got["/force"].append((ns, dec.wrench.force.x))
            else:
                assert list(dec.name) == ["axial"]
                got[ch.topic].append((ns, dec.position[0]))
    t_ns, d = np.array(got["/displacement"]).T
    assert np.array_equal(t_ns.astype(np.int64), r.t_ns)
    assert np.array_equal(d, r.d_actual)
    assert np.array_equal(np.array(got["/force"])[:, 1], r.f_measured)
    assert np.array_equal(np.array(got["/displacement_command"])[:, 1], r.d_command)
    assert np.array_equal(np.array(got["/clock"]), r.t_ns)


def test_round_trip_with_our_reader(smoke_log):
    path, r = smoke_log
    c = read_campaign(path)
    assert c.recovered == "" and c.meta["program"] == "smoke"
    assert np.array_equal(c.t_ns, r.t_ns) and np.array_equal(c.f, r.f_measured)
    assert np.array_equal(c.d, r.d_actual) and np.array_equal(c.d_command, r.d_command)
    for t, w in zip(c.tests, r.windows):
        assert (t.id, t.kind, t.start_ns, t.end_ns) == (w.id, w.kind, w.start_ns, w.end_ns)
        assert t.meta == w.meta
        sl = slice(w.start_index, w.end_index + 1)
        assert np.array_equal(t.f, r.f_measured[sl])


def test_bulk_template_is_byte_identical_to_mcap_ros2(tmp_path):
    w = CampaignWriter(tmp_path / "x.mcap", command=True, clock=True)
    rng = np.random.default_rng(1)
    t = np.sort(rng.integers(0, 2**31 * 10**9, 50)).astype(np.int64)
    v = rng.standard_normal(50) * 1e-3
    for topic in ("/displacement", "/displacement_command", "/force", "/clock"):
        tpl = w._template(topic)
        rows = tpl.fill(t, v)
        for i in range(50):
            want = w.encode(topic, int(t[i]), 0.0 if topic == "/clock" else float(v[i]))
            assert rows[i].tobytes() == want
    w.close()
    assert isinstance(tpl, _Template)


def test_per_sample_writer_and_clean_close(tmp_path):
    path = tmp_path / "s.mcap"
    with CampaignWriter(path) as w:
        w.write_campaign({"program": "p", "sample_rate_hz": "10.0"})
        for i in range(25):
            w.write_sample(i * 100_000_000, 1e-3 * i, 2.0 * i)
        w.write_test({"id": "a", "kind": "ramp_hold", "start_ns": "0",
                      "end_ns": "2400000000"})
    c = read_campaign(path)
    assert len(c.t_ns) == 25 and c.recovered == "" and c.tests[0].id == "a"
    assert np.array_equal(c.f, 2.0 * np.arange(25))


_KILL_WRITER = """
import sys, time
from bushing_ros.logs.mcap_io import CampaignWriter
w = CampaignWriter(sys.argv[1], chunk_size=4096)
w.write_campaign({"program": "kill", "sample_rate_hz": "1000.0"})
w.write_test({"id": "t1", "kind": "ramp_hold", "start_ns": "0", "end_ns": "999000000"})
i = 0
while True:
    w.write_sample(i * 1_000_000, 1e-6 * i, 0.5 * i)
    i += 1
    if i == 3000:
        print("ready", flush=True)
    if i > 3000:
        time.sleep(0.0005)
"""


def test_sigkill_mid_campaign_is_recoverable(tmp_path, processes):
    path = tmp_path / "killed.mcap"
    proc = processes.python(["-c", _KILL_WRITER, str(path)], cwd=str(ROOT))
    assert proc.stdout.readline().strip() == "ready"
    time.sleep(0.3)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    c = read_campaign(path)
    n = len(c.t_ns)
    assert n >= 2900 and "recovered" in c.recovered and str(n) in c.recovered
    assert np.array_equal(c.t_ns, np.arange(n, dtype=np.int64) * 1_000_000)
    assert np.array_equal(c.f, 0.5 * np.arange(n))
    assert c.meta["program"] == "kill" and c.tests[0].id == "t1"
    out = subprocess.run([sys.executable, "-m", "bushing_ros", "replay", str(path), "-o",
                          str(tmp_path / "r.mcap"), "--json"], capture_output=True, text=True,
                         cwd=str(ROOT), timeout=120)
    assert out.returncode == 0, out.stderr


@pytest.mark.parametrize("content,match", [
    (b"", "empty"),
    (os.urandom(5000), "not an MCAP"),
    (b"time_s,displacement_m\n", "not an MCAP"),
])
def test_bad_files_one_line(tmp_path, content, match):
    p = tmp_path / "bad.mcap"
    p.write_bytes(content)
    with pytest.raises(BadInput, match=match) as err:
        read_campaign(p)
    assert "\n" not in str(err.value)


def test_truncated_and_garbled_files(tmp_path, smoke_log):
    data = smoke_log[0].read_bytes()
    head = tmp_path / "head.mcap"
    head.write_bytes(data[:40])  # magic + a torn header
    with pytest.raises(BadInput, match="truncated or damaged"):
        read_campaign(head)
    garbled = tmp_path / "garbled.mcap"
    garbled.write_bytes(data[:8] + os.urandom(len(data) - 8))
    with pytest.raises(BadInput):
        read_campaign(garbled)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:len(data) * 2 // 3])
    c = read_campaign(cut)
    assert 0 < len(c.t_ns) < 623 and c.recovered
    with pytest.raises(BadInput, match="cannot read"):
        read_campaign(tmp_path / "nope.mcap")


def test_wrong_schema_and_missing_topic(tmp_path):
    p = tmp_path / "w.mcap"
    with CampaignWriter(p, force_topic="/displacement_x") as w:
        for i in range(3):
            w.write_sample(i, 0.0, 0.0)
    # /force absent: the only WrenchStamped topic is the force; a named topic must exist
    assert len(read_campaign(p).t_ns) == 3
    with pytest.raises(BadInput, match="no topic /force .topics in the file: "
                                       "/displacement, /displacement_x"):
        read_campaign(p, force_topic="/force")
    with pytest.raises(BadInput, match="type sensor_msgs/msg/JointState.*expected "
                                       "geometry_msgs/msg/WrenchStamped"):
        read_campaign(p, force_topic="/displacement")
    c = read_campaign(p, force_topic="/displacement_x")
    assert len(c.t_ns) == 3


def test_pairing_by_stamp_and_tests_from_signal(tmp_path):
    """A `ros2 bag record`-like log: no records, forces for a subset of stamps, out of step."""
    p = tmp_path / "bag.mcap"
    fs, n = 10.0, 400
    t = np.arange(n, dtype=np.int64) * 100_000_000
    d = np.zeros(n)
    d[20:31] = np.linspace(0, 4e-3, 11)
    d[31:120] = 4e-3
    d[120:126] = np.linspace(4e-3, 0, 6)
    d[200:260] = 1e-3 * np.sin(np.linspace(0, 6 * np.pi, 60))
    with CampaignWriter(p) as w:
        for i in range(n):
            w.write_displacement(int(t[i]), float(d[i]))
            if i % 7 != 3:
                w.write_force(int(t[i]), float(i))
    c = read_campaign(p)
    assert c.meta == {} and len(c.t_ns) == sum(1 for i in range(n) if i % 7 != 3)
    assert np.array_equal(c.f, np.flatnonzero(np.arange(n) % 7 != 3).astype(float))
    assert [x.kind for x in c.tests] == ["ramp_hold", "sine"]
    # 3 cycles over 60 samples at 10 Hz (linspace end point: 59 steps for 6 pi)
    assert c.tests[1].meta["frequency_hz"] == pytest.approx(3 / 5.9, rel=0.02)
    ramp = c.tests[0]
    assert ramp.meta["amplitude_m"] == 4e-3
    assert ramp.meta["rise_time_s"] == pytest.approx(1.0, abs=1.5 / fs)
    assert ramp.d[0] == 0.0 and ramp.d[-1] == 4e-3


def test_csv_variants(tmp_path):
    a = tmp_path / "a.csv"
    a.write_text("time_s,displacement_m,force_N\n0,0,0\n0.1,0.001,1.5\n0.2,0.002,3\n")
    c = read_csv(a)
    assert c.tests[0].id == "a" and np.array_equal(c.t_ns, [0, 100_000_000, 200_000_000])
    assert np.array_equal(c.f, [0, 1.5, 3])
    b = tmp_path / "b.csv"
    b.write_bytes("t;x;F;run\n0;0;0;r1\n5;1;2;r1\n0;0;0;r2\n5;-1;-2;r2\n".encode("latin-1"))
    c = read_csv(b, columns="time=t,displacement=x,force=F,test_id=run", units="ms/mm/kN",
                 encoding="latin-1")
    assert [t.id for t in c.tests] == ["r1", "r2"]
    np.testing.assert_allclose(c.tests[1].d, [0, -1e-3])
    np.testing.assert_allclose(c.tests[1].f, [0, -2000.0])
    assert np.all(np.diff(c.t_ns) > 0) and c.tests[0].t_ns[1] == 5_000_000
    assert c.meta["laid_end_to_end"] == 1                  # r2's time restarts
    both = read_logs([a, tmp_path / "a.csv"])
    assert len(both.tests) == 2 and np.all(np.diff(both.t_ns) > 0)
    assert both.meta["laid_end_to_end"] == 1
    # rows without a test id between tests: in the record, not tests; time goes on
    r = tmp_path / "rests.csv"
    r.write_text("time_s,displacement_m,force_N,test_id\n0,0,0.1,\n1,0,0.2,\n2,0.001,5,up\n"
                 "3,0.002,9,up\n4,0,0.3,\n5,0,0.1,\n6,-0.001,-4,down\n7,0,0,down\n")
    with_rests = read_csv(r)
    assert [t.id for t in with_rests.tests] == ["up", "down"] and len(with_rests.t_ns) == 8
    assert with_rests.meta["laid_end_to_end"] == 0
    assert with_rests.tests[1].t_ns[0] == 6_000_000_000
    np.testing.assert_array_equal(with_rests.f, [0.1, 0.2, 5, 9, 0.3, 0.1, -4, 0])
    r.write_text("time_s,displacement_m,force_N,test_id\n0,0,0,a\n1,0,0,b\n2,0,0,a\n")
    with pytest.raises(BadInput, match="test a: its rows are not together"):
        read_csv(r)
    for text, match in [("x,y\n1,2\n", "no column 'time_s'"),
                        ("time_s,displacement_m,force_N\n0,0,0\n1,abc,2\n", "line 3"),
                        ("time_s,displacement_m,force_N\n1,0,0\n0,0,0\n",
                         "stamps go backwards at line 3"),
                        ("", "empty")]:
        bad = tmp_path / "bad.csv"
        bad.write_text(text)
        with pytest.raises(BadInput, match=match):
            read_csv(bad)
    same = read_csv(b, columns="time=t,displacement=x,force=F,test_id=run",
                    units="time=ms, displacement=mm,force=kN", encoding="latin-1")
    assert np.array_equal(same.d, c.d) and np.array_equal(same.f, c.f)
    assert np.array_equal(same.t_ns, c.t_ns)
    with pytest.raises(BadInput, match="unknown unit"):
        read_csv(a, units="furlong")
    with pytest.raises(BadInput, match="force='mm' is not a known force unit"):
        read_csv(a, units="force=mm")
    with pytest.raises(BadInput, match="unknown log format"):
        read_logs([tmp_path / "x.json"])


def test_qos_yaml_parses_as_rosbag2_form():
    q = yaml.safe_load(qos_yaml())[0]
    assert q["history"] == "keep_last" and q["durability"] == "volatile"
    assert q["deadline"] == {"sec": 9223372036, "nsec": 854775807}
    assert full_text("rosgraph_msgs/msg/Clock").count("MSG: ") == 1
