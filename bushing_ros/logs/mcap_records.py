"""MCAP records written and scanned a chunk at a time, with numpy, without the mcap library's
per-message Python work.

`ChunkWriter` writes the file `mcap.writer.Writer` writes for the same calls, byte for byte
(chunked, all indexes, statistics, summary offsets, summary CRC, no data-section CRC; tested
against it), so seeking readers (mcap, mcap_ros2, ros2 bag, Foxglove) open it as before.
Its `add_columns` takes many samples at once: per sample one message on each of a few
channels, all with the sample's stamp as log and publish time.

`scan_file` walks a file's top-level records in order and hands the callbacks every schema,
channel and metadata record and, per chunk and channel, the offsets of the message records in
the decompressed chunk (from the chunk's message indexes when they check out, else by walking
the chunk record by record). It stops at the first damaged record and reports why, so a file
cut short (SIGKILL) yields every complete chunk before the cut.
"""

import re
import struct
import zlib
from dataclasses import dataclass

import numpy as np

from ..errors import BadInput

try:
    import zstandard
except ImportError:  # pragma: no cover - mcap depends on it
    zstandard = None
try:
    import lz4.frame as lz4_frame
except ImportError:  # pragma: no cover
    lz4_frame = None

MAGIC = b"\x89MCAP0\r\n"
CUT_AT_RECORD = "file ends without a footer"  # scan_file's reason for a clean cut

OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
OP_CHUNK, OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_ATTACHMENT = 0x06, 0x07, 0x08, 0x09
OP_ATTACHMENT_INDEX, OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX = 0x0A, 0x0B, 0x0C, 0x0D
OP_SUMMARY_OFFSET, OP_DATA_END = 0x0E, 0x0F

# message record: opcode u8, length u64, channel_id u16, sequence u32, log_time u64,
# publish_time u64, data
MESSAGE_HEAD = 31
_LOG_TIME_AT, _PUBLISH_TIME_AT = 15, 23


def _s(text: str) -> bytes:
    b = text.encode("utf-8")
    return struct.pack("<I", len(b)) + b


def _map(d: dict) -> bytes:
    body = b"".join(_s(k) + _s(v) for k, v in d.items())
    return struct.pack("<I", len(body)) + body


def record(opcode: int, body: bytes) -> bytes:
    return struct.pack("<BQ", opcode, len(body)) + body


def message_record(channel_id: int, log_time: int, publish_time: int, data: bytes,
                   sequence: int = 0) -> bytes:
    return struct.pack("<BQHIQQ", OP_MESSAGE, 22 + len(data), channel_id, sequence, log_time,
                       publish_time) + data


class _ChannelIndex:
    """One channel's message index entries in the chunk being built, in insertion order."""

    __slots__ = ("times", "offsets", "pending_t", "pending_o")

    def __init__(self):
        self.times, self.offsets, self.pending_t, self.pending_o = [], [], [], []

    def add(self, t: int, off: int):
        self.pending_t.append(t)
        self.pending_o.append(off)

    def _settle(self):
        if self.pending_t:
            self.times.append(np.array(self.pending_t, dtype="<u8"))
            self.offsets.append(np.array(self.pending_o, dtype="<u8"))
            self.pending_t, self.pending_o = [], []

    def extend(self, t: np.ndarray, off: np.ndarray):
        self._settle()
        self.times.append(t)
        self.offsets.append(off)

    def record(self, channel_id: int) -> bytes:
        self._settle()
        pairs = np.empty(sum(len(t) for t in self.times), dtype=[("t", "<u8"), ("o", "<u8")])
        pairs["t"] = np.concatenate(self.times)
        pairs["o"] = np.concatenate(self.offsets)
        raw = pairs.tobytes()
        return record(OP_MESSAGE_INDEX, struct.pack("<HI", channel_id, len(raw)) + raw)


