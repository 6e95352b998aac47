"""`logs/mcap_chunk_writer.ChunkWriter` against mcap's own Writer: the same bytes for any chunk
size and compression, random message sizes, channels registered late, metadata between chunks,
columns added in bulk."""

import io

import numpy as np
import pytest
from mcap.writer import CompressionType, Writer

from bushing_ros.logs.mcap_chunk_writer import ChunkWriter


@pytest.mark.parametrize("chunk_size,compression", [(1, "zstd"), (777, "lz4"), (5000, ""),
                                                    (1 << 20, "zstd")])
def test_chunk_writer_bytes_equal_mcap_writer_any_sizes(chunk_size, compression):
    """Random message sizes, channels registered late, metadata between chunks."""
    comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
            "": CompressionType.NONE}[compression]
    outs = []
    for make in (lambda s: Writer(s, chunk_size=chunk_size, compression=comp),
                 lambda s: ChunkWriter(s, chunk_size=chunk_size, compression=compression)):
        rng = np.random.default_rng(7)
        stream = io.BytesIO()
        w = make(stream)
        w.start(profile="ros2", library="t")
        s1 = w.register_schema("a/msg/A", "ros2msg", b"float64 x\n" * 50)
        c1 = w.register_channel("/a", "cdr", s1, {"k": "v"})
        t = 0
        for i in range(300):
            if i == 120:
                c2 = w.register_channel("/b", "cdr", s1, {})
                w.add_metadata("m", {"i": str(i)})
            cid = c1 if i < 120 or i % 3 else c2
            data = rng.integers(0, 256, int(rng.integers(0, 90)), dtype=np.uint8).tobytes()
            w.add_message(channel_id=cid, log_time=t, data=data, publish_time=t + 1)
            t += int(rng.integers(0, 5))
        ts = t + np.arange(250, dtype=np.int64) * 3
        cols = [rng.integers(0, 256, (250, 17), dtype=np.uint8),
                rng.integers(0, 256, (250, 40), dtype=np.uint8)]
        if isinstance(w, ChunkWriter):
            w.add_columns([c2, c1], ts, cols)
        else:
            for i, tt in enumerate(ts.tolist()):
                for cid, col in zip((c2, c1), cols):
                    w.add_message(channel_id=cid, log_time=tt, data=col[i].tobytes(),
                                  publish_time=tt)
        w.add_message(channel_id=c1, log_time=3, data=b"late", publish_time=3)
        w.finish()
        outs.append(stream.getvalue())
    assert outs[0] == outs[1]
