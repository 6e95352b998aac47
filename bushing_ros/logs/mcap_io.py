"""Campaign MCAP files exactly as interfaces.md says, written and read without rclpy.

API (stable; `nodes/rig_emulator.py` records through it sample by sample):

    from bushing_ros.logs.mcap_io import CampaignWriter, read_campaign

    with CampaignWriter("out.mcap", command=True, clock=False) as w:   # close() finishes the file
        w.write_campaign(runner.campaign_meta())          # `bushing_ros.campaign` record
        w.write_displacement(t_ns, d_actual_m)            # /displacement  JointState ['axial']
        w.write_command(t_ns, d_command_m)                # /displacement_command (command=True)
        w.write_force(t_ns, force_N)                      # /force WrenchStamped, stamp = t_ns
        w.write_clock(t_ns)                               # /clock (clock=True)
        w.write_test(window)                              # `bushing_ros.test` record (TestWindow
                                                          #  or a dict of strings)
        w.write_arrays(t_ns, d, f, d_command=None, extra_forces={"/force_recorded": f_old})
        w.flush()                                         # finish the chunk in progress
    campaign = read_campaign("out.mcap", displacement_topic="/displacement",
                             force_topic="/force")        # -> logs.records.Campaign

- Profile `ros2`, message encoding `cdr`, schema encoding `ros2msg` (rosbag2's concatenated
  text, see msgdefs.py), channel metadata `offered_qos_profiles` (rosbag2's YAML form) and
  `type_description_hash`; every message's log_time = publish_time = its header stamp in ns.
- Small zstd chunks (64 KiB) written straight to an unbuffered file: after SIGKILL everything up
  to the last complete chunk is on disk; `read_campaign` recovers it and says so in
  `Campaign.recovered` ("" for a complete file).
- CDR is encoded from the schema text by mcap_ros2's serialiser; the bulk path fills a
  template of that encoding with numpy (tested byte-identical to it).
- Fast path (default, engine="fast"): mcap_records.ChunkWriter builds whole chunks with numpy
  and writes the very bytes mcap's Writer would (tested); reading walks the records
  ourselves, takes message offsets from the chunks' message indexes (checked against the
  records) and decodes CDR at fixed offsets (cdr_fast), falling back to mcap_ros2's decoder
  for messages of another layout. engine="mcap" does both with the mcap library instead
  (slower, same results: the reference in tests and bench/bench_offline.py).
- Bad files (missing, empty, not MCAP, truncated before any data, wrong schema, no such topic)
  raise BadInput with one line; reads are bounded (record size limit, file-size checks).
"""

import json
import os
import struct

import numpy as np
from mcap.records import Channel, Footer, Metadata, Schema
from mcap.records import Message as McapMessage
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from mcap_ros2._dynamic import serialize_dynamic

from ..errors import BadInput
from . import cdr_fast
from .mcap_records import CUT_AT_RECORD, ChunkWriter, Scanner, scan_file
from .msgdefs import full_text, type_hash
from .records import Campaign, TestRecord

JOINT_STATE = "sensor_msgs/msg/JointState"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
CLOCK = "rosgraph_msgs/msg/Clock"
MAGIC = b"\x89MCAP0\r\n"
CHUNK_SIZE = 64 * 1024
RECORD_SIZE_LIMIT = 256 * 1024 * 1024
LIBRARY = "bushing_ros mcap_io"
TEST_RECORD = "bushing_ros.test"
CAMPAIGN_RECORD = "bushing_ros.campaign"

_INFINITE = "    sec: 9223372036\n    nsec: 854775807\n"


