"""joint_state_wire: the node's serialized JointState in and out, against rclpy's own
serializer (rmw_fastrtps' type support) as the reference, and against bytes it must refuse."""

import array
import random
import struct

import numpy as np
import pytest

pytest.importorskip("rclpy")
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from bushing_ros.nodes import joint_state_wire as wire  # noqa: E402


def random_joint_state(rng):
    m = JointState()
    m.header.stamp.sec = rng.randint(-2**31, 2**31 - 1)
    m.header.stamp.nanosec = rng.randint(0, 999_999_999)
    m.header.frame_id = "f" * rng.randint(0, 9)       # every alignment of what follows
    k = rng.randint(0, 7)
    m.name = ["".join(rng.choice("ab_1é→") for _ in range(rng.randint(0, 9))) for _ in range(k)]
    m.position = array.array("d", [rng.uniform(-1, 1) for _ in range(rng.choice([0, k, k + 2]))])
    m.velocity = array.array("d", [rng.uniform(-1, 1) for _ in range(rng.randint(0, 3))])
    m.effort = array.array("d", [rng.uniform(-1, 1) for _ in range(rng.randint(0, 3))])
    return m


def cdr(sec, nanosec, frame, names, positions, order=">", encapsulation=b"\x00\x00",
        widest=8):
    """An independent CDR writer for JointState: big endian by default (another middleware
    may send it); XCDR2 is encapsulation 0x0007 with 8-byte values aligned to 4 (widest)."""
    body = bytearray()

    def align(n):
        body.extend(b"\x00" * (-len(body) % min(n, widest)))

    body += struct.pack(order + "iI", sec, nanosec)
    raw = frame.encode() + b"\x00"
    body += struct.pack(order + "I", len(raw)) + raw
    align(4)
    body += struct.pack(order + "I", len(names))
    for name in names:
        align(4)
        raw = name.encode() + b"\x00"
        body += struct.pack(order + "I", len(raw)) + raw
    align(4)
    body += struct.pack(order + "I", len(positions))
    if positions:
        align(8)
        body += struct.pack(f"{order}{len(positions)}d", *positions)
    for _ in range(2):
        align(4)
        body += struct.pack(order + "I", 0)
    return encapsulation + b"\x00\x00" + bytes(body)


def big_endian(sec, nanosec, frame, names, positions):
    return cdr(sec, nanosec, frame, names, positions)


def xcdr2_little(sec, nanosec, frame, names, positions):
    return cdr(sec, nanosec, frame, names, positions, "<", b"\x00\x07", widest=4)


def test_read_gives_what_rclpy_serialized():
    rng = random.Random(7)
    for _ in range(2000):
        m = random_joint_state(rng)
        stamp_ns, stamp, names, positions = wire.read(serialize_message(m))
        assert stamp_ns == m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        assert wire.stamp_of(stamp) == (m.header.stamp.sec, m.header.stamp.nanosec)
        assert wire.names_of(names) == list(m.name)
        assert positions.tolist() == list(m.position)
        assert positions.dtype == np.float64 and positions.flags.aligned
        assert positions.flags.writeable


def test_answers_read_back_by_rclpy_with_the_input_names_or_made_ones():
    rng = random.Random(8)
    for _ in range(2000):
        m = random_joint_state(rng)
        _, stamp, names, _ = wire.read(serialize_message(m))
        frame = "b" * rng.randint(0, 9)
        effort = np.array([rng.uniform(-9, 9) for _ in m.name])
        made = wire.names_field(list(m.name))
        assert wire.names_of(made) == list(m.name) and len(made) == len(names)
        for field in (names, made):
            back = deserialize_message(wire.EffortWriter(frame).write(stamp, field, effort),
                                       JointState)
            assert back.header.stamp == m.header.stamp and back.header.frame_id == frame
            assert back.name == list(m.name) and back.effort.tolist() == effort.tolist()
            assert len(back.position) == 0 and len(back.velocity) == 0


