"""Records as labs make them, on the full default campaign (config/programs/campaign.yaml).

Measured side by side in one run, all on the same samples: the single-file read (tests from
the records: the reference), the same campaign as a rosbag2 bag directory of 3 split files,
the single file without test records (tests found from the displacement), the recognition
alone, and a mixed-rate record (rests at 1 Hz, tests at 100 Hz) without records. Then the
paper's Table 1 at 100 Hz (1.24e6 samples) as rosbag2 writes it elsewhere, beside its own
single file: the force on its own clock (stamped 3 ms after the displacement, and at half
rate 13.7 ms late: the two-clock path), the bag in sqlite3 storage (`.db3`, read with
db3_reader), and the same .db3 read by the `rosbags` library (deserialising every message;
once, it is slow). Targets: a bag directory reads within 1.2x of the single file; reading with
recognition >= 5e5 samples/s; the two-clock and the sqlite3 reads of the same order as the
single file.
"""

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "test"))

from mixed_rate import mixed_rate  # noqa: E402

from bushing_ros.logs import read_logs  # noqa: E402
from bushing_ros.logs.bag_dirs import write_bag  # noqa: E402
from bushing_ros.logs.mcap_io import write_campaign_file  # noqa: E402
from bushing_ros.logs.segment import find_tests  # noqa: E402
from bushing_ros.model import paper_model  # noqa: E402
from bushing_ros.rig.config import RigConfig  # noqa: E402
from bushing_ros.rig.program import load_program  # noqa: E402
from bushing_ros.rig.runner import CampaignRunner  # noqa: E402


def timed(fn, repeat=2):
    """(result, best CPU seconds of `repeat` runs): CPU time, since the machine is shared."""
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return out, best


def _raw_messages(path):
    """(topic, schema name, log_time, data) of every message of an MCAP file, in order."""
    from mcap.reader import make_reader

    with open(path, "rb") as fh:
        for schema, channel, msg in make_reader(fh).iter_messages(log_time_order=False):
            yield channel.topic, schema.name, msg.log_time, msg.data


