"""`logs/mcap_scan.scan_file`, the project's bounded walk of an MCAP file, against files written
by mcap's own Writer (every compression, chunked or not) and read by mcap's own StreamReader:
every message in order with its stamps and bytes, the metadata records, a file cut anywhere
read as far as its last complete chunk; its limits (a record over the size limit, a chunk over
MAX_CHUNK_BYTES, a compressed frame longer than its chunk says) checked before anything is
decompressed."""

import struct

import numpy as np
import pytest

from bushing_ros.logs.mcap_scan import Scanner, scan_file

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


def _official_file(path, compression, use_chunking, chunk_size=2048, n=300):
    """A file written by mcap's own Writer: two channels, a metadata record, n messages each
    with its own log time and payload. Returns what was written per channel id."""
    from mcap.writer import CompressionType, Writer

    written = {}
    with open(path, "wb") as fh:
        w = Writer(fh, chunk_size=chunk_size, compression=getattr(CompressionType, compression),
                   use_chunking=use_chunking)
        w.start(profile="ros2", library="test")
        sid = w.register_schema("a/B", "ros2msg", b"float64 x")
        cids = [w.register_channel(f"/topic{k}", "cdr", sid) for k in range(2)]
        w.add_metadata("bushing_ros.test", {"id": "t1", "kind": "sine"})
        for i in range(n):
            cid = cids[i % 3 == 0]
            data = struct.pack("<4xd", 0.25 * i) + bytes(i % 5)
            w.add_message(cid, log_time=1_000_000_000 + 7919 * i, data=data,
                          publish_time=5 + i)
            written.setdefault(cid, []).append((1_000_000_000 + 7919 * i, 5 + i, data))
        w.add_metadata("bushing_ros.campaign", {"n": str(n)})
        w.finish()
    return written


class _Collect(Scanner):
    """Every message as (log_time, publish_time, data) per channel id, the channels' topics
    and the metadata records, read back from the offsets `scan_file` hands over."""

    def __init__(self):
        self.channels, self.meta, self.got = {}, [], {}

    def channel(self, rec):
        self.channels[rec.id] = rec.topic

    def metadata(self, name, meta):
        self.meta.append((name, meta))

    def messages(self, channel_id, buf, offsets):
        raw = bytes(buf)
        for o in offsets.tolist():
            n = struct.unpack_from("<Q", raw, o + 1)[0]
            log_t, pub_t = struct.unpack_from("<QQ", raw, o + 15)
            self.got.setdefault(channel_id, []).append((log_t, pub_t, raw[o + 31:o + 9 + n]))


def _scan(path, limit=1 << 30):
    sc = _Collect()
    with open(path, "rb") as fh:
        complete, reason = scan_file(fh, path.stat().st_size, sc, limit)
    return complete, reason, sc


@pytest.mark.parametrize("compression,use_chunking", [("NONE", True), ("ZSTD", True),
                                                      ("LZ4", True), ("NONE", False)])
def test_scan_of_an_official_file_gives_every_message_in_order(tmp_path, compression,
                                                               use_chunking):
    p = tmp_path / "a.mcap"
    written = _official_file(p, compression, use_chunking)
    complete, reason, sc = _scan(p)
    assert complete and reason == ""
    assert sorted(sc.channels.values()) == ["/topic0", "/topic1"]
    assert sc.got == written
    assert [name for name, _ in sc.meta] == ["bushing_ros.test", "bushing_ros.campaign"]
    assert sc.meta[0][1] == {"id": "t1", "kind": "sine"}


def test_a_file_cut_short_gives_the_messages_of_its_complete_chunks(tmp_path):
    """Cut anywhere: the walk is incomplete, says why, and gives each channel's messages of
    every chunk that ended before the cut, as mcap's own StreamReader reads the same prefix."""
    from mcap.records import Message
    from mcap.stream_reader import StreamReader

    p = tmp_path / "a.mcap"
    written = _official_file(p, "ZSTD", True)
    data = p.read_bytes()
    q = tmp_path / "cut.mcap"
    checked = 0
    for cut in np.linspace(9, len(data) - 9, 40).astype(int).tolist():
        q.write_bytes(data[:cut])
        complete, reason, sc = _scan(q)
        assert not complete and reason, cut
        ref = {}
        with open(q, "rb") as fh:
            try:
                for rec in StreamReader(fh).records:
                    if isinstance(rec, Message):
                        ref.setdefault(rec.channel_id, []).append(
                            (rec.log_time, rec.publish_time, bytes(rec.data)))
            except Exception:  # noqa: BLE001 - the reference stops where the file ends
                pass
        assert sc.got == ref, cut
        for cid, msgs in sc.got.items():
            assert msgs == written[cid][:len(msgs)]
        checked += sum(map(len, sc.got.values())) > 0
    assert checked > 20


def test_a_record_over_the_size_limit_ends_the_walk_there(tmp_path):
    p = tmp_path / "a.mcap"
    _official_file(p, "NONE", True, chunk_size=1 << 20)
    complete, reason, sc = _scan(p, limit=4096)
    assert not complete and "runs past the end" in reason and sc.got == {}


def test_a_file_without_the_magic_is_refused_at_once(tmp_path):
    p = tmp_path / "a.mcap"
    p.write_bytes(b"\x89MCAQ0\r\n" + bytes(100))
    assert _scan(p)[:2] == (False, "bad magic")
