"""rosbag2's sqlite3 storage and compressed bags, written by an independent writer (`rosbags`)
and by hand: every storage and compression mode gives the samples the writer was given,
split files and metadata versions 1-9 are one record, Foxy/Dashing table layouts are read,
and damaged or hostile .db3 files are refused in one line."""

import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags_bags import write_rosbags

from bushing_ros.errors import BadInput
from bushing_ros.logs import db3_reader, read_logs

ROOT = Path(__file__).resolve().parent.parent
T0 = 1_700_000_000_000_000_000
N = 1500


@pytest.fixture(scope="module")
def samples():
    rng = np.random.default_rng(3)
    t = T0 + np.arange(N, dtype=np.int64) * 10_000_000
    d = 2e-3 * np.sin(np.arange(N) / 40.0) + rng.normal(0, 1e-6, N)
    f = 300.0 * np.sin(np.arange(N) / 40.0 + 0.3) + rng.normal(0, 0.5, N)
    return t, d, f


def _equal(c, t, d, f):
    assert np.array_equal(c.t_ns, t) and np.array_equal(c.d, d) and np.array_equal(c.f, f)


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
@pytest.mark.parametrize("compression", ["", "file", "message"])
def test_rosbags_bags_of_every_storage_and_compression(tmp_path, samples, storage,
                                                       compression):
    t, d, f = samples
    root = write_rosbags(tmp_path / "bag", t, d, t, f, storage=storage,
                         compression=compression)
    _equal(read_logs(root), t, d, f)
    _equal(read_logs(root / "metadata.yaml"), t, d, f)
    (one,) = [p for p in root.iterdir() if p.name != "metadata.yaml"]
    if compression != "message":      # a bag file alone, by its name
        _equal(read_logs(one), t, d, f)


def _db3(tmp_path, samples, name="bag"):
    t, d, f = samples
    root = write_rosbags(tmp_path / name, t, d, t, f, storage="sqlite3")
    return root, next(root.glob("*.db3"))


def test_split_db3_files_and_metadata_versions_1_to_9(tmp_path, samples):
    t, d, f = samples
    k = N // 2
    root = tmp_path / "split"
    root.mkdir()
    names = []
    for part, sl in enumerate((slice(0, k), slice(k, N))):
        b = write_rosbags(tmp_path / f"p{part}", t[sl], d[sl], t[sl], f[sl])
        names.append(f"split_{part}.db3")
        next(b.glob("*.db3")).rename(root / names[-1])
    info = yaml.safe_load((tmp_path / "p0" / "metadata.yaml").read_text())
    info = info["rosbag2_bagfile_information"]
    for version in range(1, 10):
        meta = {"version": version, "storage_identifier": "sqlite3",
                "relative_file_paths": names,
                "topics_with_message_count": info["topics_with_message_count"]}
        if version >= 3:
            meta.update(compression_format="", compression_mode="")
        if version >= 4 and version % 2:     # `files:` alone, as v4+ also write
            del meta["relative_file_paths"]
            meta["files"] = [{"path": n, "message_count": 2 * k} for n in names]
        (root / "metadata.yaml").write_text(yaml.safe_dump(
            {"rosbag2_bagfile_information": meta}))
        got = read_logs(root)
        _equal(got, t, d, f)
        assert got.from_rest == [0] and got.meta["bag_files"] == names
    (root / "metadata.yaml").unlink()       # without metadata: by split index, said so
    got = read_logs(root)
    _equal(got, t, d, f)
    assert "2 .db3 file(s) in the order of their split index" in got.notes[0]


def _rebuild(src, dst, topics_sql, columns):
    """A copy of a rosbags .db3 with an older release's `topics` table."""
    con = sqlite3.connect(dst)
    con.execute(topics_sql)
    con.execute("CREATE TABLE messages (id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, "
                "timestamp INTEGER NOT NULL, data BLOB NOT NULL)")
    old = sqlite3.connect(src)
    rows = old.execute(f"SELECT {columns} FROM topics").fetchall()
    con.executemany(f"INSERT INTO topics ({columns}) VALUES "
                    f"({','.join('?' * len(rows[0]))})", rows)
    con.executemany("INSERT INTO messages VALUES (?, ?, ?, ?)",
                    old.execute("SELECT id, topic_id, timestamp, data FROM messages"))
    con.commit()
    con.close()
    old.close()


@pytest.mark.parametrize("release,sql,cols", [
    ("dashing", "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT "
     "NOT NULL, serialization_format TEXT NOT NULL)", "id, name, type, serialization_format"),
    ("foxy", "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT "
     "NULL, serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL)",
     "id, name, type, serialization_format, offered_qos_profiles"),
])
def test_older_releases_tables(tmp_path, samples, release, sql, cols):
    t, d, f = samples
    _, db = _db3(tmp_path, samples)
    out = tmp_path / f"{release}.db3"
    _rebuild(db, out, sql, cols)
    _equal(read_logs(out), t, d, f)


def _refused(path, match):
    with pytest.raises(BadInput, match=match) as err:
        read_logs(path)
    assert "\n" not in str(err.value) and str(path) in str(err.value)


