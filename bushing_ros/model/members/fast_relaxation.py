"""fast_relaxation: an extra Prony mode (on d and d^3) faster than the shortest rise time.

In a parameter file it is one more term in `model.<basis>.{g, tau}`; in the diagnosis its time
constant is searched between half a sample step and the shortest rise time of the record.
"""

from ..member import Member

MEMBER = Member(
    name="fast_relaxation", kind="structure",
    where="peaks after the fastest ramps",
    adds="an extra Prony mode (on d and d^3) faster than the shortest rise time")
