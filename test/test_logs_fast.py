"""The fast MCAP path against the mcap libraries: our writer's bytes equal mcap's Writer's,
files from either are read field by field the same by mcap_ros2 and by our reader, the
fixed-layout decoder falls back to mcap_ros2 for messages of other layouts, and a file cut
anywhere recovers what mcap's own StreamReader recovers."""

import io
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType, Writer
from mcap_ros2._dynamic import serialize_dynamic
from mcap_ros2.decoder import DecoderFactory

from bushing_ros.errors import BadInput
from bushing_ros.logs import cdr_fast
from bushing_ros.logs.campaign_layout import JOINT_STATE, WRENCH_STAMPED, qos_yaml
from bushing_ros.logs.mcap_chunk_writer import ChunkWriter
from bushing_ros.logs.mcap_io import CampaignWriter, read_campaign, write_campaign_file
from bushing_ros.logs.msgdefs import full_text
from bushing_ros.model import paper_model
from bushing_ros.rig.config import RigConfig
from bushing_ros.rig.program import load_program
from bushing_ros.rig.runner import simulate_campaign

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def smoke_run():
    rig = RigConfig(actuator_natural_frequency_hz=4.0, noise_sigma_N=0.1)
    return simulate_campaign(load_program(ROOT / "config/programs/smoke.yaml"), paper_model(),
                             rig, seed=5)


def _write_both(tmp_path, run, **kw):
    paths = []
    for engine in ("fast", "mcap"):
        p = tmp_path / f"{engine}.mcap"
        write_campaign_file(p, run.to_campaign(), windows=run.windows, command=True,
                            meta=run.campaign_meta(), engine=engine, **kw)
        paths.append(p)
    return paths


def test_campaign_bytes_equal_mcap_writer(tmp_path, smoke_run):
    """Bulk path with /clock, command and an extra force topic: same file as mcap's Writer."""
    fast, ref = _write_both(tmp_path, smoke_run, clock=True,
                            extra_forces={"/force_recorded": smoke_run.f_measured * 2})
    assert fast.read_bytes() == ref.read_bytes()


def test_per_sample_and_bulk_mixed_bytes_equal(tmp_path):
    out = []
    for engine in ("fast", "mcap"):
        p = tmp_path / f"{engine}.mcap"
        with CampaignWriter(p, command=True, clock=True, chunk_size=3000, engine=engine) as w:
            w.write_campaign({"program": "mix", "sample_rate_hz": "100.0"})
            for i in range(37):
                w.write_sample(i * 10_000_000, 1e-4 * i, -3.0 * i, d_command_m=2e-4 * i)
            t = np.arange(37, 1000, dtype=np.int64) * 10_000_000
            w.write_test({"id": "a", "kind": "sine", "start_ns": "0", "end_ns": str(t[-1])})
            w.write_arrays(t, np.sin(t * 1e-9), np.cos(t * 1e-9), d_command=t * 1e-12,
                           block=101)
            w.flush()
            w.write_displacement(10**10, 0.5)
            w.write_force(10**10, 0.25)
        out.append(p.read_bytes())
    assert out[0] == out[1]


@pytest.mark.parametrize("chunk_size,compression", [(1, "zstd"), (777, "lz4"), (5000, ""),
                                                    (1 << 20, "zstd")])
