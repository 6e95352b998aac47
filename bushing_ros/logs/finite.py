"""Samples with a non-finite displacement or force (a NaN from a sensor dropout, a JointState
with no position) are no measurement: every command drops them, counts them and says so.

Readers keep them (a record is what was recorded); `drop_non_finite` is applied where the
commands take their logs in (cli/log_input.py), so calibrate, validate, diagnose, dynamic,
report and replay all see the same samples and the same count.
"""

from dataclasses import replace

import numpy as np

from ..errors import BadInput


def drop_non_finite(campaign):
    """(campaign without the non-finite samples, how many were dropped). Tests keep their
    finite samples (a test left with none is dropped); from_rest indices follow the samples."""
    ok = np.isfinite(campaign.d) & np.isfinite(campaign.f)
    if campaign.f_measured is not None:      # NaN where the force has no sample: not dropped
        ok |= ~campaign.f_measured & np.isfinite(campaign.d)
    dropped = int(len(ok) - np.count_nonzero(ok))
    if not dropped:
        return campaign, 0
    if not ok.any():
        raise BadInput(f"{campaign.source}: every sample has a non-finite displacement or "
                       "force")
    before = np.concatenate(([0], np.cumsum(ok)))  # kept samples before each index
    rest = sorted({0, *(int(before[i]) for i in campaign.from_rest
                        if 0 <= i < len(ok) and before[i] < np.count_nonzero(ok))})
    tests = []
    for t in campaign.tests:
        keep = np.isfinite(t.d) & np.isfinite(t.f)
        if campaign.f_measured is not None:
            keep |= np.isnan(t.f) & np.isfinite(t.d)
        if not keep.any():
            continue
        tests.append(replace(t, t_ns=t.t_ns[keep], d=t.d[keep], f=t.f[keep],
                             d_command=None if t.d_command is None else t.d_command[keep]))
    meta = dict(campaign.meta)
    meta["non_finite_dropped"] = dropped
    out = replace(campaign, t_ns=campaign.t_ns[ok], d=campaign.d[ok], f=campaign.f[ok],
                  tests=tests, meta=meta, from_rest=rest,
                  d_command=None if campaign.d_command is None else campaign.d_command[ok],
                  extra_forces={k: v[ok] for k, v in campaign.extra_forces.items()},
                  d_measured=None if campaign.d_measured is None else campaign.d_measured[ok],
                  f_measured=None if campaign.f_measured is None else campaign.f_measured[ok])
    return out.mark_tests(), dropped