def test_truncated_and_damaged_db3_refused(tmp_path, samples):
    _, db = _db3(tmp_path, samples)
    raw = db.read_bytes()
    for k, cut in enumerate((len(raw) // 2, len(raw) - 100, 4096 + 10, 100, 16)):
        p = tmp_path / f"cut{k}.db3"
        p.write_bytes(raw[:cut])
        _refused(p, r"damaged|truncated|not an SQLite|not a rosbag2")
    bad = bytearray(raw)
    rng = np.random.default_rng(0)
    bad[8192:12288] = rng.integers(0, 256, 4096, dtype=np.uint8).tobytes()
    p = tmp_path / "garbage_page.db3"
    p.write_bytes(bytes(bad))
    _refused(p, r"damaged or truncated sqlite3 file")
    p = tmp_path / "empty.db3"
    p.write_bytes(b"")
    _refused(p, "empty file")
    p = tmp_path / "text.db3"
    p.write_bytes(b"not sqlite at all" * 100)
    _refused(p, "not an SQLite file")


def _edit(db, *sql):
    con = sqlite3.connect(db)
    for s in sql:
        con.execute(s)
    con.commit()
    con.close()


@pytest.mark.parametrize("sql,match", [
    (["DROP TABLE messages"], r"no table 'messages'"),
    (["ALTER TABLE messages RENAME TO m", "CREATE VIEW messages AS WITH RECURSIVE c(x) AS "
      "(SELECT 1 UNION ALL SELECT x + 1 FROM c) SELECT x AS id, 1 AS topic_id, x AS "
      "timestamp, x AS data FROM c"], r"no table 'messages' \(a view\)"),
    (["ALTER TABLE topics RENAME COLUMN type TO kind"], r"'topics' lacks column\(s\) type"),
    (["UPDATE messages SET data = 'text' WHERE id = 7"], r"data is not a blob"),
    (["UPDATE messages SET data = randomblob(40) WHERE id % 5 = 0"],
     r"/displacement|/force|a message that is no|stamps"),
    (["UPDATE topics SET name = x'41' WHERE id = 1"], r"name b'A' is not a name"),
])
def test_wrong_schema_and_garbage_rows_refused(tmp_path, samples, sql, match):
    _, db = _db3(tmp_path, samples)
    _edit(db, *sql)
    _refused(db, match)


def test_huge_blobs_and_step_budget_refused_before_reading(tmp_path, samples, monkeypatch):
    _, db = _db3(tmp_path, samples)
    monkeypatch.setattr(db3_reader, "RECORD_SIZE_LIMIT", 10)
    _refused(db, r"a message of \d+ bytes, over the limit of 10")
    monkeypatch.undo()
    monkeypatch.setattr(db3_reader, "STEPS_FLOOR", 0)
    monkeypatch.setattr(db3_reader, "STEPS_PER_BYTE", 0)
    _refused(db, r"takes more steps to read than its size allows")


def test_compressed_bombs_and_non_zstd_refused(tmp_path, samples):
    import zstandard

    from bushing_ros.logs import bag_storage

    t, d, f = samples
    root = write_rosbags(tmp_path / "file", t, d, t, f, compression="file")
    (z,) = root.glob("*.zstd")
    z.write_bytes(b"\x28\xb5\x2f\xfd" + b"junk" * 50)
    _refused(root, r"not zstd-compressed data")
    bomb = zstandard.ZstdCompressor(level=19).compress(bytes(bag_storage.MIN_EXPANSION + 1))
    z.write_bytes(bomb)
    _refused(root, r"decompression bomb")
    root = write_rosbags(tmp_path / "msg", t, d, t, f, compression="message")
    _edit(next(root.glob("*.db3")), "UPDATE messages SET data = x'0102030405' WHERE id = 3")
    _refused(root, r"not zstd-compressed data \(.*\) though the bag's compression_mode is message")


def test_validate_of_a_rosbags_sqlite3_bag_is_the_figure_of_our_own_mcap(tmp_path):
    """The smoke campaign written by rosbags (sqlite3, no test records) validates to the same
    Eq. 20 figure as our own MCAP of the same samples without records (tests recognised)."""
    import json

    from bushing_ros.logs.mcap_io import write_campaign_file
    from bushing_ros.model import paper_model
    from bushing_ros.rig.config import RigConfig
    from bushing_ros.rig.program import load_program
    from bushing_ros.rig.runner import simulate_campaign

    smoke = simulate_campaign(load_program(ROOT / "config/programs/smoke.yaml"), paper_model(),
                              RigConfig(noise_sigma_N=0.5), seed=5)
    c = smoke.to_campaign()
    write_campaign_file(tmp_path / "own.mcap", c, windows=[])
    root = write_rosbags(tmp_path / "bag", c.t_ns, c.d, c.t_ns, c.f)
    figures = []
    for log in (tmp_path / "own.mcap", root):
        out = subprocess.run([sys.executable, "-m", "bushing_ros", "validate", str(log),
                              "--params", str(ROOT / "config" / "table2_axial.yaml"),
                              "--json"], capture_output=True, text=True, timeout=300)
        assert out.returncode == 0 and "only mcap" not in out.stderr, out.stderr
        figures.append(json.loads(out.stdout.strip().splitlines()[-1])["overall_error_pct"])
    assert figures[0] == figures[1] and figures[0] < 1.0
