"""fast_relaxation's diagnosis: an extra mode's time constant searched between half a sample
step and the shortest rise time; checked on the samples while d moves."""

from ...model.members import fast_relaxation as member
from ..candidate import Adapter
from ._structure import (
    ExtraMode,
    describe_mode,
    moving_check,
)

NAME = member.MEMBER.name


class FastRelaxation(ExtraMode):
    def starts(self, s, sc):
        top = sc.shortest_rise_s
        return [{self._key(s): top * q} for q in (0.2, 0.4, 0.7)]

    def bounds(self, s, sc):
        return {self._key(s): (0.5 * sc.dt, sc.shortest_rise_s)}


ADAPTER = Adapter(FastRelaxation(), describe=describe_mode, check=moving_check)
