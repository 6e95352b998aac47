"""tare: each test read against its own zero of the load cell (record level, not material).

    F_measured = F_material + offset_j        on test j's span

A lab zeroes (tares) its load cell before each test, or exports each test as a file zeroed (or
not) on its own: the offsets then differ from test to test. Test j's span runs from the end of
the test before it (the rest in which the cell is zeroed, then the test's first samples before
the displacement moves) to its own end; the last span runs to the record's end
(`member.record_spans`). Where a span has zero-displacement samples (d = 0 and still: a rest, a
file's first samples) its offset is what those samples read once the material's own force
there is taken away; on the fit tests the offsets are fitted with the material (every sample
of the span); a held-out test without zero-displacement samples keeps offset 0 — nothing in
the record gives it, and the report says how many did.

Not `sensor_drift`: that is one offset and one linear drift for the whole campaign; a tare steps
from test to test and does not drift within a test.

Record level: no parameter-file block; the node runs the material without it (a params file
written by `diagnose` holds the material only).
"""

from dataclasses import dataclass

import numpy as np

from ..member import (
    Bound,
    Member,
    Parameter,
)

NAME = "tare"


@dataclass(frozen=True)
class Tare:
    """The record kernel: one force offset per test span (N), in time order."""

    offsets_N: tuple

    name = NAME

    def apply(self, f, spans):
        """Measured force (N) from the force f over a record whose test spans are `spans`
        ([(test_id, i0, i1)], `member.record_spans`), one offset per span in order."""
        if len(spans) != len(self.offsets_N):
            raise ValueError(f"tare: {len(self.offsets_N)} offsets for {len(spans)} tests")
        out = np.array(f, dtype=float)
        for (_tid, i0, i1), off in zip(spans, self.offsets_N):
            out[i0:i1] += off
        return out


MEMBER = Member(
    name=NAME, kind="record", stage="record", record_kernel=Tare, linearised=True,
    where="an offset of its own in each test (force at zero displacement stepping from test "
          "to test)",
    adds="a force offset per test, read from its zero-displacement samples or fitted "
         "(record level: the node runs the material without it)",
    parameters=(Parameter("offset", "offsets_N", "force", Bound(), fitted=False),))
