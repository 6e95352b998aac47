"""One pass over an MCAP file: the samples of every JointState / WrenchStamped channel by
topic, in file order, and what the file says about every channel (`Collected`).

engine="fast" (default): the project's bounded record walk (mcap_scan.scan_file), message
offsets from the chunks' message indexes (checked against the records), CDR decoded at fixed
offsets (cdr_fast), mcap_ros2's decoder for messages of another layout. engine="mcap": the
mcap library's StreamReader, message by message (slower, same results: the reference in tests
and bench/bench_offline.py). Reads are bounded (record size limit, file-size checks); a file
that is missing, empty or not MCAP is BadInput; a damaged tail ends the pass, keeping what came
before it (`Collected.complete` False, `error` why).
"""

import os
import struct

import numpy as np
from mcap.records import Channel, Footer, Metadata, Schema
from mcap.records import Message as McapMessage
from mcap.stream_reader import StreamReader

from ..errors import BadInput
from ..files import open_regular
from . import cdr_fast
from .campaign_layout import (
    AXES,
    CAMPAIGN_RECORD,
    FLOAT64,
    JOINT_STATE,
    RECORD_SIZE_LIMIT,
    TEST_RECORD,
    WRENCH,
    WRENCH_STAMPED,
    is_effort,
    norm_type,
)
from .mcap_format import MAGIC
from .mcap_scan import Scanner, scan_file

_DECODED = {norm_type(t): t for t in (JOINT_STATE, WRENCH_STAMPED, WRENCH, FLOAT64)}


def _cdr_joint_position(data: bytes, joint: str) -> tuple:
    """(stamp_ns, position of `joint`, or the first position) from JointState CDR bytes."""
    e = "<" if data[1] == 1 else ">"
    sec, nsec = struct.unpack_from(e + "iI", data, 4)
    o = 12
    n = struct.unpack_from(e + "I", data, o)[0]
    o += 4 + n
    o = 4 + ((o - 4 + 3) & ~3)
    count = struct.unpack_from(e + "I", data, o)[0]
    o += 4
    names = []
    for _ in range(count):
        o = 4 + ((o - 4 + 3) & ~3)
        n = struct.unpack_from(e + "I", data, o)[0]
        names.append(data[o + 4:o + 3 + n])
        o += 4 + n
    o = 4 + ((o - 4 + 3) & ~3)
    npos = struct.unpack_from(e + "I", data, o)[0]
    o += 4
    o = 4 + ((o - 4 + 7) & ~7)
    if npos == 0:
        return sec * 1_000_000_000 + nsec, float("nan")
    k = 0
    if names:
        key = joint.encode()
        if key not in names and len(names) > 1:   # a multi-joint message without the joint
            return sec * 1_000_000_000 + nsec, float("nan")
        k = names.index(key) if key in names else 0
    if k >= npos:
        k = 0
    return sec * 1_000_000_000 + nsec, struct.unpack_from(e + "d", data, o + 8 * k)[0]


def _cdr_wrench_force_x(data: bytes) -> tuple:
    e = "<" if data[1] == 1 else ">"
    sec, nsec = struct.unpack_from(e + "iI", data, 4)
    n = struct.unpack_from(e + "I", data, 12)[0]
    o = 16 + n
    o = 4 + ((o - 4 + 7) & ~7)
    return sec * 1_000_000_000 + nsec, struct.unpack_from(e + "d", data, o)[0]


