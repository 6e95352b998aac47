"""unrecovered_start: a test that starts before the specimen recovered (record level).

    F_measured = F_material + A_j exp(-(t - t_j) / tau_long)        on test j's span

A test started before the specimen had recovered from what it went through before the record
(another test, mounting, a preload not logged) carries that history's force into its first
minutes: each Prony mode's state left over decays with its own time constant; after the fast
modes have gone the slowest one is left, so the force decays as exp(-t / tau_long) with the
model's own longest time constant, at an amplitude of its own per test (`A_j`, either sign).
t_j is the start of test j's span (`member.record_spans`: the rest before it, or a file's first
sample). Named only where the decay decays within the tests (tau_long at most half the
median test span); slower, it is a constant offset over a test and left to `tare`. The
amplitudes are fitted with the material on the fit tests; on a held-out test they
are read from its own zero-displacement samples (measured minus the material there, projected
on the decay); a held-out test without them keeps 0.

Not a `tare`: a tare is constant over the test, this decays (to zero after a few tau_long);
the signature is the decay of the force at zero displacement at each test's start.

Record level: no parameter-file block; the node runs the material without it.
"""

from dataclasses import dataclass

import numpy as np

from ..member import (
    Bound,
    Member,
    Parameter,
)

NAME = "unrecovered_start"


@dataclass(frozen=True)
class UnrecoveredStart:
    """The record kernel: per test span an initial force (N) decaying with tau_s (s)."""

    amplitudes_N: tuple
    tau_s: float

    name = NAME

    def apply(self, t_s, f, spans):
        """Measured force (N) from the force f at times t_s (s) of a record whose test spans
        are `spans` ([(test_id, i0, i1)]), one amplitude per span in order."""
        if len(spans) != len(self.amplitudes_N):
            raise ValueError(f"unrecovered_start: {len(self.amplitudes_N)} amplitudes for "
                             f"{len(spans)} tests")
        t = np.asarray(t_s, dtype=float)
        out = np.array(f, dtype=float)
        for (_tid, i0, i1), a in zip(spans, self.amplitudes_N):
            out[i0:i1] += a * np.exp(-(t[i0:i1] - t[i0]) / self.tau_s)
        return out


MEMBER = Member(
    name=NAME, kind="record", stage="record", record_kernel=UnrecoveredStart, linearised=True,
    where="a force at each test's start that decays with the material's own longest time "
          "(the specimen not recovered from the history before the test)",
    adds="an initial force per test decaying with the model's longest time constant (record "
         "level: the node runs the material without it)",
    parameters=(Parameter("amplitude", "amplitudes_N", "force", Bound(), fitted=False),
                Parameter("tau", "tau_s", "time", Bound(lo=0.0, lo_open=True),
                          fitted=False)))