def test_wrench_answers_read_back_by_rclpy():
    rng = random.Random(11)
    for _ in range(500):
        sec, nanosec = rng.randint(-2**31, 2**31 - 1), rng.randint(0, 999_999_999)
        frame = "w" * rng.randint(0, 17)              # every alignment of the doubles
        fx = rng.choice([rng.uniform(-1e4, 1e4), -0.0, 5e-324, 1e308])
        data = wire.WrenchWriter(frame).write(wire.stamp_bytes(sec, nanosec), fx)
        back = deserialize_message(data, WrenchStamped)
        assert (back.header.stamp.sec, back.header.stamp.nanosec) == (sec, nanosec)
        assert back.header.frame_id == frame
        assert struct.pack("<d", back.wrench.force.x) == struct.pack("<d", fx)
        w = back.wrench
        assert [w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z] == [0.0] * 5
        ref = WrenchStamped()
        ref.header.stamp, ref.header.frame_id, ref.wrench.force.x = back.header.stamp, frame, fx
        assert len(serialize_message(ref)) >= len(data)   # rclpy adds tail padding only


def test_stamp_bytes_round_trip():
    for sec, nanosec in ((0, 0), (-1, 999_999_999), (2**31 - 1, 5)):
        assert wire.stamp_of(wire.stamp_bytes(sec, nanosec)) == (sec, nanosec)


def test_big_endian_read_as_rclpy_reads_it_and_answered_little_endian():
    rng = random.Random(10)
    for _ in range(500):
        m = random_joint_state(rng)
        be = big_endian(m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id,
                        list(m.name), list(m.position))
        ref = deserialize_message(be, JointState)       # the independent writer is right
        assert ref.name == list(m.name) and list(ref.position) == list(m.position)
        stamp_ns, stamp, names, positions = wire.read(be)
        assert stamp_ns == m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        assert wire.names_of(names) == list(m.name)
        assert positions.tolist() == list(m.position) and positions.dtype == np.float64
        effort = np.arange(len(m.name), dtype=float)
        back = deserialize_message(wire.EffortWriter("").write(stamp, names, effort),
                                   JointState)
        assert back.header.stamp == m.header.stamp and back.name == list(m.name)
        assert back.effort.tolist() == effort.tolist()
    assert wire.read(b"\x00\x03" + be[2:]) is None       # another encoding: rclpy's
    # XCDR2: positions 4 bytes earlier than plain CDR would put them; rclpy reads it
    x2 = xcdr2_little(3, 4, "abcde", ["left", "right"], [1.5, -2.5])
    assert list(deserialize_message(x2, JointState).position) == [1.5, -2.5]
    assert not wire.plain(x2) and wire.read(x2) is None and wire.plain(be)


def test_names_as_rclpy_reads_strings_without_or_with_early_nuls():
    for raw, name in ((b"ab\x00", "ab"), (b"ab", "ab"), (b"a\x00b\x00", "a"), (b"", ""),
                      (b"\xff\x00", "\ufffd")):
        field = struct.pack("<II", 1, len(raw)) + raw
        assert wire.names_of(field) == [name]
        if b"\xff" not in raw:     # rclpy refuses bad UTF-8; the node keeps it unmatched
            data = (b"\x00\x01\x00\x00" + struct.pack("<iII", 1, 2, 1) + b"\x00\x00\x00\x00"
                    + field + b"\x00" * (-len(raw) % 4) + b"\x00" * 12)
            assert deserialize_message(data, JointState).name == [name]
            assert wire.names_of(wire.read(data)[2]) == [name]


def test_other_encodings_and_cut_or_forged_bytes_are_refused_never_raised():
    rng = random.Random(9)
    for _ in range(300):
        data = serialize_message(random_joint_state(rng))
        full = wire.read(data)
        for cut in range(len(data)):
            got = wire.read(data[:cut])      # None, or the same fields (only a tail was cut)
            assert got is None or (got[:3] == full[:3]
                                   and got[3].tolist() == full[3].tolist()), cut
        for _ in range(20):                  # one byte changed anywhere: never an exception
            forged = bytearray(data)
            forged[rng.randrange(len(data))] = rng.randrange(256)
            wire.read(bytes(forged))
            forged[1] = 0                    # and the same bytes read as big endian
            wire.read(bytes(forged))
    # a count the bytes cannot hold is refused before anything is allocated for it
    head = b"\x00\x01\x00\x00" + struct.pack("<iII", 1, 2, 1) + b"\x00\x00\x00\x00"
    for count in (10**6, 2**32 - 1):
        assert wire.read(head + struct.pack("<I", count) + b"\x00" * 16) is None
    names = struct.pack("<IIcxxx", 1, 2, b"a")
    assert wire.read(head + names + struct.pack("<I", 2**31) + b"\x00" * 16) is None
