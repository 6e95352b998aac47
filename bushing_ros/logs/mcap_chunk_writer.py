"""MCAP files written a chunk at a time, with numpy, without the mcap library's per-message
Python work.

`ChunkWriter` writes the file `mcap.writer.Writer` writes for the same calls, byte for byte
(chunked, all indexes, statistics, summary offsets, summary CRC, no data-section CRC; tested
against it), so seeking readers (mcap, mcap_ros2, ros2 bag, Foxglove) open it as before.
Its `add_columns` takes many samples at once: per sample one message on each of a few
channels, all with the sample's stamp as log and publish time.
"""

import struct
import zlib

import numpy as np

from .mcap_format import (
    LOG_TIME_AT,
    MAGIC,
    MESSAGE_HEAD,
    OP_ATTACHMENT_INDEX,
    OP_CHANNEL,
    OP_CHUNK,
    OP_CHUNK_INDEX,
    OP_DATA_END,
    OP_FOOTER,
    OP_HEADER,
    OP_MESSAGE,
    OP_MESSAGE_INDEX,
    OP_METADATA,
    OP_METADATA_INDEX,
    OP_SCHEMA,
    OP_STATISTICS,
    OP_SUMMARY_OFFSET,
    PUBLISH_TIME_AT,
    lz4_frame,
    message_record,
    pack_map,
    pack_string,
    record,
    zstandard,
)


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
        self._out.write(MAGIC + record(OP_HEADER, pack_string(profile) + pack_string(library)))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        sid = len(self._schemas) + 1
        rec = record(OP_SCHEMA, struct.pack("<H", sid) + pack_string(name) + pack_string(encoding)
                     + struct.pack("<I", len(data)) + bytes(data))
        self._schemas.append(rec)
        self._chunk += rec
        return sid

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: dict | None = None) -> int:
        cid = len(self._channels) + 1
        rec = record(OP_CHANNEL, struct.pack("<HH", cid, schema_id) + pack_string(topic)
                     + pack_string(message_encoding) + pack_map(metadata or {}))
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
            rows[:, a + LOG_TIME_AT:a + LOG_TIME_AT + 8] = t_bytes
            rows[:, a + PUBLISH_TIME_AT:a + PUBLISH_TIME_AT + 8] = t_bytes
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
                       + pack_string(self.compression) + struct.pack("<Q", len(packed)) + packed)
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
            + pack_string(self.compression) + struct.pack("<QQ", len(packed), len(data))))
        self._chunk_count += 1
        self._chunk = bytearray()
        self._chunk_messages = 0
        self._chunk_t0 = self._chunk_t1 = 0
        self._chunk_index = {}

    # ---------------------------------------------------------------- metadata, end
    def add_metadata(self, name: str, data: dict):
        rec = record(OP_METADATA, pack_string(name) + pack_map(data))
        at = self._out.tell()
        self._out.write(rec)
        self._metadata_count += 1
        self._metadata_indexes.append(record(OP_METADATA_INDEX,
                                             struct.pack("<QQ", at, len(rec)) + pack_string(name)))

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

