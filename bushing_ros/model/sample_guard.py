"""What the model core refuses, so that no single sample can poison a specimen's memory.

A displacement that is non-finite or beyond `displacement_limit(model)` (a hard backstop:
DISPLACEMENT_LIMIT_FACTOR times the calibrated range), or a time step that is not a positive
finite number, raises `SampleRejected` and leaves the state exactly as it was: the next good
sample continues the history as if the bad one had never arrived. A force that comes out
non-finite anyway (parameters beyond float range) raises `NonFiniteForce` after the state has
been reset, so the next sample starts a fresh history instead of propagating NaN for ever.

Callers with their own, tighter gate (the node's parameter) check before stepping; this is the
guard of last resort for every caller of `BushingState` and `JointBank`.
"""

# 1e9 m let into a Table 2 model leaves forces off by ~1e32 N for 2000 s: 100x the calibrated
# range (0.8 m for the paper's 8 mm) is far beyond any real bushing stroke, still finite in d^7.
DISPLACEMENT_LIMIT_FACTOR = 100.0


class SampleRejected(ValueError):
    """A sample the core refused; the state was not touched."""


class NonFiniteForce(SampleRejected):
    """The force came out non-finite; the state was reset (the next sample starts afresh)."""


def displacement_limit(model) -> float:
    """The largest |d| (m, or rad for a rotational joint) the core accepts for this model."""
    return DISPLACEMENT_LIMIT_FACTOR * float(model.calibrated_range_m)
