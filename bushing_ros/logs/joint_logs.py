"""Multi-joint campaign logs: one displacement and one effort channel for all joints.

Layout (interfaces.md, "MCAP logs"; what a `bushing_node` serving many joints publishes):

    /displacement  sensor_msgs/msg/JointState  name = the joints, position = d (m or rad)
    /effort        sensor_msgs/msg/JointState  name = the same joints, same order,
                                               effort = force (N) or torque (N·m)
    /clock, `bushing_ros.campaign` and `bushing_ros.test` records as in a single-joint log

There is no `/force` channel: that is how a reader tells a multi-joint log from a single-joint
one. Each message's log_time is its stamp; every message of `bushing simulate` carries every
joint, but a recorded log may carry any subset (a joint absent from a message has no sample
there). Readers pick one joint (`--joint NAME`): `mcap_reader.read_campaign(joint_name=...)` reads
its position and effort by name, and `joint_samples` below keeps the stamps that have it.
"""

import struct

import numpy as np
from mcap_ros2._dynamic import serialize_dynamic

from ..errors import BadInput
from .campaign_layout import (
    CAMPAIGN_RECORD,
    CHUNK_SIZE,
    CLOCK,
    EFFORT_TOPIC,
    JOINT_STATE,
    LIBRARY,
    RECORD_SIZE_LIMIT,
    TEST_RECORD,
    qos_yaml,
    stamp_fields,
    test_metadata,
)
from .mcap_chunk_writer import ChunkWriter
from .mcap_format import MESSAGE_HEAD
from .mcap_scan import Scanner, scan_file
from .mcap_writer import DirectFile
from .msgdefs import full_text, type_hash

DISPLACEMENT_TOPIC = "/displacement"


def joint_samples(path, joint, displacement_topic, dts, dvs, ets, evs):
    """The joint's (stamps, d, stamps, effort): samples whose messages do not carry it dropped.

    The decoders give NaN where a multi-joint message lacks the joint; if no message has it,
    BadInput names the joints the log does hold."""
    keep_d = ~np.isnan(dvs)
    keep_e = ~np.isnan(evs)
    if not keep_d.any() or not keep_e.any():
        names = log_joint_names(path, displacement_topic)
        raise BadInput(f"{path}: joint '{joint}' is not in this multi-joint log (joints: "
                       f"{', '.join(names) or 'none'}); pick one with --joint NAME")
    return dts[keep_d], dvs[keep_d], ets[keep_e], evs[keep_e]


def log_joint_names(path, topic=DISPLACEMENT_TOPIC, limit: int = 1000) -> list:
    """Joint names in the first `limit` messages on a JointState topic, first-seen order.

    Through the project's bounded record walk (mcap_scan.scan_file), never the mcap
    library's reader: this runs on files from elsewhere too."""
    import os

    from ..files import open_regular

    scanner = _NameScanner({topic, "/" + topic.lstrip("/"), topic.lstrip("/")}, limit)
    try:
        with open_regular(path, "log") as fh:
            size = os.fstat(fh.fileno()).st_size
            scan_file(fh, size, scanner, min(RECORD_SIZE_LIMIT, size))
    except (OSError, BadInput):
        pass
    return list(scanner.seen)


class _NameScanner(Scanner):
    def __init__(self, topics, limit):
        self.topics, self.limit, self.ids, self.seen, self.count = topics, limit, set(), {}, 0

    def channel(self, rec):
        if rec.topic in self.topics:
            self.ids.add(rec.id)

    def wants(self, channel_id):
        return channel_id in self.ids and self.count < self.limit

    def messages(self, channel_id, buf, offsets):
        for off in offsets.tolist()[:max(0, self.limit - self.count)]:
            length = int(np.frombuffer(buf[off + 1:off + 9], dtype="<u8")[0]) - 22
            data = bytes(buf[off + MESSAGE_HEAD:off + MESSAGE_HEAD + max(0, length)])
            for name in _cdr_names(data):
                self.seen.setdefault(name, None)
            self.count += 1


def _cdr_names(data: bytes) -> list:
    """JointState.name from CDR bytes; [] for anything that does not parse."""
    try:
        if len(data) < 16 or data[0] != 0 or data[1] not in (0, 1):
            return []
        e = "<" if data[1] == 1 else ">"
        o = 16 + struct.unpack_from(e + "I", data, 12)[0]
        o = 4 + ((o - 4 + 3) & ~3)
        count = struct.unpack_from(e + "I", data, o)[0]
        if count > len(data):
            return []
        o += 4
        names = []
        for _ in range(count):
            o = 4 + ((o - 4 + 3) & ~3)
            n = struct.unpack_from(e + "I", data, o)[0]
            if n == 0 or o + 4 + n > len(data):
                return names
            names.append(data[o + 4:o + 3 + n].decode("utf-8", "replace"))
            o += 4 + n
        return names
    except struct.error:
        return []


