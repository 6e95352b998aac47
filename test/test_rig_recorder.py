"""The rig's record of a played campaign (rig/recorder.py), without DDS: samples answered one by
one as a node answers them, recorded through the load cell and written in blocks, against the
offline runner's vectorised path (run_offline) as the reference."""

from pathlib import Path

import numpy as np

from bushing_ros.logs.mcap_io import CampaignWriter, read_campaign
from bushing_ros.model import paper_model
from bushing_ros.model.pipkin_rogers import BushingState
from bushing_ros.rig import recorder
from bushing_ros.rig.config import load_rig_config
from bushing_ros.rig.program import load_program
from bushing_ros.rig.recorder import CampaignRecorder, play_summary
from bushing_ros.rig.runner import CampaignRunner, simulate_campaign

ROOT = Path(__file__).resolve().parent.parent
SMOKE = ROOT / "config" / "programs" / "smoke.yaml"
NOISY = ROOT / "config" / "rig" / "loadcell_noise.yaml"


class _Writer:
    """Stands in for CampaignWriter: what was written, in order."""

    def __init__(self):
        self.calls = []

    def write_arrays(self, t, d, f, d_command=None):
        self.calls.append(("arrays", list(t), list(f), d_command))

    def write_test(self, w):
        self.calls.append(("test", w.id, int(sum(len(c[1]) for c in self.calls
                                                  if c[0] == "arrays"))))


def _play(runner, rec):
    """Every sample answered in order, the specimen stepped per sample as bushing_node does."""
    state = BushingState(paper_model())
    last = None
    for s in runner:
        f = state.step_dt(0.0 if last is None else (s.t_ns - last) * 1e-9, s.d_actual)
        last = s.t_ns
        rec.answer(s, f)
    rec.flush()


def test_played_campaign_equals_the_offline_run_bit_for_bit(tmp_path):
    program, rig = load_program(SMOKE), load_rig_config(NOISY)
    runner = CampaignRunner(program, rig, seed=7)
    path = tmp_path / "played.mcap"
    with CampaignWriter(path, command=rig.actuator is not None) as w:
        rec = CampaignRecorder(runner, w, command=rig.actuator is not None)
        _play(runner, rec)
    got = read_campaign(path)
    ref = simulate_campaign(program, paper_model(), rig, seed=7).to_campaign()
    assert rec.n_recorded == len(ref.t_ns) == len(got.t_ns)
    assert np.array_equal(got.t_ns, ref.t_ns)
    assert np.array_equal(got.d, ref.d)
    assert np.array_equal(got.f, ref.f)          # same noise draw per sample, same steps
    assert [t.id for t in got.tests] == [t.id for t in ref.tests] == \
        ["ramp_4mm", "tri_neg", "sine_pre"]


def test_answers_go_out_in_blocks_and_each_test_record_once_its_window_is_recorded():
    runner = CampaignRunner(load_program(SMOKE), seed=0)
    writer = _Writer()
    rec = CampaignRecorder(runner, writer, command=False)
    _play(runner, rec)
    arrays = [c for c in writer.calls if c[0] == "arrays"]
    n = len(runner)
    assert [len(c[1]) for c in arrays] == [recorder.RECORD_BLOCK] * (n // recorder.RECORD_BLOCK) \
        + ([n % recorder.RECORD_BLOCK] if n % recorder.RECORD_BLOCK else [])
    assert all(c[3] is None for c in arrays)     # no command topic without an actuator
    stamps = np.concatenate([c[1] for c in arrays])
    assert np.array_equal(stamps, runner.t_ns)   # each sample's own stamp, once, in order
    tests = [c for c in writer.calls if c[0] == "test"]
    assert [c[1] for c in tests] == [w.id for w in runner.windows]
    for (_, _, written), w in zip(tests, runner.windows):
        assert written > w.end_index             # the record follows its window's samples


def test_summary_counts_complete_tests_only():
    runner = CampaignRunner(load_program(SMOKE), seed=0)
    rec = CampaignRecorder(runner, _Writer(), command=False)
    first = runner.windows[1].start_index + 3    # stop inside the second test
    state = BushingState(paper_model())
    last = None
    for s in runner:
        rec.answer(s, state.step_dt(0.0 if last is None else (s.t_ns - last) * 1e-9,
                                    s.d_actual))
        last = s.t_ns
        if s.index == first:
            break
    out = play_summary(runner, sent=first + 1, wall_s=2.0, interrupted="SIGINT", unmatched=0)
    assert out["samples"] == first + 1 and out["planned"] == len(runner)
    assert out["tests"] == 1 and out["aborted"] == [] and out["interrupted"] == "SIGINT"
    assert out["samples_per_s"] == (first + 1) / 2.0
