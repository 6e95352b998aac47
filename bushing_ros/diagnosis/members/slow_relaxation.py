"""slow_relaxation's diagnosis: an extra mode's time constant searched from a third of the
longest hold to 20 record lengths; checked on the holds and rests."""

from ...model.members import slow_relaxation as member
from ..candidate import Adapter
from ._structure import (
    ExtraMode,
    describe_mode,
    still_check,
)

NAME = member.MEMBER.name


class SlowRelaxation(ExtraMode):
    def starts(self, s, sc):
        return [{self._key(s): sc.longest_hold_s * q} for q in (0.7, 1.5, 3.0)]

    def bounds(self, s, sc):
        return {self._key(s): (0.3 * sc.longest_hold_s, 20.0 * sc.record_s)}


ADAPTER = Adapter(SlowRelaxation(), describe=describe_mode, check=still_check)