def test_chunk_writer_bytes_equal_mcap_writer_any_sizes(chunk_size, compression):
    """Random message sizes, channels registered late, metadata between chunks."""
    comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
            "": CompressionType.NONE}[compression]
    outs = []
    for make in (lambda s: Writer(s, chunk_size=chunk_size, compression=comp),
                 lambda s: ChunkWriter(s, chunk_size=chunk_size, compression=compression)):
        rng = np.random.default_rng(7)
        stream = io.BytesIO()
        w = make(stream)
        w.start(profile="ros2", library="t")
        s1 = w.register_schema("a/msg/A", "ros2msg", b"float64 x\n" * 50)
        c1 = w.register_channel("/a", "cdr", s1, {"k": "v"})
        t = 0
        for i in range(300):
            if i == 120:
                c2 = w.register_channel("/b", "cdr", s1, {})
                w.add_metadata("m", {"i": str(i)})
            cid = c1 if i < 120 or i % 3 else c2
            data = rng.integers(0, 256, int(rng.integers(0, 90)), dtype=np.uint8).tobytes()
            w.add_message(channel_id=cid, log_time=t, data=data, publish_time=t + 1)
            t += int(rng.integers(0, 5))
        ts = t + np.arange(250, dtype=np.int64) * 3
        cols = [rng.integers(0, 256, (250, 17), dtype=np.uint8),
                rng.integers(0, 256, (250, 40), dtype=np.uint8)]
        if isinstance(w, ChunkWriter):
            w.add_columns([c2, c1], ts, cols)
        else:
            for i, tt in enumerate(ts.tolist()):
                for cid, col in zip((c2, c1), cols):
                    w.add_message(channel_id=cid, log_time=tt, data=col[i].tobytes(),
                                  publish_time=tt)
        w.add_message(channel_id=c1, log_time=3, data=b"late", publish_time=3)
        w.finish()
        outs.append(stream.getvalue())
    assert outs[0] == outs[1]


def test_fast_file_decoded_by_mcap_ros2_field_by_field_and_seekable(tmp_path, smoke_run):
    path = tmp_path / "f.mcap"
    write_campaign_file(path, smoke_run.to_campaign(), windows=smoke_run.windows,
                        command=True, meta=smoke_run.campaign_meta(), clock=True)
    r = smoke_run
    seen = {"/displacement": 0, "/force": 0, "/displacement_command": 0, "/clock": 0}
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _, ch, msg, m in reader.iter_decoded_messages(log_time_order=False):
            i = seen[ch.topic]
            seen[ch.topic] += 1
            assert msg.log_time == msg.publish_time == int(r.t_ns[i]) and msg.sequence == 0
            stamp = m.clock if ch.topic == "/clock" else m.header.stamp
            assert stamp.sec * 10**9 + stamp.nanosec == int(r.t_ns[i])
            if ch.topic == "/clock":
                continue
            assert m.header.frame_id == "bushing"
            if ch.topic == "/force":
                w = m.wrench
                assert (w.force.x, w.force.y, w.force.z) == (r.f_measured[i], 0.0, 0.0)
                assert (w.torque.x, w.torque.y, w.torque.z) == (0.0, 0.0, 0.0)
            else:
                want = r.d_actual[i] if ch.topic == "/displacement" else r.d_command[i]
                assert list(m.name) == ["axial"] and list(m.position) == [want]
                assert list(m.velocity) == [] and list(m.effort) == []
        assert all(v == len(r.t_ns) for v in seen.values())
        # the summary's chunk and message indexes let a seeking reader jump into the file
        summary = reader.get_summary()
        assert len(summary.chunk_indexes) > 1
        assert all(ci.message_index_offsets for ci in summary.chunk_indexes)
        t0, t1 = int(r.t_ns[200]), int(r.t_ns[260])
        got = [msg.log_time for _, ch, msg in reader.iter_messages(
            topics=["/force"], starting_at=t0, ending_before=t1)]
        assert got == [int(t) for t in r.t_ns[200:260]]
        stats = summary.statistics
        assert stats.message_count == 4 * len(r.t_ns) and stats.metadata_count == 4


# ------------------------------------------------------------------ logs from other writers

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


