"""tools/check_log_contract.py, the in-repo checker of docs/interfaces.md: it passes our logs,
accepts the type hash under rosbag2's key or under `type_description_hash`, and names what is wrong
otherwise."""

import subprocess
import sys

import pytest
from conftest import CONTRACT_CHECKER, ROOT
from mcap.reader import make_reader
from mcap.writer import Writer

SMOKE = ROOT / "config" / "programs" / "smoke.yaml"
HASH = "RIHS01_" + "0123456789abcdef" * 4


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    path = tmp_path_factory.mktemp("contract") / "smoke.mcap"
    out = subprocess.run([sys.executable, "-m", "bushing_ros", "simulate", "--program",
                          str(SMOKE), "-o", str(path)], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    return path


def check(path):
    out = subprocess.run([sys.executable, str(CONTRACT_CHECKER), str(path),
                          "--require-test-records"], capture_output=True, text=True, timeout=60)
    return out.returncode, out.stdout + out.stderr


def rewrite(src, dst, channel_meta, drop_metadata=False):
    """Copy an MCAP record by record with mcap's own Writer, the channel metadata changed by
    channel_meta(topic, dict) -> dict."""
    with open(src, "rb") as fin, open(dst, "wb") as fout:
        reader = make_reader(fin)
        summary = reader.get_summary()
        w = Writer(fout)
        w.start(profile=reader.get_header().profile, library="test")
        schema_ids = {sid: w.register_schema(s.name, s.encoding, s.data)
                      for sid, s in summary.schemas.items()}
        channel_ids = {cid: w.register_channel(c.topic, c.message_encoding,
                                               schema_ids[c.schema_id],
                                               channel_meta(c.topic, dict(c.metadata)))
                       for cid, c in summary.channels.items()}
        for _, ch, msg in reader.iter_messages():
            w.add_message(channel_ids[ch.id], msg.log_time, msg.data, msg.publish_time,
                          msg.sequence)
        if not drop_metadata:
            for m in reader.iter_metadata():
                w.add_metadata(m.name, m.metadata)
        w.finish()
    return dst


def _with_hash(key):
    def meta(topic, m):
        m.pop("topic_type_hash", None)
        m.pop("type_description_hash", None)
        if key:
            m[key] = HASH
        return m
    return meta


def test_our_log_keeps_the_contract(log):
    rc, out = check(log)
    assert rc == 0, out
    assert "0 problems" in out


@pytest.mark.parametrize("key", ["topic_type_hash", "type_description_hash"])
def test_either_hash_key_is_accepted(log, tmp_path, key):
    rc, out = check(rewrite(log, tmp_path / "x.mcap", _with_hash(key)))
    assert rc == 0, out


def test_missing_or_malformed_hash_and_qos_are_named(log, tmp_path):
    rc, out = check(rewrite(log, tmp_path / "none.mcap", _with_hash(None)))
    assert rc == 1
    assert "/force: channel metadata lacks topic_type_hash" in out
    bad = rewrite(log, tmp_path / "bad.mcap",
                  lambda t, m: {"offered_qos_profiles": m["offered_qos_profiles"],
                                "topic_type_hash": "RIHS01_xyz"})
    rc, out = check(bad)
    assert rc == 1 and "topic_type_hash 'RIHS01_xyz' is not RIHS01_<64 hex digits>" in out
    rc, out = check(rewrite(log, tmp_path / "noqos.mcap",
                            lambda t, m: {k: v for k, v in m.items()
                                          if k != "offered_qos_profiles"}))
    assert rc == 1 and "/displacement: channel metadata lacks offered_qos_profiles" in out


def test_missing_test_records_fail_when_required(log, tmp_path):
    rc, out = check(rewrite(log, tmp_path / "bare.mcap", lambda t, m: m, drop_metadata=True))
    assert rc == 1 and "no bushing_ros.test metadata records" in out


def test_not_mcap_is_one_line_exit_2(tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    rc, out = check(junk)
    assert rc == 2 and out.strip().count("\n") == 0 and "Traceback" not in out
    assert "not a readable MCAP file" in out


def test_a_multi_joint_log_answers_on_effort_and_a_log_without_answers_fails(tmp_path):
    vehicle = tmp_path / "vehicle.mcap"
    out = subprocess.run([sys.executable, "-m", "bushing_ros", "simulate", "--params",
                          str(ROOT / "config" / "vehicle_8.yaml"), "--program", str(SMOKE),
                          "-o", str(vehicle)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    rc, text = check(vehicle)
    assert rc == 0, text
    with open(vehicle, "rb") as fh:
        topics = {c.topic for c in make_reader(fh).get_summary().channels.values()}
    assert "/effort" in topics and "/force" not in topics
    # the same file with its answers renamed away keeps no contract
    renamed = tmp_path / "renamed.mcap"
    with open(vehicle, "rb") as fin, open(renamed, "wb") as fout:
        reader = make_reader(fin)
        summary = reader.get_summary()
        w = Writer(fout)
        w.start(profile="ros2", library="test")
        sids = {sid: w.register_schema(s.name, s.encoding, s.data)
                for sid, s in summary.schemas.items()}
        cids = {cid: w.register_channel("/answers" if c.topic == "/effort" else c.topic,
                                        c.message_encoding, sids[c.schema_id], dict(c.metadata))
                for cid, c in summary.channels.items()}
        for _, ch, msg in reader.iter_messages():
            w.add_message(cids[ch.id], msg.log_time, msg.data, msg.publish_time, msg.sequence)
        w.finish()
    rc, text = check(renamed)
    assert rc == 1 and "no channel /force (or /effort for a multi-joint log)" in text