class ChunkWriter:
    """`mcap.writer.Writer`'s output for our calls, built per chunk (see module doc).

    `stream` needs write(bytes) and tell(); every finished chunk and its message indexes go out
    in one write, every metadata record in another, so what is on disk after a kill ends at a
    record boundary up to the write in flight."""

    def __init__(self, stream, chunk_size: int = 1024 * 1024, compression: str = "zstd"):
        if compression not in ("zstd", "lz4", ""):
            raise ValueError(f"unknown compression {compression!r}")
        self._out = stream
        self.chunk_size = int(chunk_size)
        self.compression = compression
        self._zstd = zstandard.ZstdCompressor(level=3) if compression == "zstd" else None
        self._schemas, self._channels = [], []
        self._chunk = bytearray()
        self._chunk_messages = 0
        self._chunk_t0 = self._chunk_t1 = 0
        self._chunk_index: dict[int, _ChannelIndex] = {}
        self._chunk_indexes, self._metadata_indexes = [], []
        self._counts: dict[int, int] = {}
        self.message_count = 0
        self._t_min = self._t_max = 0
        self._metadata_count = 0
        self._chunk_count = 0

    # ---------------------------------------------------------------- set-up records
    def start(self, profile: str = "", library: str = ""):
        self._out.write(MAGIC + record(OP_HEADER, _s(profile) + _s(library)))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        sid = len(self._schemas) + 1
        rec = record(OP_SCHEMA, struct.pack("<H", sid) + _s(name) + _s(encoding)
                     + struct.pack("<I", len(data)) + bytes(data))
        self._schemas.append(rec)
        self._chunk += rec
        return sid

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: dict | None = None) -> int:
        cid = len(self._channels) + 1
        rec = record(OP_CHANNEL, struct.pack("<HH", cid, schema_id) + _s(topic)
                     + _s(message_encoding) + _map(metadata or {}))
        self._channels.append(rec)
        self._chunk += rec
        return cid

    # ---------------------------------------------------------------- messages
    def _note_times(self, t_lo: int, t_hi: int):
        if self._chunk_messages == 0:
            self._chunk_t0, self._chunk_t1 = t_lo, max(0, t_hi)
        else:
            self._chunk_t0 = min(self._chunk_t0, t_lo)
            self._chunk_t1 = max(self._chunk_t1, t_hi)
        if self.message_count == 0:
            self._t_min, self._t_max = t_lo, max(0, t_hi)
        else:
            self._t_min = min(self._t_min, t_lo)
            self._t_max = max(self._t_max, t_hi)

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int,
                    sequence: int = 0):
        self._note_times(log_time, log_time)
        idx = self._chunk_index.get(channel_id)
        if idx is None:
            idx = self._chunk_index[channel_id] = _ChannelIndex()
        idx.add(log_time, len(self._chunk))
        self._chunk += message_record(channel_id, log_time, publish_time, data, sequence)
        self._chunk_messages += 1
        self.message_count += 1
        self._counts[channel_id] = self._counts.get(channel_id, 0) + 1
        if len(self._chunk) > self.chunk_size:
            self._finish_chunk()

    def add_columns(self, channel_ids, t_ns, datas):
        """Samples i = 0..n-1, each one message per column j on channel_ids[j] with data
        datas[j][i] (an (n, L_j) uint8 array) and log/publish time t_ns[i]; in the order
        (sample, column), with chunk boundaries exactly where add_message would put them."""
        channel_ids = [int(c) for c in channel_ids]
        if len(set(channel_ids)) != len(channel_ids):
            raise ValueError("one column per channel")
        t_ns = np.ascontiguousarray(t_ns, dtype=np.int64)
        n, p = len(t_ns), len(channel_ids)
        if n == 0:
            return
        if t_ns.min() < 0:
            raise ValueError("log times must be >= 0")
        sizes = [MESSAGE_HEAD + d.shape[1] for d in datas]
        starts = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        row = int(starts[-1])
        rows = np.empty((n, row), dtype=np.uint8)
        t_bytes = t_ns.astype("<u8").view(np.uint8).reshape(n, 8)
        for j, (cid, d) in enumerate(zip(channel_ids, datas)):
            a = int(starts[j])
            rows[:, a:a + 15] = np.frombuffer(struct.pack("<BQHI", OP_MESSAGE, sizes[j] - 9,
                                                          cid, 0), dtype=np.uint8)
            rows[:, a + _LOG_TIME_AT:a + _LOG_TIME_AT + 8] = t_bytes
            rows[:, a + _PUBLISH_TIME_AT:a + _PUBLISH_TIME_AT + 8] = t_bytes
            rows[:, a + MESSAGE_HEAD:a + sizes[j]] = d
        flat = rows.reshape(-1)
        ends_in_row = starts[1:]
        total = n * p
        k0 = 0
        while k0 < total:
            pos0 = (k0 // p) * row + int(starts[k0 % p])
            # the chunk closes after the first message whose end passes `limit`
            limit = self.chunk_size - len(self._chunk) + pos0
            if limit < pos0:
                k = k0
            else:
                i, rem = divmod(limit, row)
                k = max(k0, i * p + int(np.searchsorted(ends_in_row, rem, side="right")))
            k1 = min(k + 1, total)
            self._append_columns(channel_ids, t_ns, flat, starts, row, k0, k1)
            if k < total:
                self._finish_chunk()
            k0 = k1

    def _append_columns(self, channel_ids, t_ns, flat, starts, row, k0, k1):
        p = len(channel_ids)
        pos0 = (k0 // p) * row + int(starts[k0 % p])
        pos1 = (k1 // p) * row + int(starts[k1 % p])
        base = len(self._chunk) - pos0
        i_lo, i_hi = k0 // p, (k1 - 1) // p
        ts = t_ns[i_lo:i_hi + 1]
        self._note_times(int(ts.min()), int(ts.max()))
        for step in range(p):
            j = (k0 + step) % p
            first = i_lo if j >= k0 % p else i_lo + 1   # first sample with message (i, j) >= k0
            last = (k1 - 1 - j) // p                    # last sample with i*p + j < k1
            if last < first:
                continue
            cid = channel_ids[j]
            idx = self._chunk_index.get(cid)
            if idx is None:
                idx = self._chunk_index[cid] = _ChannelIndex()
            i = np.arange(first, last + 1, dtype=np.int64)
            idx.extend(t_ns[first:last + 1].astype("<u8"),
                       (base + i * row + int(starts[j])).astype("<u8"))
            self._counts[cid] = self._counts.get(cid, 0) + len(i)
        self._chunk += flat[pos0:pos1].data
        self._chunk_messages += k1 - k0
        self.message_count += k1 - k0

    def _finish_chunk(self):
        if self._chunk_messages == 0:
            return
        data = bytes(self._chunk)
        if self.compression == "zstd":
            packed = self._zstd.compress(data)
        elif self.compression == "lz4":
            packed = lz4_frame.compress(data)
        else:
            packed = data
        chunk = record(OP_CHUNK, struct.pack("<QQQI", self._chunk_t0, self._chunk_t1,
                                             len(data), zlib.crc32(data))
                       + _s(self.compression) + struct.pack("<Q", len(packed)) + packed)
        chunk_at = self._out.tell()
        index_at = chunk_at + len(chunk)
        parts, offsets = [], []
        for cid, idx in self._chunk_index.items():
            offsets.append(struct.pack("<HQ", cid, index_at + sum(len(x) for x in parts)))
            parts.append(idx.record(cid))
        indexes = b"".join(parts)
        self._out.write(chunk + indexes)
        offsets = b"".join(offsets)
        self._chunk_indexes.append(record(
            OP_CHUNK_INDEX,
            struct.pack("<QQQQI", self._chunk_t0, self._chunk_t1, chunk_at, len(chunk),
                        len(offsets)) + offsets + struct.pack("<Q", len(indexes))
            + _s(self.compression) + struct.pack("<QQ", len(packed), len(data))))
        self._chunk_count += 1
        self._chunk = bytearray()
        self._chunk_messages = 0
        self._chunk_t0 = self._chunk_t1 = 0
        self._chunk_index = {}

    # ---------------------------------------------------------------- metadata, end
    def add_metadata(self, name: str, data: dict):
        rec = record(OP_METADATA, _s(name) + _map(data))
        at = self._out.tell()
        self._out.write(rec)
        self._metadata_count += 1
        self._metadata_indexes.append(record(OP_METADATA_INDEX,
                                             struct.pack("<QQ", at, len(rec)) + _s(name)))

    def flush(self):
        self._finish_chunk()

    def finish(self):
        self._finish_chunk()
        self._out.write(record(OP_DATA_END, struct.pack("<I", 0)))
        summary_at = self._out.tell()
        groups = []
        counts = b"".join(struct.pack("<HQ", c, n) for c, n in self._counts.items())
        stats = record(OP_STATISTICS, struct.pack(
            "<QHIIIIQQI", self.message_count, len(self._schemas), len(self._channels), 0,
            self._metadata_count, self._chunk_count, self._t_min, self._t_max,
            len(counts)) + counts)
        for opcode, recs in ((OP_SCHEMA, self._schemas), (OP_CHANNEL, self._channels),
                             (OP_STATISTICS, [stats]), (OP_CHUNK_INDEX, self._chunk_indexes),
                             (OP_ATTACHMENT_INDEX, []),
                             (OP_METADATA_INDEX, self._metadata_indexes)):
            groups.append((opcode, b"".join(recs)))
        summary, at = [], summary_at
        offsets = []
        for opcode, body in groups:
            summary.append(body)
            offsets.append(record(OP_SUMMARY_OFFSET, struct.pack("<BQQ", opcode, at,
                                                                 len(body))))
            at += len(body)
        offsets_at = at
        summary_data = b"".join(summary) + b"".join(offsets)
        crc = zlib.crc32(struct.pack("<BQQQ", OP_FOOTER, 20, summary_at, offsets_at),
                         zlib.crc32(summary_data))
        self._out.write(summary_data + record(OP_FOOTER, struct.pack("<QQI", summary_at,
                                                                     offsets_at, crc)) + MAGIC)


# ============================================================================== scanning

class Damaged(Exception):
    """A record that cannot be read; everything before it was."""


@dataclass
class SchemaRec:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass
class ChannelRec:
    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict


def _read_str(b, o):
    n = struct.unpack_from("<I", b, o)[0]
    if o + 4 + n > len(b):
        raise Damaged("string runs past its record")
    return bytes(b[o + 4:o + 4 + n]).decode("utf-8"), o + 4 + n


def _read_map(b, o):
    n = struct.unpack_from("<I", b, o)[0]
    end = o + 4 + n
    if end > len(b):
        raise Damaged("map runs past its record")
    o += 4
    out = {}
    while o < end:
        k, o = _read_str(b, o)
        v, o = _read_str(b, o)
        out[k] = v
    return out, end


def parse_schema(body) -> SchemaRec:
    sid = struct.unpack_from("<H", body, 0)[0]
    name, o = _read_str(body, 2)
    enc, o = _read_str(body, o)
    n = struct.unpack_from("<I", body, o)[0]
    if o + 4 + n > len(body):
        raise Damaged("schema data runs past its record")
    return SchemaRec(sid, name, enc, bytes(body[o + 4:o + 4 + n]))


def parse_channel(body) -> ChannelRec:
    cid, sid = struct.unpack_from("<HH", body, 0)
    topic, o = _read_str(body, 4)
    enc, o = _read_str(body, o)
    meta, o = _read_map(body, o)
    return ChannelRec(cid, sid, topic, enc, meta)


def parse_metadata(body):
    name, o = _read_str(body, 0)
    meta, _ = _read_map(body, o)
    return name, meta


class Scanner:
    """Callbacks of `scan_file`; override what you need."""

    def schema(self, rec: SchemaRec):
        pass

    def channel(self, rec: ChannelRec):
        pass

    def metadata(self, name: str, meta: dict):
        pass

    def wants(self, channel_id: int) -> bool:
        return True

    def messages(self, channel_id: int, buf: np.ndarray, offsets: np.ndarray):
        """Message records of one channel at `offsets` (int64, file order) in `buf` (uint8)."""


_ZSTD = {}
# A chunk's records once decompressed: writers use 64 KiB (ours) to a few MiB (mcap, rosbag2);
# a claim beyond this is refused before anything is allocated.
MAX_CHUNK_BYTES = 64 << 20
MAX_JSON_DEPTH = 32  # test-record values: flat lists of numbers in practice
BATCH_BYTES = 8 << 20  # decompressed chunks decoded together (amortises numpy call overhead)


def _decompress(compression: str, data, size: int) -> bytes:
    """The chunk's records, never more than the `size` bytes its record claims (which the
    caller has bounded): a frame header's own content size is checked against it first,
    since zstd would allocate that much whatever max_output_size says."""
    if compression == "zstd":
        if zstandard is None:
            raise Damaged("zstd chunk but no zstandard module")
        try:
            declared = zstandard.get_frame_parameters(data).content_size
        except zstandard.ZstdError:
            raise Damaged("zstd chunk without a valid frame header") from None
        if declared != zstandard.CONTENTSIZE_UNKNOWN and declared != size:
            raise Damaged(f"zstd frame of {declared} bytes in a chunk of {size}")
        dctx = _ZSTD.get("d")
        if dctx is None:
            dctx = _ZSTD["d"] = zstandard.ZstdDecompressor()
        return dctx.decompress(data, max_output_size=size)
    if compression == "lz4":
        if lz4_frame is None:
            raise Damaged("lz4 chunk but no lz4 module")
        dec = lz4_frame.LZ4FrameDecompressor()
        out = dec.decompress(data, max_length=size)
        if not dec.eof:
            raise Damaged("lz4 frame longer than its chunk says")
        return out
    if compression == "":
        return bytes(data)
    raise Damaged(f"unsupported chunk compression {compression[:40]!r}")


def json_depth(text: str) -> int:
    """How deeply a JSON text nests its arrays/objects (brackets inside strings not counted),
    found without parsing: json.loads recurses once per level."""
    bare = _JSON_STRING.sub("", text).encode("utf-8", "replace")
    b = np.frombuffer(bare, dtype=np.uint8)
    if not len(b):
        return 0
    step = (np.isin(b, _OPENERS).astype(np.int64) - np.isin(b, _CLOSERS).astype(np.int64))
    return int(np.cumsum(step).max(initial=0))


_JSON_STRING = re.compile(r'"(?:[^"\\]|\\.)*"')
_OPENERS = np.frombuffer(b"[{", dtype=np.uint8)
_CLOSERS = np.frombuffer(b"]}", dtype=np.uint8)


def _walk(buf, a: int, b: int, scanner, found: dict):
    """Records in buf[a:b] one by one: schemas/channels to the scanner, message offsets into
    `found` (channel -> list)."""
    o = a
    while o < b:
        if o + 9 > b:
            raise Damaged("record header cut short in a chunk")
        op, n = struct.unpack_from("<BQ", buf, o)
        if o + 9 + n > b:
            raise Damaged("record runs past its chunk")
        if op == OP_MESSAGE:
            if n < 22:
                raise Damaged("message record too short")
            cid = struct.unpack_from("<H", buf, o + 9)[0]
            found.setdefault(cid, []).append(o)
        elif op == OP_SCHEMA:
            scanner.schema(parse_schema(memoryview(buf)[o + 9:o + 9 + n]))
        elif op == OP_CHANNEL:
            scanner.channel(parse_channel(memoryview(buf)[o + 9:o + 9 + n]))
        else:  # a chunk holds schemas, channels and messages only (MCAP spec); zeros or junk
            raise Damaged(f"record of opcode 0x{op:02x} inside a chunk")
        o += 9 + n


def _indexed_offsets(arr: np.ndarray, indexes: dict, scanner):
    """Message offsets per channel from message index entries, checked against the records
    themselves (opcode, channel, length, no overlap); what lies between indexed messages is
    walked record by record. None if the entries do not fit the data."""
    size = len(arr)
    per, all_offs, all_ends = {}, [], []
    heads = np.lib.stride_tricks.sliding_window_view(arr, 11) if size >= 11 else None
    for cid, parts in indexes.items():
        offs = np.concatenate(parts) if len(parts) > 1 else parts[0]
        if len(offs) == 0:
            continue
        if offs.min() < 0 or offs.max() > size - MESSAGE_HEAD:
            return None
        h = heads[offs]  # row gather of the 11-byte record heads
        if np.any(h[:, 0] != OP_MESSAGE) or np.any(h[:, 9:11].copy().view("<u2") != cid):
            return None
        lens = h[:, 1:9].copy().view("<u8").ravel()
        if np.any(lens < 22) or np.any(lens > size):
            return None
        per[cid] = offs
        all_offs.append(offs)
        all_ends.append(offs + 9 + lens.astype(np.int64))
    if not all_offs:
        return None
    offs = np.concatenate(all_offs)
    ends = np.concatenate(all_ends)
    if len(all_offs) > 1 or np.any(offs[1:] < offs[:-1]):
        order = np.argsort(offs, kind="stable")
        offs, ends = offs[order], ends[order]
    if ends[-1] > size or np.any(ends[:-1] > offs[1:]):
        return None
    found = {}
    gap_a = np.concatenate([[0], ends])
    gap_b = np.concatenate([offs, [size]])
    for g in np.flatnonzero(gap_a < gap_b):
        _walk(arr, int(gap_a[g]), int(gap_b[g]), scanner, found)
    for cid, extra in found.items():
        o = per.get(cid)
        extra = np.array(extra, dtype=np.int64)
        per[cid] = extra if o is None else np.sort(np.concatenate([o, extra]))
    return per


def _decode_region(arr: np.ndarray, indexes: dict, scanner):
    per = _indexed_offsets(arr, indexes, scanner) if indexes else None
    if per is None:
        found = {}
        _walk(arr, 0, len(arr), scanner, found)
        per = {cid: np.array(o, dtype=np.int64) for cid, o in found.items()}
    for cid, offs in per.items():
        if not scanner.wants(cid):
            continue
        if len(offs) > 1 and np.any(offs[1:] < offs[:-1]):
            offs = np.sort(offs)
        scanner.messages(cid, arr, offs)


def _open_chunk(body, validate_crc: bool):
    """The decompressed records of a chunk record's body."""
    t0, t1, usize, crc = struct.unpack_from("<QQQI", body, 0)
    if usize > MAX_CHUNK_BYTES:
        raise Damaged(f"chunk claims {usize} bytes uncompressed, over the limit of "
                      f"{MAX_CHUNK_BYTES}")
    comp, o = _read_str(body, 28)
    n = struct.unpack_from("<Q", body, o)[0]
    if o + 8 + n > len(body):
        raise Damaged("chunk data runs past its record")
    buf = _decompress(comp, memoryview(body)[o + 8:o + 8 + n], usize)
    if len(buf) != usize:
        raise Damaged("chunk decompresses to the wrong size")
    if validate_crc and crc and zlib.crc32(buf) != crc:
        raise Damaged("chunk CRC mismatch")
    return buf


def _message_index(body):
    cid, n = struct.unpack_from("<HI", body, 0)
    if 6 + n > len(body) or n % 16:
        raise Damaged("message index runs past its record")
    return cid, np.frombuffer(body, dtype="<u8", count=n // 8, offset=6)[1::2].astype(np.int64)


class _Batch:
    """Decompressed chunks decoded together: their records laid end to end are one valid
    record sequence, their message indexes shifted to match."""

    def __init__(self, scanner):
        self.scanner = scanner
        self.bufs, self.indexes, self.size = [], [], 0

    def add(self, buf: bytes, indexes):
        self.bufs.append(buf)
        self.indexes.append(indexes)
        self.size += len(buf)
        if self.size >= BATCH_BYTES:
            self.flush()

    def flush(self):
        bufs, indexes = self.bufs, self.indexes
        self.bufs, self.indexes, self.size = [], [], 0
        if not bufs:
            return
        if len(bufs) == 1:
            _decode_region(np.frombuffer(bufs[0], dtype=np.uint8),
                           _shifted([indexes[0]], [0]), self.scanner)
            return
        bases = np.cumsum([0] + [len(b) for b in bufs[:-1]]).tolist()
        arr = np.frombuffer(b"".join(bufs), dtype=np.uint8)
        merged = _shifted(indexes, bases)
        try:
            per = _indexed_offsets(arr, merged, self.scanner) if merged else None
        except Damaged:
            per = None
        if per is None:  # find the chunk that does not fit, keeping the ones before it
            for buf, idx in zip(bufs, indexes):
                _decode_region(np.frombuffer(buf, dtype=np.uint8), _shifted([idx], [0]),
                               self.scanner)
            return
        for cid, offs in per.items():
            if self.scanner.wants(cid):
                self.scanner.messages(cid, arr, offs)


def _shifted(index_lists, bases) -> dict:
    out = {}
    for idx, base in zip(index_lists, bases):
        for cid, offs in idx:
            out.setdefault(cid, []).append(offs + base if base else offs)
    return out


def scan_file(fh, size: int, scanner: Scanner, record_size_limit: int,
              validate_crc: bool = True):
    """Walk the file from its start; returns (complete, reason): complete when the footer was
    reached, reason why the walk stopped early ("" if it did not). BadInput raised by the
    scanner passes through; any other failure is damage, and ends the walk there."""
    fh.seek(0)
    if fh.read(len(MAGIC)) != MAGIC:
        return False, "bad magic"
    batch = _Batch(scanner)
    state = {"chunk": None, "indexes": [], "loose": bytearray(), "loose_offs": {}}

    def settle_chunk():
        body, idx = state["chunk"], state["indexes"]
        state["chunk"], state["indexes"] = None, []
        if body is not None:
            batch.add(_open_chunk(body, validate_crc), idx)

    def settle_loose():
        buf, found = state["loose"], state["loose_offs"]
        state["loose"], state["loose_offs"] = bytearray(), {}
        if found:
            arr = np.frombuffer(bytes(buf), dtype=np.uint8)
            for cid, offs in found.items():
                if scanner.wants(cid):
                    scanner.messages(cid, arr, np.array(offs, dtype=np.int64))

    pos, complete, reason = len(MAGIC), False, ""
    try:
        while True:
            head = fh.read(9)
            if len(head) < 9:
                reason = CUT_AT_RECORD if not head else "record cut short"
                break
            op, n = struct.unpack("<BQ", head)
            if n > record_size_limit or pos + 9 + n > size:
                reason = f"record (opcode 0x{op:02x}) runs past the end of the file"
                break
            body = fh.read(n)
            if len(body) < n:
                reason = "record cut short"
                break
            pos += 9 + n
            if op == OP_MESSAGE_INDEX and state["chunk"] is not None:
                state["indexes"].append(_message_index(body))
                continue
            settle_chunk()
            if op == OP_CHUNK:
                state["chunk"] = body
            elif op == OP_MESSAGE:
                if n < 22:
                    raise Damaged("message record too short")
                cid = struct.unpack_from("<H", body, 0)[0]
                state["loose_offs"].setdefault(cid, []).append(len(state["loose"]))
                state["loose"] += head + body
                if len(state["loose"]) > (4 << 20):
                    settle_loose()
            elif op == OP_SCHEMA:
                scanner.schema(parse_schema(body))
            elif op == OP_CHANNEL:
                scanner.channel(parse_channel(body))
            elif op == OP_METADATA:
                scanner.metadata(*parse_metadata(body))
            elif op == OP_FOOTER:
                complete = True
                break
        settle_chunk()
    except BadInput:
        raise
    except Exception as exc:  # noqa: BLE001 - a damaged record: keep what was read before it
        reason = f"{type(exc).__name__}: {exc}".replace("\n", " ")[:200]
    for settle in (batch.flush, settle_loose):
        try:
            settle()
        except BadInput:
            raise
        except Exception as exc:  # noqa: BLE001
            reason = reason or f"{type(exc).__name__}: {exc}".replace("\n", " ")[:200]
            complete = False
    return complete, reason
