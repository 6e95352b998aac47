"""`logs/cdr_fast`: the fixed-layout numpy decoder against mcap_ros2's decoder, on messages of
other layouts (it falls back to mcap_ros2 for them) and on big-endian CDR written by hand."""

import numpy as np
from mcap_ros2._dynamic import serialize_dynamic

from bushing_ros.logs import cdr_fast
from bushing_ros.logs.campaign_layout import JOINT_STATE, WRENCH_STAMPED
from bushing_ros.logs.msgdefs import full_text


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
