"""The rig's record of a campaign played over DDS (no rclpy): each answered sample through the
load cell (`CampaignRunner.record`), buffered and handed to the MCAP writer in blocks with the
test records of the windows that have ended, and the summary of the run.

Answers may come in any order within the window in flight; a sample's stamp is its own, and
nothing is resampled: what is written is what was answered.
"""

RECORD_BLOCK = 1024          # samples buffered before they go to the MCAP writer (bulk path)


class NoProgress:
    """A progress sink that shows nothing (the recorder's default)."""

    def sample_done(self, sample):
        pass


class CampaignRecorder:
    """Answers -> measured forces -> the writer; `flush()` writes what is buffered."""

    def __init__(self, runner, writer, command: bool, progress=None):
        self.runner, self.writer, self.command = runner, writer, command
        self.progress = progress or NoProgress()
        self.n_recorded = 0
        self._buf = ([], [], [], [])     # t_ns, d_actual, force measured, d_command

    def answer(self, sample, force):
        measured = self.runner.record(sample, force)
        self.n_recorded += 1
        self.progress.sample_done(sample)
        t, d, f, c = self._buf
        t.append(sample.t_ns)
        d.append(sample.d_actual)
        f.append(measured)
        c.append(sample.d_command)
        if len(t) >= RECORD_BLOCK:
            self.flush()

    def flush(self):
        t, d, f, c = self._buf
        if t:
            self.writer.write_arrays(t, d, f, d_command=c if self.command else None)
        # (/clock, when recorded, is written by write_arrays: one per sample stamp)
            self._buf = ([], [], [], [])
        for w in self.runner.finished_windows():
            self.writer.write_test(w)


def play_summary(runner, sent: int, wall_s: float, interrupted, unmatched) -> dict:
    """What a played campaign recorded: samples, complete tests, aborted tests, rate."""
    recorded = int(runner.recorded.sum())
    return {"samples": recorded, "sent": sent, "planned": len(runner),
            "tests": len([w for w in runner.windows
                          if runner.recorded[w.start_index:w.end_index + 1].all()]),
            "aborted": [w.id for w in runner.windows if w.aborted],
            "interrupted": interrupted, "wall_s": wall_s,
            "samples_per_s": recorded / wall_s if wall_s > 0 else 0.0,
            "unmatched_answers": unmatched}