class _RowTemplate:
    """The CDR of one JointState with fixed names, its float64 array slots filled by numpy."""

    def __init__(self, encode, names, field):
        probe = [1.2345678901234567e-300 * (k + 2) for k in range(len(names))]
        msg = {"header": {"stamp": stamp_fields(0), "frame_id": ""}, "name": list(names),
               "position": [], "velocity": [], "effort": []}
        msg[field] = probe
        base = encode(msg)
        self.at = base.find(struct.pack("<d", probe[0]))
        if base[:2] != b"\0\1" or self.at < 0 or \
                base[self.at:self.at + 8 * len(names)] != struct.pack(f"<{len(names)}d", *probe):
            raise RuntimeError("unexpected JointState CDR layout")
        self.base = np.frombuffer(base, dtype=np.uint8)
        self.size = len(base)
        self.width = 8 * len(names)

    def fill(self, t_ns, values):
        n = len(t_ns)
        out = np.empty((n, self.size), dtype=np.uint8)
        out[:] = self.base
        if n and (t_ns.min() < 0 or t_ns.max() >= 2**31 * 1_000_000_000):
            raise ValueError("stamps must fit builtin_interfaces/Time (0 <= sec < 2^31)")
        out[:, 4:8] = (t_ns // 1_000_000_000).astype("<i4").view(np.uint8).reshape(n, 4)
        out[:, 8:12] = (t_ns % 1_000_000_000).astype("<u4").view(np.uint8).reshape(n, 4)
        if values is not None:
            v = np.ascontiguousarray(values, dtype="<f8").view(np.uint8).reshape(n, self.width)
            out[:, self.at:self.at + self.width] = v
        return out


def write_joint_campaign_file(path, t_ns, names, d, f, tests=(), meta=None, clock=False,
                              progress=None, block: int = 8192) -> int:
    """Write a multi-joint campaign: d and f are (samples, joints) arrays in SI; `tests` are
    TestWindows or TestRecords (their records describe every joint's displacement program).
    Returns the number of samples."""
    t_ns = np.asarray(t_ns, dtype=np.int64)
    d = np.asarray(d, dtype=float)
    f = np.asarray(f, dtype=float)
    names = [str(n) for n in names]
    if d.shape != (len(t_ns), len(names)) or f.shape != d.shape:
        raise ValueError("d and f must be (samples, joints) arrays matching t_ns and names")
    try:
        fh = DirectFile(str(path))
    except OSError as exc:
        raise BadInput(f"{path}: cannot write MCAP file ({exc.strerror})") from None
    w = ChunkWriter(fh, chunk_size=CHUNK_SIZE, compression="zstd")
    try:
        w.start(profile="ros2", library=LIBRARY)
        qos = qos_yaml(1000)
        channels, series = {}, []
        text = full_text(JOINT_STATE)
        encode = serialize_dynamic(JOINT_STATE, text)[JOINT_STATE]
        schema = w.register_schema(JOINT_STATE, "ros2msg", text.encode("utf-8"))

        def channel(topic, type_name, schema_id, q):
            m = {"offered_qos_profiles": q}
            h = type_hash(type_name)
            if h:
                m["type_description_hash"] = h
            channels[topic] = w.register_channel(topic, "cdr", schema_id, metadata=m)

        if clock:
            ctext = full_text(CLOCK)
            cenc = serialize_dynamic(CLOCK, ctext)[CLOCK]
            channel("/clock", CLOCK, w.register_schema(CLOCK, "ros2msg", ctext.encode("utf-8")),
                    qos_yaml(1, durability="volatile"))
            series.append(("/clock", None, _ClockTemplate(cenc)))
        channel(DISPLACEMENT_TOPIC, JOINT_STATE, schema, qos)
        channel(EFFORT_TOPIC, JOINT_STATE, schema, qos)
        series.append((DISPLACEMENT_TOPIC, d, _RowTemplate(encode, names, "position")))
        series.append((EFFORT_TOPIC, f, _RowTemplate(encode, names, "effort")))
        w.add_metadata(CAMPAIGN_RECORD, {str(k): str(v) for k, v in (meta or {}).items()})
        ids = [channels[topic] for topic, _, _ in series]
        for i0 in range(0, len(t_ns), block):
            ts = t_ns[i0:i0 + block]
            w.add_columns(ids, ts, [tpl.fill(ts, None if arr is None else arr[i0:i0 + block])
                                    for _, arr, tpl in series])
            if progress is not None:
                progress(len(ts))
        for rec in tests:
            rec = rec.metadata_record() if hasattr(rec, "metadata_record") else \
                test_metadata(rec)
            w.add_metadata(TEST_RECORD, {str(k): str(v) for k, v in rec.items()})
        w.finish()
    finally:
        fh.close()
    return len(t_ns)


class _ClockTemplate(_RowTemplate):
    def __init__(self, encode):
        base = encode({"clock": stamp_fields(0)})
        self.base = np.frombuffer(base, dtype=np.uint8)
        self.size, self.at, self.width = len(base), None, 0
