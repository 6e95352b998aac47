"""sensor_drift: a measurement model on the output: instrument, not material.

    F_measured = F_material + offset + rate * (t - t_first_sample)

It never feeds back into the specimen's state: the material model and its memory are exactly
those of the model without this member, only the reading changes (non-zero force at rest).
"""

from dataclasses import dataclass

from . import _rules

NAME = "sensor_drift"


@dataclass(frozen=True)
class SensorDrift:
    offset_N: float
    rate_N_per_s: float

    name = NAME

    def apply(self, elapsed_s, f):
        """Measured force from material force f at elapsed time since the first sample."""
        return f + self.offset_N + self.rate_N_per_s * elapsed_s

    def to_flat(self, units: str) -> dict:
        return {f"model.{NAME}.offset": float(self.offset_N),
                f"model.{NAME}.rate": float(self.rate_N_per_s)}

    @classmethod
    def from_flat(cls, flat, source, units):
        b = _rules.block(flat, source, NAME, ("offset", "rate"))
        if b is None:
            return None
        _, n_per, s_per = _rules.scales(units)
        offset = _rules.number(source, NAME, "offset", b["offset"])
        rate = _rules.number(source, NAME, "rate", b["rate"])
        return cls(offset_N=offset * n_per, rate_N_per_s=rate * n_per / s_per)
