"""`logs/mcap_scan.scan_file`, the project's bounded walk of an MCAP file: its limits (a chunk
over MAX_CHUNK_BYTES, a compressed frame longer than its chunk says) checked before anything is
decompressed."""

import struct

import pytest

MiB = 1 << 20


def test_mcap_chunk_size_limit_is_checked_before_decompressing():
    from bushing_ros.logs import mcap_scan as mr

    body = struct.pack("<QQQI", 0, 0, mr.MAX_CHUNK_BYTES + 1, 0) + struct.pack("<I", 0) \
        + struct.pack("<Q", 0)
    with pytest.raises(mr.Damaged, match="over the limit"):
        mr._open_chunk(body, True)


def test_mcap_lz4_frame_longer_than_its_chunk_is_damage():
    import lz4.frame

    from bushing_ros.logs import mcap_scan as mr

    packed = lz4.frame.compress(bytes(10 * MiB))
    with pytest.raises(mr.Damaged, match="lz4"):
        mr._decompress("lz4", packed, MiB)
    assert mr._decompress("lz4", packed, 10 * MiB) == bytes(10 * MiB)