class Collected:
    """What a pass over a log yields, whichever engine made it: the samples of every
    JointState and WrenchStamped channel by topic, in file order, and what the file says
    about every channel."""

    def __init__(self, force_axis: str = "x"):
        self.force_axis = force_axis   # the component of a Wrench(Stamped) read as the force
        self.parts = {}           # topic -> ([stamps...], [values...])
        self.log_parts = {}       # topic -> [log times (ns) of its messages...], as parts
        self.topics = {}          # channel id -> topic
        self.types, self.encodings, self.hashes = {}, {}, {}   # topic -> ...
        self.tests_meta, self.campaign_meta = [], {}
        self.complete, self.error, self.n_messages = False, "", 0
        self.files = []           # (path, {topic: number of samples}) per file read

    def channel(self, topic, schema_name, encoding, metadata):
        """The type this channel's messages are decoded as, or None."""
        self.types.setdefault(topic, schema_name)
        self.encodings.setdefault(topic, encoding)
        h = metadata.get("topic_type_hash") or metadata.get("type_description_hash")
        if h:
            self.hashes.setdefault(topic, h)
        need = _DECODED.get(norm_type(schema_name))
        if need is None or encoding != "cdr":
            return None
        self.parts.setdefault(topic, ([], []))
        return need

    def metadata(self, name, meta):
        if name == TEST_RECORD:
            self.tests_meta.append(dict(meta))
        elif name == CAMPAIGN_RECORD and not self.campaign_meta:
            self.campaign_meta = dict(meta)

    def arrays(self, topic):
        ts, vs = self.parts.get(topic, ([], []))
        if not ts:
            return np.empty(0, dtype=np.int64), np.empty(0)
        if isinstance(ts[0], np.ndarray):
            return np.concatenate(ts), np.concatenate(vs)
        return np.asarray(ts, dtype=np.int64), np.asarray(vs, dtype=float)

    def log_times(self, topic):
        """The log times (ns) of a topic's messages, in file order (as `arrays`)."""
        parts = self.log_parts.get(topic, [])
        return np.concatenate(parts) if parts else np.empty(0, dtype=np.int64)

    def extend(self, other: "Collected", path):
        """Append another file's pass (the next split file of a bag)."""
        for topic in other.types:
            self.types.setdefault(topic, other.types[topic])
            self.encodings.setdefault(topic, other.encodings[topic])
            if topic in other.hashes:
                self.hashes.setdefault(topic, other.hashes[topic])
        counts = {}
        for topic, (ts, vs) in other.parts.items():
            if ts and not isinstance(ts[0], np.ndarray):   # per-message lists (engine mcap)
                ts = [np.asarray(ts, dtype=np.int64)]
                vs = [np.asarray(vs, dtype=float)]
            mine = self.parts.setdefault(topic, ([], []))
            mine[0].extend(ts)
            mine[1].extend(vs)
            counts[topic] = sum(len(x) for x in ts)
        for topic, logs in other.log_parts.items():
            self.log_parts.setdefault(topic, []).extend(logs)
        self.files.append((str(path), counts))
        self.tests_meta += other.tests_meta
        if not self.campaign_meta:
            self.campaign_meta = other.campaign_meta
        self.n_messages += other.n_messages


def channel_decoder(topic, need, type_name, schema_data: bytes, joint, axis: str = "x"):
    """(layout_of, slow_decode) of a channel decoded as `need` (cdr_fast's fixed-offset
    layout, mcap_ros2's decoder of the schema text for messages of another layout); `axis`
    the force component of a Wrench / WrenchStamped."""
    k = AXES.index(axis)
    field = "position"
    if need == JOINT_STATE:
        layout, field = (lambda b: cdr_fast.joint_layout(b, joint)), "position"
        if is_effort(topic, need):
            layout, field = (lambda b: cdr_fast.joint_effort_layout(b, joint)), "effort"
    elif need == WRENCH_STAMPED:
        layout, field = (lambda b: cdr_fast.wrench_layout(b, k)), "force." + axis
    elif need == WRENCH:
        layout, field = (lambda b: cdr_fast.plain_layout(b, 4 + 8 * k, 52)), "force." + axis
    else:
        layout, field = cdr_fast.plain_layout, "data"
    return layout, _LazySlow(type_name, schema_data, joint, field)


def decode_blobs(datas, layout, slow):
    """(stamps, values) of a list of CDR messages (bytes), decoded as one batch."""
    lengths = np.fromiter(map(len, datas), dtype=np.int64, count=len(datas))
    starts = np.zeros(len(datas), dtype=np.int64)
    np.cumsum(lengths[:-1], out=starts[1:])
    buf = np.frombuffer(b"".join(datas), dtype=np.uint8)
    return cdr_fast.decode_rows(buf, starts, lengths, layout, slow)


class _FastScanner(Scanner):
    def __init__(self, joint_name, out: Collected, unpack=None):
        self.joint, self.out, self.unpack = joint_name, out, unpack
        self.schemas, self.decoders = {}, {}

    def schema(self, rec):
        self.schemas.setdefault(rec.id, rec)

    def channel(self, rec):
        if rec.id in self.out.topics:
            return  # the summary repeats the channels
        self.out.topics[rec.id] = rec.topic
        sc = self.schemas.get(rec.schema_id)
        need = self.out.channel(rec.topic, sc.name if sc is not None else "<no schema>",
                                rec.message_encoding, rec.metadata)
        if need is None:
            return
        layout, slow = channel_decoder(rec.topic, need, sc.name, sc.data, self.joint,
                                       self.out.force_axis)
        self.decoders[rec.id] = (rec.topic, layout, slow)

    def metadata(self, name, meta):
        self.out.metadata(name, meta)

    def wants(self, channel_id):
        return channel_id in self.decoders

    def messages(self, channel_id, buf, offsets):
        topic, layout, slow = self.decoders[channel_id]
        if self.unpack is None:
            stamps, values = cdr_fast.decode_batch(buf, offsets, layout, slow)
        else:
            starts, lengths = cdr_fast.message_spans(buf, offsets)
            datas = [self.unpack(buf[a:a + n].tobytes()) for a, n in zip(starts, lengths)]
            stamps, values = decode_blobs(datas, layout, slow)
        ts, vs = self.out.parts[topic]
        ts.append(stamps)
        vs.append(values)
        # log_time: after opcode, length, channel id and sequence (1 + 8 + 2 + 4 bytes)
        log = np.lib.stride_tricks.sliding_window_view(buf, 8)[
            np.asarray(offsets, dtype=np.int64) + 15].view("<u8").ravel().astype(np.int64)
        self.out.log_parts.setdefault(topic, []).append(log)
        self.out.n_messages += len(stamps)