def qos_yaml(depth: int = 1000, reliability: str = "reliable",
             durability: str = "volatile") -> str:
    """`offered_qos_profiles` in the YAML form rosbag2 (Jazzy and later) writes."""
    return ("- history: keep_last\n"
            f"  depth: {depth}\n"
            f"  reliability: {reliability}\n"
            f"  durability: {durability}\n"
            "  deadline:\n" + _INFINITE +
            "  lifespan:\n" + _INFINITE +
            "  liveliness: automatic\n"
            "  liveliness_lease_duration:\n" + _INFINITE +
            "  avoid_ros_namespace_conventions: false")


def _stamp(t_ns: int) -> dict:
    return {"sec": int(t_ns) // 1_000_000_000, "nanosec": int(t_ns) % 1_000_000_000}


class _Template:
    """A CDR encoding with slots (stamp, one float64 unless has_value is False) that numpy
    fills for many messages."""

    SENTINEL = 1.2345678901234567e-300

    def __init__(self, encode, make, has_value: bool = True):
        base = encode(make(0, self.SENTINEL))
        self.size = len(base)
        self.value_at = None
        if has_value:
            probe = struct.pack("<d", self.SENTINEL)
            self.value_at = base.find(probe)
            if self.value_at < 0 or base.find(probe, self.value_at + 1) >= 0:
                raise RuntimeError("unexpected CDR layout")
        if base[:2] != b"\0\1":
            raise RuntimeError("unexpected CDR encapsulation")
        self.base = np.frombuffer(base, dtype=np.uint8)
        # the stamp is the first field: sec at 4, nanosec at 8 (after the encapsulation)
        check = encode(make(0x01020304 * 1_000_000_000 + 0x0A0B0C0D, self.SENTINEL))
        if check[4:12] != struct.pack("<iI", 0x01020304, 0x0A0B0C0D):
            raise RuntimeError("unexpected CDR stamp layout")

    def fill(self, t_ns: np.ndarray, values: np.ndarray | None = None) -> np.ndarray:
        n = len(t_ns)
        out = np.empty((n, self.size), dtype=np.uint8)
        out[:] = self.base
        t_ns = np.asarray(t_ns, dtype=np.int64)
        if n and (t_ns.min() < 0 or t_ns.max() >= 2**31 * 1_000_000_000):
            raise ValueError("stamps must fit builtin_interfaces/Time (0 <= sec < 2^31)")
        out[:, 4:8] = (t_ns // 1_000_000_000).astype("<i4").view(np.uint8).reshape(n, 4)
        out[:, 8:12] = (t_ns % 1_000_000_000).astype("<u4").view(np.uint8).reshape(n, 4)
        if self.value_at is not None:
            v = np.asarray(values, dtype="<f8").view(np.uint8).reshape(n, 8)
            out[:, self.value_at:self.value_at + 8] = v
        return out


class _DirectFile:
    """A file the mcap writer writes straight through: every finished chunk (and metadata
    record) reaches the OS at once, so a killed writer leaves all complete chunks on disk.
    (Not an io.RawIOBase: mcap would wrap that in a buffer it never flushes before finish.)"""

    def __init__(self, path):
        self._raw = open(path, "wb", buffering=0)
        self._pos = 0

    def write(self, data) -> int:
        view = memoryview(data)
        while view:
            n = self._raw.write(view)
            view = view[n:]
        self._pos += len(data)
        return len(data)

    def tell(self) -> int:
        return self._pos

    def flush(self):
        pass

    def close(self):
        self._raw.close()


class CampaignWriter:
    def __init__(self, path, *, command: bool = False, clock: bool = False,
                 extra_force_topics=(), displacement_topic: str = "/displacement",
                 force_topic: str = "/force", command_topic: str = "/displacement_command",
                 joint_name: str = "axial", frame_id: str = "", chunk_size: int = CHUNK_SIZE,
                 qos_depth: int = 1000, engine: str = "fast"):
        self.path = str(path)
        self.joint_name = joint_name
        self.frame_id = frame_id
        try:
            self._file = _DirectFile(self.path)
        except OSError as exc:
            raise BadInput(f"{self.path}: cannot write MCAP file ({exc.strerror})") from None
        if engine == "fast":
            self._mcap = ChunkWriter(self._file, chunk_size=chunk_size, compression="zstd")
        elif engine == "mcap":  # the mcap library's writer: same bytes, slower (reference)
            self._mcap = McapWriter(self._file, chunk_size=chunk_size,
                                    compression=CompressionType.ZSTD)
        else:
            raise ValueError(f"unknown engine {engine!r}")
        self._mcap.start(profile="ros2", library=LIBRARY)
        self._encoders, self._schemas, self._channels, self._templates = {}, {}, {}, {}
        qos = qos_yaml(qos_depth)
        self.displacement_topic, self.force_topic = displacement_topic, force_topic
        self.command_topic = command_topic if command else None
        self._add_channel(displacement_topic, JOINT_STATE, qos)
        if command:
            self._add_channel(command_topic, JOINT_STATE, qos)
        self._add_channel(force_topic, WRENCH_STAMPED, qos)
        for topic in extra_force_topics:
            self._add_channel(topic, WRENCH_STAMPED, qos)
        self.clock_topic = "/clock" if clock else None
        if clock:
            self._add_channel("/clock", CLOCK, qos_yaml(1, durability="volatile"))
        self.messages_written = 0
        self._closed = False

    # ------------------------------------------------------------------ set-up
    def _add_channel(self, topic, type_name, qos):
        if type_name not in self._schemas:
            text = full_text(type_name)
            self._schemas[type_name] = self._mcap.register_schema(
                type_name, "ros2msg", text.encode("utf-8"))
            self._encoders[type_name] = serialize_dynamic(type_name, text)[type_name]
        meta = {"offered_qos_profiles": qos}
        h = type_hash(type_name)
        if h:
            meta["type_description_hash"] = h
        self._channels[topic] = (self._mcap.register_channel(
            topic, "cdr", self._schemas[type_name], metadata=meta), type_name)

    def _message(self, type_name, t_ns, value):
        header = {"stamp": _stamp(t_ns), "frame_id": self.frame_id}
        if type_name == JOINT_STATE:
            return {"header": header, "name": [self.joint_name], "position": [float(value)],
                    "velocity": [], "effort": []}
        if type_name == WRENCH_STAMPED:
            return {"header": header, "wrench": {"force": {"x": float(value), "y": 0.0,
                                                           "z": 0.0},
                                                 "torque": {"x": 0.0, "y": 0.0, "z": 0.0}}}
        return {"clock": _stamp(t_ns)}

    def encode(self, topic, t_ns, value) -> bytes:
        """The CDR bytes of one message on a topic (mcap_ros2's serialiser)."""
        type_name = self._channels[topic][1]
        return self._encoders[type_name](self._message(type_name, t_ns, value))

    def _template(self, topic):
        tpl = self._templates.get(topic)
        if tpl is None:
            type_name = self._channels[topic][1]
            tpl = self._templates[topic] = _Template(
                self._encoders[type_name], lambda t, v: self._message(type_name, t, v),
                has_value=type_name != CLOCK)
        return tpl

    # ------------------------------------------------------------------ per sample
    def _write(self, topic, t_ns, data):
        t_ns = int(t_ns)
        self._mcap.add_message(channel_id=self._channels[topic][0], log_time=t_ns,
                               publish_time=t_ns, data=data)
        self.messages_written += 1

    def write_displacement(self, t_ns: int, d_m: float):
        self._write(self.displacement_topic, t_ns, self.encode(self.displacement_topic, t_ns,
                                                               d_m))

    def write_command(self, t_ns: int, d_m: float):
        if self.command_topic is None:
            raise ValueError("writer opened without command=True")
        self._write(self.command_topic, t_ns, self.encode(self.command_topic, t_ns, d_m))

    def write_force(self, t_ns: int, f_N: float, topic: str | None = None):
        topic = topic or self.force_topic
        self._write(topic, t_ns, self.encode(topic, t_ns, f_N))

    def write_clock(self, t_ns: int):
        if self.clock_topic is None:
            raise ValueError("writer opened without clock=True")
        self._write(self.clock_topic, t_ns, self.encode(self.clock_topic, t_ns, 0.0))

    def write_sample(self, t_ns: int, d_m: float, f_N: float, d_command_m: float | None = None):
        if self.clock_topic is not None:
            self.write_clock(t_ns)
        self.write_displacement(t_ns, d_m)
        if self.command_topic is not None and d_command_m is not None:
            self.write_command(t_ns, d_command_m)
        self.write_force(t_ns, f_N)

    # ------------------------------------------------------------------ bulk
    def write_arrays(self, t_ns, d, f, d_command=None, extra_forces=None, block: int = 8192,
                     progress=None):
        """Many samples at once, in time order: per sample /clock, /displacement,
        /displacement_command, /force, then the extra force topics."""
        t_ns = np.asarray(t_ns, dtype=np.int64)
        series = []
        if self.clock_topic is not None:
            series.append((self.clock_topic, None))
        series.append((self.displacement_topic, np.asarray(d, dtype=float)))
        if self.command_topic is not None and d_command is not None:
            series.append((self.command_topic, np.asarray(d_command, dtype=float)))
        series.append((self.force_topic, np.asarray(f, dtype=float)))
        for topic, arr in (extra_forces or {}).items():
            series.append((topic, np.asarray(arr, dtype=float)))
        ids = [self._channels[topic][0] for topic, _ in series]
        columns = getattr(self._mcap, "add_columns", None)
        for i0 in range(0, len(t_ns), block):
            ts = t_ns[i0:i0 + block]
            datas = [self._template(topic).fill(ts, None if arr is None else arr[i0:i0 + block])
                     for topic, arr in series]
            if columns is not None:
                columns(ids, ts, datas)
            else:  # mcap's own Writer, message by message
                add = self._mcap.add_message
                rows = [[r.tobytes() for r in dat] for dat in datas]
                for j, t in enumerate(ts.tolist()):
                    for cid, r in zip(ids, rows):
                        add(channel_id=cid, log_time=t, publish_time=t, data=r[j])
            self.messages_written += len(ts) * len(series)
            if progress is not None:
                progress(len(ts))

    # ------------------------------------------------------------------ metadata, end
    def write_test(self, window):
        rec = window.metadata_record() if hasattr(window, "metadata_record") else window
        self._mcap.add_metadata(TEST_RECORD, {str(k): str(v) for k, v in rec.items()})

    def write_campaign(self, meta: dict):
        self._mcap.add_metadata(CAMPAIGN_RECORD, {str(k): str(v) for k, v in meta.items()})

    def flush(self):
        if not self._closed:
            self._mcap.flush()

    def close(self):
        """Finish the file (summary, footer); safe to call twice, e.g. from a signal handler."""
        if self._closed:
            return
        self._closed = True
        try:
            self._mcap.finish()
        finally:
            self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def write_campaign_file(path, campaign: Campaign, windows=None, command: bool = False,
                        extra_forces=None, meta=None, clock: bool = False,
                        progress=None, engine: str = "fast") -> int:
    """Write a whole Campaign (continuous arrays + test records) in one go; returns samples."""
    extra_forces = extra_forces or {}
    with CampaignWriter(path, command=command, clock=clock,
                        extra_force_topics=tuple(extra_forces), engine=engine) as w:
        w.write_campaign(meta if meta is not None else campaign.meta)
        d_command = getattr(campaign, "d_command", None)
        w.write_arrays(campaign.t_ns, campaign.d, campaign.f, d_command=d_command,
                       extra_forces=extra_forces, progress=progress)
        for rec in (windows if windows is not None else campaign.tests):
            w.write_test(rec if hasattr(rec, "metadata_record") else test_metadata(rec))
    return len(campaign.t_ns)


def test_metadata(test: TestRecord) -> dict:
    from ..rig.program import metadata_string

    out = {"id": test.id, "kind": test.kind, "start_ns": str(test.start_ns),
           "end_ns": str(test.end_ns), "aborted": "true" if test.aborted else "false"}
    for k, v in test.meta.items():
        if k not in out:
            out[k] = metadata_string(v)
    return out


test_metadata.__test__ = False


# ============================================================================ reading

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


def _parse_value(v: str):
    if v in ("true", "false"):
        return v == "true"
    try:
        return int(v) if v.lstrip("-").isdigit() else float(v)
    except ValueError:
        pass
    if v.startswith("["):
        try:
            return json.loads(v)
        except ValueError:
            pass
    return v


def _first_by_stamp(ts, vs):
    """Stamps sorted, each once, with the value of its first occurrence in file order."""
    ts = np.asarray(ts, dtype=np.int64)
    vs = np.asarray(vs, dtype=float)
    if len(ts) < 2 or np.all(ts[1:] > ts[:-1]):  # the usual case: already so
        return ts, vs
    t, i = np.unique(ts, return_index=True)
    return t, vs[i]


def _pair(ts_a, va, ts_b, vb):
    """Samples present on both topics, by stamp (first occurrence of a repeated stamp)."""
    ta, va = _first_by_stamp(ts_a, va)
    tb, vb = _first_by_stamp(ts_b, vb)
    if np.array_equal(ta, tb):
        return ta, va, vb
    t, ja, jb = np.intersect1d(ta, tb, assume_unique=True, return_indices=True)
    return t, va[ja], vb[jb]


class _Collected:
    """What a pass over a log yields, whichever engine made it."""

    def __init__(self, keys):
        self.parts = {k: ([], []) for k in keys}
        self.topics = {}          # channel id -> topic
        self.tests_meta, self.campaign_meta = [], {}
        self.complete, self.error, self.n_messages = False, "", 0

    def metadata(self, name, meta):
        if name == TEST_RECORD:
            self.tests_meta.append(dict(meta))
        elif name == CAMPAIGN_RECORD:
            self.campaign_meta = dict(meta)

    def arrays(self, key):
        ts, vs = self.parts[key]
        if not ts:
            return np.empty(0, dtype=np.int64), np.empty(0)
        if isinstance(ts[0], np.ndarray):
            return np.concatenate(ts), np.concatenate(vs)
        return np.asarray(ts, dtype=np.int64), np.asarray(vs, dtype=float)


def _check_channel(path, topic, encoding, schema, want):
    """The type a wanted topic must have; BadInput if it has another."""
    need = JOINT_STATE if want in ("d", "c", "e") else WRENCH_STAMPED
    name = schema.name if schema is not None else "<no schema>"
    if name.replace("/msg/", "/") != need.replace("/msg/", "/") or encoding != "cdr":
        raise BadInput(f"{path}: topic {topic} has type {name} ({encoding}), "
                       f"expected {need} (cdr)")
    return need


class _FastScanner(Scanner):
    def __init__(self, path, wanted, joint_name, out: _Collected):
        self.path, self.wanted, self.joint, self.out = path, wanted, joint_name, out
        self.schemas, self.decoders = {}, {}

    def schema(self, rec):
        self.schemas.setdefault(rec.id, rec)

    def channel(self, rec):
        if rec.id in self.out.topics:
            return  # the summary repeats the channels
        self.out.topics[rec.id] = rec.topic
        want = self.wanted.get(rec.topic)
        if want is None:
            return
        sc = self.schemas.get(rec.schema_id)
        need = _check_channel(self.path, rec.topic, rec.message_encoding, sc, want)
        joint = self.joint
        layout = (lambda b: cdr_fast.joint_layout(b, joint)) if need == JOINT_STATE \
            else cdr_fast.wrench_layout
        if want == "e":
            layout = lambda b: cdr_fast.joint_effort_layout(b, joint)  # noqa: E731
        slow = _LazySlow(sc.name, sc.data, joint, "effort" if want == "e" else "position")
        self.decoders[rec.id] = (want, layout, slow)

    def metadata(self, name, meta):
        self.out.metadata(name, meta)

    def wants(self, channel_id):
        return channel_id in self.decoders

    def messages(self, channel_id, buf, offsets):
        key, layout, slow = self.decoders[channel_id]
        stamps, values = cdr_fast.decode_batch(buf, offsets, layout, slow)
        ts, vs = self.out.parts[key]
        ts.append(stamps)
        vs.append(values)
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


def _collect_fast(path, fh, size, wanted, joint_name) -> _Collected:
    out = _Collected(wanted.values())
    scanner = _FastScanner(path, wanted, joint_name, out)
    out.complete, out.error = scan_file(fh, size, scanner, min(RECORD_SIZE_LIMIT, size))
    return out


def _collect_mcap(path, fh, size, wanted, joint_name) -> _Collected:
    """The mcap library's StreamReader, record by record (the reference path, and the
    path before cdr_fast: kept for benchmarks and equivalence tests)."""
    out = _Collected(wanted.values())
    schemas, channels = {}, {}
    reader = StreamReader(fh, record_size_limit=min(RECORD_SIZE_LIMIT, size))
    try:
        for rec in reader.records:
            if isinstance(rec, McapMessage):
                ch = channels.get(rec.channel_id)
                key = ch[1] if ch else None
                if key is None:
                    continue
                stamp, value = ch[2](rec.data)
                ts, vs = out.parts[key]
                ts.append(stamp)
                vs.append(value)
                out.n_messages += 1
            elif isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                out.topics.setdefault(rec.id, rec.topic)
                want = wanted.get(rec.topic)
                if want is None:
                    channels[rec.id] = (rec.topic, None, None)
                    continue
                need = _check_channel(path, rec.topic, rec.message_encoding,
                                      schemas.get(rec.schema_id), want)
                dec = (lambda b: _cdr_joint_position(b, joint_name)) if need == JOINT_STATE \
                    else _cdr_wrench_force_x
                if want == "e":
                    dec = _LazySlow(schemas[rec.schema_id].name, schemas[rec.schema_id].data,
                                    joint_name, "effort")
                channels[rec.id] = (rec.topic, want, dec)
            elif isinstance(rec, Metadata):
                out.metadata(rec.name, rec.metadata)
            elif isinstance(rec, Footer):
                out.complete = True
    except BadInput:
        raise
    except Exception as exc:  # noqa: BLE001 - a damaged tail: keep what was read
        out.error = type(exc).__name__
    return out


def read_campaign(path, displacement_topic: str = "/displacement", force_topic: str = "/force",
                  command_topic: str = "/displacement_command", joint_name: str = "axial",
                  extra_force_topics=(), engine: str = "fast",
                  effort_topic: str = "/effort") -> Campaign:
    """A campaign log -> Campaign (tests from the records, else found from the signal).
    engine "mcap" reads it with the mcap library's StreamReader instead (slower; same
    result). A multi-joint log (no `force_topic`, JointState efforts on `effort_topic`):
    the joint `joint_name`, at the stamps whose messages carry it (joint_logs.py)."""
    path = str(path)
    try:
        size = os.path.getsize(path)
        fh = open(path, "rb")
    except OSError as exc:
        raise BadInput(f"{path}: cannot read log ({exc.strerror})") from None
    wanted = {displacement_topic: "d", force_topic: "f", command_topic: "c", effort_topic: "e"}
    for t in extra_force_topics:
        wanted[t] = "x:" + t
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
        got = collect(path, fh, size, wanted, joint_name)
    error = got.error
    dts, dvs = got.arrays("d")
    fts, fvs = got.arrays("f")
    multi = not len(fts) and len(got.arrays("e")[0]) > 0
    if multi:
        from .joint_logs import joint_samples

        force_topic = effort_topic
        dts, dvs, fts, fvs = joint_samples(path, joint_name, displacement_topic, dts, dvs,
                                           *got.arrays("e"))
    if not len(dts) and not len(fts):
        if error:
            raise BadInput(f"{path}: truncated or damaged MCAP file ({error.split(':')[0]}) "
                           f"with no complete messages on {displacement_topic} / "
                           f"{force_topic}")
        topics = sorted(set(got.topics.values()))
        raise BadInput(f"{path}: no messages on {displacement_topic} and {force_topic} "
                       f"(topics in the file: {', '.join(topics) or 'none'})")
    if not len(dts) or not len(fts):
        missing = displacement_topic if not len(dts) else force_topic
        raise BadInput(f"{path}: no messages on {missing}")
    t_ns, d, f = _pair(dts, dvs, fts, fvs)
    if len(t_ns) == 0:
        raise BadInput(f"{path}: no {force_topic} stamp matches a {displacement_topic} stamp")
    recovered = ""
    if not got.complete:
        recovered = (f"recovered {len(t_ns)} samples ({got.n_messages} messages) up to "
                     f"t = {t_ns[-1] * 1e-9:.3f} s from an unfinished file"
                     + (f" ({error} at the damaged tail)"
                        if error and error != CUT_AT_RECORD else ""))
    d_command = _on_stamps(*got.arrays("c"), t_ns)
    extra = {}
    for topic in extra_force_topics:
        vals = _on_stamps(*got.arrays("x:" + topic), t_ns)
        if vals is not None:
            extra[topic] = vals
    meta = dict(got.campaign_meta, joint=joint_name) if multi else got.campaign_meta
    campaign = Campaign(t_ns=t_ns, d=d, f=f, tests=[], meta=meta, source=path,
                        recovered=recovered, d_command=d_command, extra_forces=extra)
    if got.tests_meta:
        campaign.tests = _tests_from_records(campaign, got.tests_meta, d_command, path)
    else:
        from .segment import find_tests

        campaign.tests = find_tests(campaign)
    return campaign


def _on_stamps(ts, vs, t_ns):
    """A topic's values at the stamps t_ns (NaN where it has none); None if it is empty."""
    if not len(ts):
        return None
    tc, vc = _first_by_stamp(ts, vs)
    if np.array_equal(tc, t_ns):
        return vc
    pos = np.clip(np.searchsorted(tc, t_ns), 0, len(tc) - 1)
    out = vc[pos]
    out[tc[pos] != t_ns] = np.nan
    return out


def _tests_from_records(campaign: Campaign, records, d_command, path):
    tests = []
    for i, rec in enumerate(records):
        try:
            start, end = int(rec["start_ns"]), int(rec["end_ns"])
        except (KeyError, ValueError):
            raise BadInput(f"{path}: bushing_ros.test record #{i + 1} lacks integer "
                           f"start_ns/end_ns") from None
        i0 = int(np.searchsorted(campaign.t_ns, start))
        i1 = int(np.searchsorted(campaign.t_ns, end, side="right"))
        if i1 <= i0:
            continue  # the test lies beyond what the file holds (a recovered file)
        meta = {k: _parse_value(v) for k, v in rec.items()
                if k not in ("id", "kind", "start_ns", "end_ns", "aborted")}
        tests.append(TestRecord(
            id=rec.get("id", f"test_{i + 1:02d}"), kind=rec.get("kind", "unknown"),
            t_ns=campaign.t_ns[i0:i1], d=campaign.d[i0:i1], f=campaign.f[i0:i1], meta=meta,
            source=path, aborted=rec.get("aborted") == "true",
            d_command=None if d_command is None else d_command[i0:i1]))
    return tests
