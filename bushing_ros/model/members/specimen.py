"""specimen: specimens that differ, a stiffness factor per specimen (record level).

    F_measured = k_s F_material        on the tests of specimen s,   k_ref = 1

A campaign run on several specimens of one compound (a new specimen per rate, or one that
tore) reads the same material law scaled by each specimen's own size and fit in the fixture:
one factor per specimen on its whole force, the first specimen (in time order) the reference.
Which test ran on which specimen the record says, not the signal: the test table's `specimen`
column (`--tests FILE`, logs/sidecar.py), a test record's `specimen` meta, or each file a
specimen (`--specimen-per-file`). Without two specimens declared the member is not offered.
A held-out test of a specimen that no fit test ran on keeps k = 1 (nothing gives it).

Record level: no parameter-file block; the node runs the reference specimen's material.
"""

from dataclasses import dataclass

import numpy as np

from ..member import Bound, Member, Parameter

NAME = "specimen"


@dataclass(frozen=True)
class SpecimenStiffness:
    """The record kernel: one stiffness factor per test span (the span's specimen's)."""

    factors: tuple

    name = NAME

    def apply(self, f, spans):
        """Measured force (N) from the material force f over a record whose test spans are
        `spans` ([(test_id, i0, i1)]), one factor per span in order."""
        if len(spans) != len(self.factors):
            raise ValueError(f"specimen: {len(self.factors)} factors for {len(spans)} tests")
        out = np.array(f, dtype=float)
        for (_tid, i0, i1), k in zip(spans, self.factors):
            out[i0:i1] *= k
        return out


MEMBER = Member(
    name=NAME, kind="record", stage="record", record_kernel=SpecimenStiffness,
    linearised=True,
    where="tests on different specimens (declared in the test table) that read the same law "
          "at different stiffness",
    adds="a stiffness factor per specimen, the first specimen the reference (record level: "
         "the node runs the reference specimen's material)",
    parameters=(Parameter("factor", "factors", "", Bound(lo=0.0, lo_open=True),
                          fitted=False),))
