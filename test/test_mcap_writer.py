"""`logs/mcap_writer` (the fast engine) against the mcap libraries: our writer's bytes equal mcap's
Writer's (per sample, in bulk, mixed), and a file it writes is read field by field by mcap_ros2
and is seekable. Its chunks: test_mcap_chunk_writer.py; reading: test_mcap_reader.py."""

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from bushing_ros.logs.mcap_io import CampaignWriter, write_campaign_file
from bushing_ros.model import paper_model
from bushing_ros.rig.config import RigConfig
from bushing_ros.rig.program import load_program
from bushing_ros.rig.runner import simulate_campaign

ROOT = Path(__file__).resolve().parent.parent


def simulated_smoke_run():
    """The smoke program played through a rig with a 4 Hz actuator and 0.1 N load-cell noise."""
    rig = RigConfig(actuator_natural_frequency_hz=4.0, noise_sigma_N=0.1)
    return simulate_campaign(load_program(ROOT / "config/programs/smoke.yaml"), paper_model(),
                             rig, seed=5)


@pytest.fixture(scope="module")
def smoke_run():
    return simulated_smoke_run()


def _write_both(tmp_path, run, **kw):
    paths = []
    for engine in ("fast", "mcap"):
        p = tmp_path / f"{engine}.mcap"
        write_campaign_file(p, run.to_campaign(), windows=run.windows, command=True,
                            meta=run.campaign_meta(), engine=engine, **kw)
        paths.append(p)
    return paths


def test_campaign_bytes_equal_mcap_writer(tmp_path, smoke_run):
    """Bulk path with /clock, command and an extra force topic: same file as mcap's Writer."""
    fast, ref = _write_both(tmp_path, smoke_run, clock=True,
                            extra_forces={"/force_recorded": smoke_run.f_measured * 2})
    assert fast.read_bytes() == ref.read_bytes()


def test_per_sample_and_bulk_mixed_bytes_equal(tmp_path):
    out = []
    for engine in ("fast", "mcap"):
        p = tmp_path / f"{engine}.mcap"
        with CampaignWriter(p, command=True, clock=True, chunk_size=3000, engine=engine) as w:
            w.write_campaign({"program": "mix", "sample_rate_hz": "100.0"})
            for i in range(37):
                w.write_sample(i * 10_000_000, 1e-4 * i, -3.0 * i, d_command_m=2e-4 * i)
            t = np.arange(37, 1000, dtype=np.int64) * 10_000_000
            w.write_test({"id": "a", "kind": "sine", "start_ns": "0", "end_ns": str(t[-1])})
            w.write_arrays(t, np.sin(t * 1e-9), np.cos(t * 1e-9), d_command=t * 1e-12,
                           block=101)
            w.flush()
            w.write_displacement(10**10, 0.5)
            w.write_force(10**10, 0.25)
        out.append(p.read_bytes())
    assert out[0] == out[1]


def test_fast_file_decoded_by_mcap_ros2_field_by_field_and_seekable(tmp_path, smoke_run):
    path = tmp_path / "f.mcap"
    write_campaign_file(path, smoke_run.to_campaign(), windows=smoke_run.windows,
                        command=True, meta=smoke_run.campaign_meta(), clock=True)
    r = smoke_run
    seen = {"/displacement": 0, "/force": 0, "/displacement_command": 0, "/clock": 0}
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _, ch, msg, m in reader.iter_decoded_messages(log_time_order=False):
            i = seen[ch.topic]
            seen[ch.topic] += 1
            assert msg.log_time == msg.publish_time == int(r.t_ns[i]) and msg.sequence == 0
            stamp = m.clock if ch.topic == "/clock" else m.header.stamp
            assert stamp.sec * 10**9 + stamp.nanosec == int(r.t_ns[i])
            if ch.topic == "/clock":
                continue
            assert m.header.frame_id == "bushing"
            if ch.topic == "/force":
                w = m.wrench
                assert (w.force.x, w.force.y, w.force.z) == (r.f_measured[i], 0.0, 0.0)
                assert (w.torque.x, w.torque.y, w.torque.z) == (0.0, 0.0, 0.0)
            else:
                want = r.d_actual[i] if ch.topic == "/displacement" else r.d_command[i]
                assert list(m.name) == ["axial"] and list(m.position) == [want]
                assert list(m.velocity) == [] and list(m.effort) == []
        assert all(v == len(r.t_ns) for v in seen.values())
        # the summary's chunk and message indexes let a seeking reader jump into the file
        summary = reader.get_summary()
        assert len(summary.chunk_indexes) > 1
        assert all(ci.message_index_offsets for ci in summary.chunk_indexes)
        t0, t1 = int(r.t_ns[200]), int(r.t_ns[260])
        got = [msg.log_time for _, ch, msg in reader.iter_messages(
            topics=["/force"], starting_at=t0, ending_before=t1)]
        assert got == [int(t) for t in r.t_ns[200:260]]
        stats = summary.statistics
        assert stats.message_count == 4 * len(r.t_ns) and stats.metadata_count == 4


# ------------------------------------------------------------------ logs from other writers