def write_two_clock(src, dst, delay_ns=3_000_000, every=1):
    """src's /displacement and /force with every `every`-th force message kept and moved
    (stamp and log time) delay_ns later: the force on its own clock."""
    import struct

    from mcap.writer import Writer

    from bushing_ros.logs.msgdefs import full_text

    with open(dst, "wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="bench")
        ids = {}
        k = 0
        for topic, schema, log, data in _raw_messages(src):
            if topic not in ("/displacement", "/force"):
                continue
            if topic == "/force":
                k += 1
                if (k - 1) % every:
                    continue
            if topic not in ids:
                sid = w.register_schema(schema, "ros2msg", full_text(schema).encode())
                ids[topic] = w.register_channel(topic, "cdr", sid)
            if topic == "/force":
                log += delay_ns
                sec, nsec = divmod(log, 1_000_000_000)
                data = data[:4] + struct.pack("<iI", sec, nsec) + data[12:]
            w.add_message(ids[topic], log, data, log)
        w.finish()


def write_db3(src, root):
    """src's /displacement and /force as a rosbag2 sqlite3 bag, written by the rosbags
    library (an independent writer) from the same CDR bytes."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    with Writer(root, version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
        conns = {}
        for topic, schema, log, data in _raw_messages(src):
            if topic not in ("/displacement", "/force"):
                continue
            if topic not in conns:
                conns[topic] = w.add_connection(topic, schema, typestore=store)
            w.write(conns[topic], log, data)


def read_rosbags(root):
    """Every /displacement position and /force force.x of a bag, by the rosbags library."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    d, f = [], []
    with Reader(root) as r:
        for conn, _t, raw in r.messages():
            msg = store.deserialize_cdr(raw, conn.msgtype)
            if conn.topic == "/displacement":
                d.append(msg.position[0])
            elif conn.topic == "/force":
                f.append(msg.wrench.force.x)
    return np.asarray(d), np.asarray(f)


def main():
    program = load_program(ROOT / "config/programs/campaign.yaml")
    runner = CampaignRunner(program, RigConfig(noise_sigma_N=0.5), seed=1)
    runner.run_offline(paper_model())
    c = runner.to_campaign()
    n = len(c.t_ns)
    mixed = mixed_rate(c, runner.windows, 1.0)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        write_campaign_file(tmp / "one.mcap", c, runner.windows, meta=runner.campaign_meta())
        k = len(runner.windows) // 3 + 1
        write_bag(tmp / "bag", c, runner.windows, split_tests=k, meta=runner.campaign_meta())
        write_campaign_file(tmp / "bare.mcap", c, windows=[])
        write_campaign_file(tmp / "mixed.mcap", mixed, windows=[])
        one, t_one = timed(lambda: read_logs(tmp / "one.mcap"))
        rows.append(("single file, test records", n, t_one))
        bag, t_bag = timed(lambda: read_logs(tmp / "bag"))
        assert np.array_equal(bag.f, one.f) and len(bag.tests) == len(one.tests)
        rows.append((f"bag dir, {len(list((tmp / 'bag').glob('*.mcap')))} split files", n,
                     t_bag))
        bare, t_bare = timed(lambda: read_logs(tmp / "bare.mcap"))
        rows.append(("single file, no records (recognition)", n, t_bare))
        found, t_rec = timed(lambda: find_tests(one))
        rows.append(("recognition alone", n, t_rec))
        mx, t_mx = timed(lambda: read_logs(tmp / "mixed.mcap"))
        rows.append(("mixed-rate file, no records", len(mixed.t_ns), t_mx))
        # the same samples as other writers lay them out (no test records: tests recognised),
        # on the paper's Table 1 at 100 Hz (1.24e6 samples, the bag) beside its own
        # single file
        r1 = CampaignRunner(load_program(ROOT / "config/programs/paper_table1.yaml"),
                            RigConfig(noise_sigma_N=0.5), seed=1)
        r1.run_offline(paper_model())
        c1 = r1.to_campaign()
        n1 = len(c1.t_ns)
        write_campaign_file(tmp / "t1.mcap", c1, windows=[])
        _, t_t1 = timed(lambda: read_logs(tmp / "t1.mcap"))
        others = [("Table 1 single file, no records (reference)", n1, t_t1)]
        write_two_clock(tmp / "t1.mcap", tmp / "two.mcap")
        two, t_two = timed(lambda: read_logs(tmp / "two.mcap"))
        assert two.f_measured is not None and np.array_equal(two.f[two.f_measured], c1.f[:-1])
        others.append(("two clocks (force 3 ms late), no records", n1, t_two))
        write_two_clock(tmp / "t1.mcap", tmp / "half.mcap", 13_700_000, every=2)
        half, t_half = timed(lambda: read_logs(tmp / "half.mcap"))
        assert np.array_equal(half.f[half.f_measured], c1.f[::2][:int(half.f_measured.sum())])
        others.append(("two clocks (force half rate, 13.7 ms late)", n1, t_half))
        write_db3(tmp / "t1.mcap", tmp / "db3")
        db3, t_db3 = timed(lambda: read_logs(tmp / "db3"))
        assert np.array_equal(db3.f, c1.f) and np.array_equal(db3.d, c1.d)
        others.append(("sqlite3 bag (.db3), no records", n1, t_db3))
        try:
            (rd, rf), t_rb = timed(lambda: read_rosbags(tmp / "db3"), repeat=1)
            assert np.array_equal(rf, c1.f) and np.array_equal(rd, c1.d)
            others.append(("sqlite3 bag by rosbags (no tests)", n1, t_rb))
        except ImportError:
            t_rb = float("nan")
    kinds = sum(a.kind == w.kind for a, w in zip(bare.tests, runner.windows))
    kinds_mx = sum(a.kind == w.kind for a, w in zip(mx.tests, runner.windows))
    print(f"full default campaign: {n} samples, {len(runner.windows)} tests; recognised "
          f"{len(bare.tests)} tests, {kinds} of the generator's kinds (mixed-rate: "
          f"{len(mx.tests)}, {kinds_mx})")
    print(f"{'read':40s} {'samples':>10s} {'cpu s':>8s} {'samples/s':>11s} {'x single':>9s}")
    for name, k, t in rows:
        print(f"{name:40s} {k:10d} {t:8.3f} {k / t:11.3g} {t / t_one:9.2f}")
    print(f"the paper's Table 1 at 100 Hz: {n1} samples, as other writers lay them out")
    print(f"{'read':44s} {'samples':>10s} {'cpu s':>8s} {'samples/s':>11s} {'x single':>9s}")
    for name, k, t in others:
        print(f"{name:44s} {k:10d} {t:8.3f} {k / t:11.3g} {t / t_t1:9.2f}")
    print(f"rosbags / our sqlite3 reader: {t_rb / t_db3:.1f}x")
    print("targets: bag dir <= 1.2x the single file; with recognition >= 5e5 samples/s; "
          "two clocks and sqlite3 of the same order as the single file without records")


if __name__ == "__main__":
    main()
