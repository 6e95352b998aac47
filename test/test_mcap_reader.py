"""`logs/mcap_reader` (and `mcap_collect`'s two engines under it): channels as other drivers
publish them (bags by rosbags): force as WrenchStamped, Wrench or Float64, the axis chosen;
displacement as JointState or Float64; headerless messages stamped by the log time, and which
topic and clock was used said on stderr and in --json. Logs written by mcap's Writer as
`ros2 bag record` writes them read as mcap_ros2 reads them; a file cut anywhere recovers what
mcap's StreamReader recovers; a flipped byte ends the read there."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType, Writer
from mcap_ros2._dynamic import serialize_dynamic
from mcap_ros2.decoder import DecoderFactory
from rosbags_bags import write_rosbags
from test_mcap_writer import simulated_smoke_run

from bushing_ros.errors import BadInput
from bushing_ros.logs import read_logs
from bushing_ros.logs.campaign_layout import JOINT_STATE, WRENCH_STAMPED, qos_yaml
from bushing_ros.logs.mcap_io import CampaignWriter, read_campaign
from bushing_ros.logs.msgdefs import full_text

ROOT = Path(__file__).resolve().parent.parent
T0 = 1_700_000_000_000_000_000
N = 800


@pytest.fixture(scope="module")
def samples():
    rng = np.random.default_rng(11)
    t = T0 + np.arange(N, dtype=np.int64) * 10_000_000
    d = 2e-3 * np.sin(np.arange(N) / 30.0)
    f = 250.0 * np.sin(np.arange(N) / 30.0 + 0.2) + rng.normal(0, 0.5, N)
    return t, d, f


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
@pytest.mark.parametrize("d_type,f_type,axis", [
    ("JointState", "WrenchStamped", "z"), ("JointState", "Wrench", "y"),
    ("JointState", "Float64", "x"), ("Float64", "WrenchStamped", "x"),
    ("Float64", "Float64", "x")])
def test_every_message_type_and_axis(tmp_path, samples, storage, d_type, f_type, axis):
    """Headerless messages carry no stamp: logged 2 ms after the sample, they are read at the
    log time (t + 2 ms), the header-stamped ones at their stamp; values exactly as written."""
    t, d, f = samples
    delay = 2_000_000
    root = write_rosbags(tmp_path / "bag", t, d, t, f, storage=storage, d_type=d_type,
                         f_type=f_type, axis=axis, log_delay_ns=delay)
    headerless = {"Float64", "Wrench"}
    if (d_type in headerless) != (f_type in headerless):
        # one channel at its log time, the other at its stamp: two clocks 2 ms apart, each
        # sample at its own stamp; the one force sample past the displacement's span dropped
        got = read_logs(root, force_axis=axis)
        td = t + (delay if d_type in headerless else 0)
        tf = t + (delay if f_type in headerless else 0)
        inside = (tf >= td[0]) & (tf <= td[-1])
        assert np.array_equal(got.t_ns[got.d_measured], td)
        assert np.array_equal(got.d[got.d_measured], d)
        assert np.array_equal(got.t_ns[got.f_measured], tf[inside])
        assert np.array_equal(got.f[got.f_measured], f[inside])
        assert np.isnan(got.f[~got.f_measured]).all() and (~inside).sum() == 1
        assert any("two clocks" in n and "1 /force sample(s) outside" in n for n in got.notes)
        return
    got = read_logs(root, force_axis=axis)
    want_t = t + (delay if d_type in headerless else 0)
    assert np.array_equal(got.t_ns, want_t)
    assert np.array_equal(got.d, d) and np.array_equal(got.f, f)
    ch = got.channels
    assert ch["displacement"]["clock"] == ("log time" if d_type in headerless else
                                           "header stamp")
    assert ch["force"]["type"].endswith(f_type)
    if f_type != "Float64":
        assert ch["force"]["axis"] == axis
    if d_type in headerless:
        assert any("stamped by the log time" in n for n in got.notes)


def test_the_wrong_axis_reads_zero(tmp_path, samples):
    t, d, f = samples
    root = write_rosbags(tmp_path / "bag", t, d, t, f, f_type="Wrench", axis="y")
    assert not read_logs(root, force_axis="x").f.any()
    assert np.array_equal(read_logs(root, force_axis="y").f, f)


def test_a_float64_is_taken_by_name_only(tmp_path, samples):
    t, d, f = samples
    root = write_rosbags(tmp_path / "bag", t, d, t, f, f_type="Float64",
                         f_topic="/load_cell/value")
    with pytest.raises(BadInput, match="no geometry_msgs/msg/WrenchStamped topic for the force"):
        read_logs(root)
    got = read_logs(root, force_topic="load_cell/value")
    assert np.array_equal(got.f, f) and got.channels["force"]["clock"] == "log time"


def test_cli_says_topic_and_clock_on_stderr_and_in_json(tmp_path, samples):
    t, d, f = samples
    root = write_rosbags(tmp_path / "bag", t, d, t, f, f_type="Wrench", axis="z",
                         f_topic="/cell/wrench", d_type="JointState")
    out = subprocess.run([sys.executable, "-m", "bushing_ros", "validate", str(root),
                          "--params", str(ROOT / "config" / "table2_axial.yaml"),
                          "--force-topic", "/cell/wrench", "--force-axis", "z", "--json"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert ("note: force: /cell/wrench (geometry_msgs/msg/Wrench, axis z), stamped by the "
            "log time") in out.stderr
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    assert summary["channels"]["force"] == {"topic": "/cell/wrench",
                                            "type": "geometry_msgs/msg/Wrench",
                                            "clock": "log time", "axis": "z"}
    assert summary["channels"]["displacement"]["clock"] == "header stamp"


@pytest.fixture(scope="module")
def smoke_run():
    return simulated_smoke_run()


def _bag_like(path, rng, n=1500, chunk_size=2000, compression=CompressionType.ZSTD,
              index_types=IndexType.ALL, use_chunking=True):
    """A `ros2 bag record`-like log written by mcap's Writer: JointStates with other joints,
    velocities and changing frame ids, wrenches with changing frame ids, irregular
    interleaving, an unrelated topic."""
    w = Writer(str(path), chunk_size=chunk_size, compression=compression,
               index_types=index_types, use_chunking=use_chunking)
    w.start(profile="ros2", library="bag-like")
    enc, ids = {}, {}
    for topic, tname in (("/joint_states", JOINT_STATE), ("/wrench", WRENCH_STAMPED),
                         ("/other", JOINT_STATE)):
        text = full_text(tname)
        sid = w.register_schema(tname, "ros2msg", text.encode())
        enc[topic] = serialize_dynamic(tname, text)[tname]
        ids[topic] = w.register_channel(topic, "cdr", sid,
                                        {"offered_qos_profiles": qos_yaml()})
    frame = "base"
    for i in range(n):
        t = 10**9 + i * 5_000_000
        stamp = {"sec": t // 10**9, "nanosec": t % 10**9}
        if i % 97 == 0:
            frame = "f" * int(rng.integers(0, 9))
        kind = (i // 300) % 4
        names = [["axial"], ["a", "axial", "b"], ["x"], []][kind]
        pos = list(rng.standard_normal(len(names) or int(i % 600 < 300)))
        if i % 211 == 5:
            pos = []
        js = {"header": {"stamp": stamp, "frame_id": frame}, "name": names, "position": pos,
              "velocity": list(rng.standard_normal(len(pos))) if kind == 1 else [],
              "effort": []}
        if rng.random() < 0.9:
            w.add_message(ids["/joint_states"], t + 777, enc["/joint_states"](js), t)
        if rng.random() < 0.3:
            w.add_message(ids["/other"], t, enc["/other"](js), t)
        if rng.random() < 0.85:
            ws = {"header": {"stamp": stamp, "frame_id": frame if i % 5 else "load_cell"},
                  "wrench": {"force": {"x": float(rng.standard_normal()), "y": 1.0, "z": 2.0},
                             "torque": {"x": 3.0, "y": 4.0, "z": float(i)}}}
            w.add_message(ids["/wrench"], t + 999, enc["/wrench"](ws), t)
    w.finish()


def _reference_pairs(path, joint="axial"):
    """Pairs by stamp from mcap_ros2's decoded messages, first occurrence of each stamp."""
    d, f = {}, {}
    with open(path, "rb") as fh:
        for _, ch, _, m in make_reader(fh, decoder_factories=[DecoderFactory()]) \
                .iter_decoded_messages(topics=["/joint_states", "/wrench"],
                                       log_time_order=False):
            ns = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
            if ch.topic == "/wrench":
                f.setdefault(ns, m.wrench.force.x)
            else:
                names, pos = list(m.name), list(m.position)
                k = names.index(joint) if joint in names else 0
                d.setdefault(ns, float(pos[k if k < len(pos) else 0]) if pos else np.nan)
    t = np.array(sorted(set(d) & set(f)), dtype=np.int64)
    return t, np.array([d[x] for x in t.tolist()]), np.array([f[x] for x in t.tolist()])