class _LazySlow:
    """mcap_ros2's decoder for a channel, built only if a message needs it."""

    def __init__(self, type_name, schema_data, joint, field="position"):
        self.args, self.fn = (type_name, schema_data, joint, field), None

    def __call__(self, data):
        if self.fn is None:
            name, text, joint, field = self.args
            self.fn = cdr_fast.mcap_ros2_decoders(name, text.decode("utf-8"), joint, field)
        return self.fn(data)


def _collect_fast(fh, size, joint_name, unpack=None, force_axis="x") -> Collected:
    out = Collected(force_axis)
    scanner = _FastScanner(joint_name, out, unpack)
    out.complete, out.error = scan_file(fh, size, scanner, min(RECORD_SIZE_LIMIT, size))
    return out


def _collect_mcap(fh, size, joint_name, unpack=None, force_axis="x") -> Collected:
    """The mcap library's StreamReader, record by record: the reference path of `engine="mcap"`
    (benchmarks and equivalence tests compare the fast path with it)."""
    out = Collected(force_axis)
    schemas, channels = {}, {}
    reader = StreamReader(fh, record_size_limit=min(RECORD_SIZE_LIMIT, size))
    try:
        for rec in reader.records:
            if isinstance(rec, McapMessage):
                ch = channels.get(rec.channel_id)
                if ch is None:
                    continue
                stamp, value = ch[1](rec.data if unpack is None else unpack(rec.data))
                ts, vs = out.parts[ch[0]]
                ts.append(stamp)
                vs.append(value)
                out.log_parts.setdefault(ch[0], []).append(np.array([rec.log_time],
                                                                    dtype=np.int64))
                out.n_messages += 1
            elif isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                if rec.id in out.topics:
                    continue
                out.topics[rec.id] = rec.topic
                sc = schemas.get(rec.schema_id)
                need = out.channel(rec.topic, sc.name if sc is not None else "<no schema>",
                                   rec.message_encoding, rec.metadata)
                if need is None:
                    continue
                dec = (lambda b: _cdr_joint_position(b, joint_name)) if need == JOINT_STATE \
                    else _cdr_wrench_force_x
                if is_effort(rec.topic, need):
                    dec = _LazySlow(sc.name, sc.data, joint_name, "effort")
                elif need != JOINT_STATE and (need != WRENCH_STAMPED or force_axis != "x"):
                    dec = channel_decoder(rec.topic, need, sc.name, sc.data, joint_name,
                                          force_axis)[1]
                channels[rec.id] = (rec.topic, dec)
            elif isinstance(rec, Metadata):
                out.metadata(rec.name, rec.metadata)
            elif isinstance(rec, Footer):
                out.complete = True
    except BadInput:
        raise
    except Exception as exc:  # noqa: BLE001 - a damaged tail: keep what was read
        out.error = type(exc).__name__
    return out


def collect_file(path, joint_name: str = "axial", engine: str = "fast",
                 unpack=None, force_axis: str = "x") -> Collected:
    """One MCAP file read once: every JointState / WrenchStamped channel's samples.
    `unpack(bytes) -> bytes`: applied to each message's data first (rosbag2's per-message
    compression)."""
    path = str(path)
    fh = open_regular(path, "log")
    size = os.fstat(fh.fileno()).st_size
    with fh:
        head = fh.read(len(MAGIC))
        if size == 0:
            raise BadInput(f"{path}: empty file, not an MCAP log")
        if head != MAGIC:
            raise BadInput(f"{path}: not an MCAP file (bad magic bytes)")
        fh.seek(0)
        collect = {"fast": _collect_fast, "mcap": _collect_mcap}.get(engine)
        if collect is None:
            raise ValueError(f"unknown engine {engine!r}")
        return collect(fh, size, joint_name, unpack, force_axis)