def test_decode_batch_falls_back_to_mcap_ros2_for_other_layouts():
    """One batch, many layouts: the fixed-layout rounds take the common ones, mcap_ros2 the
    rest; both give what mcap_ros2 gives for every message."""
    text = full_text(JOINT_STATE)
    encode = serialize_dynamic(JOINT_STATE, text)[JOINT_STATE]
    rng = np.random.default_rng(2)
    records, want = bytearray(), []
    offsets = []
    for i in range(400):
        names = ["axial"] if i % 10 else [f"j{i}", "axial"]
        frame = "" if i % 7 else "x" * (i % 13)
        pos = [float(v) for v in rng.standard_normal(len(names))]
        data = encode({"header": {"stamp": {"sec": i, "nanosec": 3 * i}, "frame_id": frame},
                       "name": names, "position": pos, "velocity": [], "effort": []})
        offsets.append(len(records))
        records += (b"\x05" + (22 + len(data)).to_bytes(8, "little") + b"\x01\x00"
                    + bytes(4) + (i).to_bytes(8, "little") * 2 + data)
        want.append((i * 10**9 + 3 * i, pos[names.index("axial")]))
    slow = cdr_fast.mcap_ros2_decoders(JOINT_STATE, text, "axial")
    calls = []

    def counted(b):
        calls.append(1)
        return slow(b)
    buf = np.frombuffer(bytes(records), dtype=np.uint8)
    stamps, values = cdr_fast.decode_batch(buf, np.array(offsets), lambda b: cdr_fast
                                           .joint_layout(b, "axial"), counted)
    assert stamps.tolist() == [w[0] for w in want]
    assert values.tolist() == [w[1] for w in want]
    assert 0 < len(calls) < 100  # most by layout, the odd frame ids / names by mcap_ros2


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


def test_big_endian_cdr_decoded_like_mcap_ros2():
    """mcap_ros2's serialiser writes little-endian only: big-endian WrenchStamped by hand,
    every field laid out per CDR, then both decoders on the same batch."""
    import struct

    text = full_text(WRENCH_STAMPED)
    slow = cdr_fast.mcap_ros2_decoders(WRENCH_STAMPED, text, "axial")
    records, offsets, want = bytearray(), [], []
    for i in range(50):
        frame = b"cell"[: i % 5] + b"\0"
        body = struct.pack(">iI", 1000 + i, 7 * i) + struct.pack(">I", len(frame)) + frame
        body += bytes((-len(body)) % 8)  # align the doubles to 8 within the CDR body
        fx = (-1) ** i * 0.125 * i
        body += struct.pack(">6d", fx, 1.0, 2.0, 3.0, 4.0, 5.0)
        data = b"\x00\x00\x00\x00" + body
        offsets.append(len(records))
        records += b"\x05" + struct.pack("<QHIQQ", 22 + len(data), 1, 0, i, i) + data
        want.append(slow(data))
        assert want[-1] == ((1000 + i) * 10**9 + 7 * i, fx)
    buf = np.frombuffer(bytes(records), dtype=np.uint8)
    stamps, values = cdr_fast.decode_batch(buf, np.array(offsets), cdr_fast.wrench_layout,
                                           slow)
    assert list(zip(stamps.tolist(), values.tolist())) == want


def test_the_record_walk_reports_how_it_ended_by_name(tmp_path, smoke_run):
    """mcap_scan.scan_file returns a `ScanResult`: complete with no reason on a whole file;
    on a file cut inside its records not complete, with the reason mcap_collect reports."""
    import os

    from bushing_ros.logs.mcap_collect import collect_file
    from bushing_ros.logs.mcap_scan import Scanner, ScanResult, scan_file

    path = tmp_path / "whole.mcap"
    write_campaign_file(path, smoke_run.to_campaign(), windows=smoke_run.windows)
    with open(path, "rb") as fh:
        whole = scan_file(fh, os.path.getsize(path), Scanner(), 1 << 30)
    assert type(whole) is ScanResult and whole == ScanResult(complete=True, reason="")
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[: os.path.getsize(path) * 2 // 3])
    with open(cut, "rb") as fh:
        part = scan_file(fh, os.path.getsize(cut), Scanner(), 1 << 30)
    assert type(part) is ScanResult and not part.complete and part.reason
    got = collect_file(cut)
    assert (got.complete, got.error) == (part.complete, part.reason)
    assert scan_file(io.BytesIO(b"not an mcap file"), 16, Scanner(), 1 << 30) == (
        False, "bad magic")
