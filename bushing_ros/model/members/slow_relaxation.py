"""slow_relaxation: an extra Prony mode (on d and d^3) slower than the calibration's holds.

In a parameter file it is one more term in `model.<basis>.{g, tau}`; in the diagnosis its time
constant is searched from a third of the longest hold to 20 record lengths.
"""

from ..member import Member

MEMBER = Member(
    name="slow_relaxation", kind="structure",
    where="force still falling late in the long holds",
    adds="an extra Prony mode (on d and d^3) slower than the holds of the calibration tests")
