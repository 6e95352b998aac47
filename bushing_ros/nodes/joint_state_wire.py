"""JointState on the wire: the fields the node reads from serialized input, and its answers.

The node takes `displacement` serialized (rclpy's raw subscription) and answers with serialized
bytes: turning 40 names into Python strings and back, for every message, costs more than the
bushing's whole step. Only what the node needs is read: the stamp, the names (kept as their CDR
bytes; the same bytes as the last message mean the same names, so nothing is decoded), the
positions. The answer is a JointState with the same stamp, the given names and `effort`,
written in plain little-endian CDR (what rmw_fastrtps writes); a subscriber's deserialiser reads
it as any other. Plain CDR of either endianness is read here; bytes in another encoding
(XCDR2, parameter lists) give None and the node deserialises them with rclpy (nothing is lost);
plain CDR that is malformed gives None too, and is dropped.

The WrenchStamped answer of a joint (`force`, wrench.force.x) is written the same way.

CDR (XCDR1) as ROS 2 uses it: a 4-byte encapsulation header, then the fields aligned to their
size relative to the body; a string is a uint32 length (NUL included), the bytes and the NUL; a
sequence a uint32 count and its items.
"""

import struct

import numpy as np

_LE = b"\x00\x01\x00\x00"             # encapsulation: plain CDR, little endian
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_COUNTS = struct.Struct("<III")
_WRENCH = struct.Struct("<6d")
_BIG = (struct.Struct(">I"), struct.Struct(">iI"), ">f8")
_LITTLE = (_U32, _STAMP, "<f8")
_PAD = (b"", b"\x00", b"\x00\x00", b"\x00\x00\x00", b"\x00" * 4, b"\x00" * 5, b"\x00" * 6,
        b"\x00" * 7)


def _pad(body_len: int, n: int) -> int:
    """Bytes of padding that align a body offset to n."""
    return -body_len % n


def plain(data: bytes) -> bool:
    """Plain CDR of either endianness, what `read` reads: bytes of it that `read` refuses are
    no JointState. (rclpy's deserialiser is not asked about them: it says so on stderr,
    unthrottled, and a run of forged big-endian messages was seen to crash it.)"""
    return data[:1] == b"\x00" and data[1:2] in (b"\x00", b"\x01")


def read(data: bytes):
    """(stamp ns, stamp bytes, names bytes, positions) of a JointState's CDR bytes, or None.

    The stamp bytes are header.stamp (sec int32, nanosec uint32) and the names bytes the
    whole `name` sequence (its count, then each string), both little endian as `write` takes
    them (as sent, or re-encoded from big endian), for `names_of`; positions is a float64
    array of its own (aligned, writable).
    """
    size = len(data)
    if size < 24 or not plain(data):
        return None
    big = data[1] == 0
    u32, stamp_s, f8 = _BIG if big else _LITTLE
    sec, nanosec = stamp_s.unpack_from(data, 4)
    n = u32.unpack_from(data, 12)[0]    # a string of length 0 (no NUL): empty, as Fast CDR
    o = 16 + n
    o += -(o - 4) % 4
    start = o
    if o + 4 > size:
        return None
    count = u32.unpack_from(data, o)[0]
    o += 4
    if count > (size - o) // 4:       # each name: at least its length
        return None
    for _ in range(count):
        o += -(o - 4) % 4
        if o + 4 > size:
            return None
        n = u32.unpack_from(data, o)[0]
        o += 4 + n
        if o > size:
            return None
    names = data[start:o]
    o += -(o - 4) % 4
    if o + 4 > size:
        return None
    npos = u32.unpack_from(data, o)[0]
    o += 4
    if npos:
        o += -(o - 4) % 8
        if npos > (size - o) // 8:
            return None
        positions = np.frombuffer(data, f8, npos, o).astype(float)
    else:
        positions = np.empty(0)
    stamp = data[4:12]
    if big:
        stamp, names = _STAMP.pack(sec, nanosec), names_field(_names(names, u32))
    return sec * 1_000_000_000 + nanosec, stamp, names, positions


def stamp_of(stamp: bytes):
    """(sec, nanosec) of `read`'s stamp bytes."""
    return _STAMP.unpack(stamp)


def stamp_bytes(sec: int, nanosec: int) -> bytes:
    """header.stamp as CDR bytes (what `read` gives and `EffortWriter.write` takes)."""
    return _STAMP.pack(sec, nanosec)


def names_of(names: bytes) -> list:
    """The joint names of a `read` names field, as rclpy reads them: each up to its first NUL
    (a string without one keeps all its bytes), UTF-8 (bad bytes replaced: such a name
    matches no joint anyway)."""
    return _names(names, _U32)


def _names(names: bytes, u32) -> list:
    count = u32.unpack_from(names, 0)[0]
    out, o = [], 4
    for _ in range(count):
        o += -o % 4
        n = u32.unpack_from(names, o)[0]
        raw = names[o + 4:o + 4 + n]
        end = raw.find(b"\x00")
        out.append((raw if end < 0 else raw[:end]).decode("utf-8", "replace"))
        o += 4 + n
    return out


def names_field(names) -> bytes:
    """The CDR `name` sequence of a list of names (starting 4-aligned, as in any JointState)."""
    parts = [_U32.pack(len(names))]
    o = 4
    for name in names:
        raw = name.encode("utf-8") + b"\x00"
        parts.append(_PAD[-o % 4])
        o += -o % 4
        parts.append(_U32.pack(len(raw)))
        parts.append(raw)
        o += 4 + len(raw)
    return b"".join(parts)


class EffortWriter:
    """JointState answers (header.frame_id fixed, stamp and names given, effort) as CDR bytes."""

    def __init__(self, frame_id: str):
        raw = frame_id.encode("utf-8") + b"\x00"
        # body: stamp (8), frame_id (4 + len), padding to 4: then the names field
        self._frame = _U32.pack(len(raw)) + raw + _PAD[_pad(12 + len(raw), 4)]
        self._names_at = 12 + len(raw) + _pad(12 + len(raw), 4)

    def write(self, stamp: bytes, names: bytes, effort: np.ndarray) -> bytes:
        """The answer: `stamp` as `read` gave it, `names` a names field, effort float64."""
        o = self._names_at + len(names)
        pad4 = _pad(o, 4)
        o += pad4 + 12                # position and velocity empty, effort's count
        return b"".join((_LE, stamp, self._frame, names, _PAD[pad4],
                         _COUNTS.pack(0, 0, effort.size), _PAD[_pad(o, 8) if effort.size else 0],
                         effort.astype("<f8", copy=False).tobytes()))


class WrenchWriter:
    """WrenchStamped answers (header.frame_id fixed, stamp given, wrench.force.x) as CDR."""

    def __init__(self, frame_id: str):
        raw = frame_id.encode("utf-8") + b"\x00"
        # body: stamp (8), frame_id (4 + len), padding to 8: then force xyz, torque xyz
        self._frame = _U32.pack(len(raw)) + raw + _PAD[_pad(12 + len(raw), 8)]

    def write(self, stamp: bytes, force_x: float) -> bytes:
        return b"".join((_LE, stamp, self._frame, _WRENCH.pack(force_x, 0.0, 0.0, 0.0, 0.0, 0.0)))
