"""sensor_drift: a measurement model on the output: instrument, not material.

    F_measured = F_material + offset + rate * (t - t_first_sample)

It never feeds back into the specimen's state: the material model and its memory are exactly
those of the model without this member, only the reading changes (non-zero force at rest).
"""

from dataclasses import dataclass

import numpy as np

from ..member import Member, Parameter

NAME = "sensor_drift"


@dataclass(frozen=True)
class SensorDrift:
    offset_N: float
    rate_N_per_s: float

    name = NAME
    stage = "reading"

    def apply(self, elapsed_s, f):
        """Measured force from material force f at elapsed time since the first sample."""
        return f + self.offset_N + self.rate_N_per_s * elapsed_s

    def to_flat(self, units: str) -> dict:
        return MEMBER.to_flat(self, units)

    def act(self, memory, d0, d1, f, elapsed):
        return self.apply(elapsed, f), memory

    def act_array(self, memory, d0, d1, f, elapsed):
        return self.apply(np.array(elapsed), f), memory


MEMBER = Member(
    name=NAME, kind="instrument", kernel=SensorDrift, linearised=True,
    where="non-zero force at rest between tests",
    adds="a load-cell offset and a linear drift in time (instrument, not material)",
    parameters=(Parameter("offset", "offset_N", "force", meaning="load-cell zero offset"),
                Parameter("rate", "rate_N_per_s", "force_rate", meaning="load-cell zero drift")))
