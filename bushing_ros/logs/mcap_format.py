"""MCAP records as the MCAP specification lays them out: opcodes, the fixed message head, and
the field encodings (length-prefixed strings and maps) packed and parsed without the mcap
library; the chunk compressions the spec names (zstd, lz4: mcap's own dependencies).
`mcap_chunk_writer.py` writes these records, `mcap_scan.py` walks them.
"""

import struct
from dataclasses import dataclass

try:
    import zstandard
except ImportError:  # pragma: no cover - mcap depends on it
    zstandard = None
try:
    import lz4.frame as lz4_frame
except ImportError:  # pragma: no cover
    lz4_frame = None

MAGIC = b"\x89MCAP0\r\n"

OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
OP_CHUNK, OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_ATTACHMENT = 0x06, 0x07, 0x08, 0x09
OP_ATTACHMENT_INDEX, OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX = 0x0A, 0x0B, 0x0C, 0x0D
OP_SUMMARY_OFFSET, OP_DATA_END = 0x0E, 0x0F

# message record: opcode u8, length u64, channel_id u16, sequence u32, log_time u64,
# publish_time u64, data
MESSAGE_HEAD = 31
LOG_TIME_AT, PUBLISH_TIME_AT = 15, 23


def pack_string(text: str) -> bytes:
    """An MCAP string field: uint32 byte length (little-endian), then the UTF-8 bytes."""
    b = text.encode("utf-8")
    return struct.pack("<I", len(b)) + b


def pack_map(d: dict) -> bytes:
    """An MCAP map<string, string> field: uint32 byte length of the body, then each key and
    value as `pack_string`, in the dict's order."""
    body = b"".join(pack_string(k) + pack_string(v) for k, v in d.items())
    return struct.pack("<I", len(body)) + body


def record(opcode: int, body: bytes) -> bytes:
    """A top-level MCAP record: opcode (uint8), body length (uint64), body."""
    return struct.pack("<BQ", opcode, len(body)) + body


def message_record(channel_id: int, log_time: int, publish_time: int, data: bytes,
                   sequence: int = 0) -> bytes:
    """A Message record (opcode 0x05): channel id (uint16), sequence (uint32), log and publish
    time (uint64 ns), then the message data."""
    return struct.pack("<BQHIQQ", OP_MESSAGE, 22 + len(data), channel_id, sequence, log_time,
                       publish_time) + data


class Damaged(Exception):
    """A record that cannot be read; everything before it was."""


@dataclass
class SchemaRec:
    """A Schema record: id, name (the message type), encoding (`ros2msg`), data (the
    definition's bytes)."""
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass
class ChannelRec:
    """A Channel record: id, schema id, topic, message encoding (`cdr`), metadata (string map)."""
    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict


def read_string(b, o):
    """(the string, the offset after it) of the string field at offset `o` of `b`; Damaged if it
    runs past `b`."""
    n = struct.unpack_from("<I", b, o)[0]
    if o + 4 + n > len(b):
        raise Damaged("string runs past its record")
    return bytes(b[o + 4:o + 4 + n]).decode("utf-8"), o + 4 + n


def read_map(b, o):
    """(the dict, the offset after it) of the map field at offset `o` of `b`; Damaged if it runs
    past `b`."""
    n = struct.unpack_from("<I", b, o)[0]
    end = o + 4 + n
    if end > len(b):
        raise Damaged("map runs past its record")
    o += 4
    out = {}
    while o < end:
        k, o = read_string(b, o)
        v, o = read_string(b, o)
        out[k] = v
    return out, end


def parse_schema(body) -> SchemaRec:
    """The Schema record of a record body (no opcode or length); Damaged if a field runs past
    it."""
    sid = struct.unpack_from("<H", body, 0)[0]
    name, o = read_string(body, 2)
    enc, o = read_string(body, o)
    n = struct.unpack_from("<I", body, o)[0]
    if o + 4 + n > len(body):
        raise Damaged("schema data runs past its record")
    return SchemaRec(sid, name, enc, bytes(body[o + 4:o + 4 + n]))


def parse_channel(body) -> ChannelRec:
    """The Channel record of a record body (no opcode or length); Damaged if a field runs past
    it."""
    cid, sid = struct.unpack_from("<HH", body, 0)
    topic, o = read_string(body, 4)
    enc, o = read_string(body, o)
    meta, o = read_map(body, o)
    return ChannelRec(cid, sid, topic, enc, meta)


def parse_metadata(body):
    """(name, {key: value}) of a Metadata record body; Damaged if a field runs past it."""
    name, o = read_string(body, 0)
    meta, _ = read_map(body, o)
    return name, meta