@pytest.mark.parametrize("variant", [
    dict(), dict(compression=CompressionType.LZ4, chunk_size=100_000),
    dict(compression=CompressionType.NONE, index_types=IndexType.NONE),
    dict(use_chunking=False)])
def test_reader_on_bag_like_logs_equals_mcap_ros2(tmp_path, variant):
    path = tmp_path / "bag.mcap"
    _bag_like(path, np.random.default_rng(11), **variant)
    t, d, f = _reference_pairs(path)
    for engine in ("fast", "mcap"):
        c = read_campaign(path, displacement_topic="/joint_states", force_topic="/wrench",
                          engine=engine)
        assert c.recovered == "" and c.meta == {}
        assert np.array_equal(c.t_ns, t)
        np.testing.assert_array_equal(c.d, d)  # NaN where a JointState has no position
        assert np.array_equal(c.f, f)


def test_cut_anywhere_recovers_what_mcap_stream_reader_recovers(tmp_path, smoke_run):
    path = tmp_path / "whole.mcap"
    with CampaignWriter(path, command=True, chunk_size=2048) as w:
        w.write_campaign(smoke_run.campaign_meta())
        w.write_arrays(smoke_run.t_ns, smoke_run.d_actual, smoke_run.f_measured,
                       d_command=smoke_run.d_command)
        for win in smoke_run.windows:
            w.write_test(win)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    checked = 0
    for at in np.linspace(9, len(data) - 1, 45).astype(int).tolist():
        cut.write_bytes(data[:at])
        got = []
        for engine in ("fast", "mcap"):
            try:
                got.append(read_campaign(cut, engine=engine))
            except BadInput as exc:
                msg = str(exc)
                got.append(msg[:msg.find("(")] + msg[msg.find(")"):])  # the why may differ
        a, b = got
        if isinstance(a, str) or isinstance(b, str):
            assert a == b, at
            continue
        checked += 1
        # only a cut in the closing magic leaves the footer whole: then both call it complete
        assert bool(a.recovered) == bool(b.recovered) == (at < len(data) - 8)
        assert a.recovered == "" or str(len(a.t_ns)) in a.recovered
        assert np.array_equal(a.t_ns, b.t_ns) and np.array_equal(a.f, b.f), at
        assert np.array_equal(a.d, b.d) and np.array_equal(a.d_command, b.d_command)
        assert [t.id for t in a.tests] == [t.id for t in b.tests]
    assert checked > 30


def test_flipped_byte_in_a_chunk_ends_the_read_there(tmp_path, smoke_run):
    path = tmp_path / "flip.mcap"
    with CampaignWriter(path, chunk_size=4096, engine="fast") as w:
        w.write_arrays(smoke_run.t_ns, smoke_run.d_actual, smoke_run.f_measured)
    data = bytearray(path.read_bytes())
    with open(path, "rb") as fh:
        chunks = make_reader(fh).get_summary().chunk_indexes
    ci = chunks[len(chunks) // 2]
    data[ci.chunk_start_offset + ci.chunk_length - 20] ^= 0x40  # inside the compressed data
    path.write_bytes(bytes(data))
    c = read_campaign(path)
    assert c.recovered and 0 < len(c.t_ns) < len(smoke_run.t_ns)
    assert np.array_equal(c.f, smoke_run.f_measured[:len(c.t_ns)])
    assert c.t_ns[-1] < ci.message_start_time
