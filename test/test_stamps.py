"""`logs/stamps.clean_stamps`, the stamp rule of every reader: exact repeats dropped and counted
(against a sample-by-sample loop over random records), a stamp that goes back, two samples at
one stamp and a gap over the limit refused in one line naming the file, the sample and its
time."""

import numpy as np
import pytest

from bushing_ros.errors import BadInput
from bushing_ros.logs.stamps import DEFAULT_MAX_GAP_S, clean_stamps


def _by_loop(t_ns, values):
    """The rule written sample by sample: keep a sample unless it repeats the one before it
    exactly (stamp and every value; NaN equals NaN)."""
    keep, dropped = [0], 0
    for i in range(1, len(t_ns)):
        same = t_ns[i] == t_ns[i - 1] and all(
            v[i] == v[i - 1] or (np.isnan(v[i]) and np.isnan(v[i - 1])) for v in values)
        if same:
            dropped += 1
        else:
            keep.append(i)
    return keep, dropped


@pytest.mark.parametrize("seed", range(5))
def test_exact_repeats_are_dropped_and_counted_as_a_loop_does(seed):
    rng = np.random.default_rng(seed)
    n = 500
    t = np.cumsum(rng.integers(1, 50_000_000, n)).astype(np.int64)
    d, f = rng.normal(size=n), rng.normal(size=n)
    f[rng.integers(0, n, 20)] = np.nan
    rep = np.sort(rng.choice(n, 60, replace=False))
    t, d, f = (np.insert(a, rep + 1, a[rep]) for a in (t, d, f))   # re-sent messages
    keep, dropped = clean_stamps(t, (d, f), "log.mcap")
    want_keep, want_dropped = _by_loop(t.tolist(), (d.tolist(), f.tolist()))
    assert keep.tolist() == want_keep and dropped == want_dropped == 60
    assert np.all(np.diff(t[keep]) > 0)


def test_a_stamp_before_the_previous_one_is_refused_naming_the_sample():
    t = np.array([0, 10, 20, 15, 30], dtype=np.int64) * 1_000_000_000
    with pytest.raises(BadInput, match=r"^log\.mcap: stamps go backwards at sample 3 "
                                       r"\(t = 15 s\), 5 s before") as exc:
        clean_stamps(t, (np.zeros(5),), "log.mcap")
    assert "\n" not in str(exc.value)


def test_two_different_samples_at_one_stamp_are_refused():
    t = np.array([0, 1, 1, 2], dtype=np.int64)
    with pytest.raises(BadInput, match="two different samples at one stamp, sample 2"):
        clean_stamps(t, (np.array([0.0, 1.0, 1.0, 2.0]), np.array([0.0, 5.0, 6.0, 7.0])),
                     "a.csv")


def test_a_gap_over_the_limit_is_refused_and_the_limit_itself_is_not():
    hour = int(DEFAULT_MAX_GAP_S * 1e9)
    ok = np.array([0, hour, hour + 1], dtype=np.int64)
    assert clean_stamps(ok, (np.zeros(3),), "x")[0].tolist() == [0, 1, 2]
    far = np.array([0, 1, 1 + hour + 1], dtype=np.int64)
    with pytest.raises(BadInput, match="jump by 3600 s at sample 2.*over --max-gap 3600 s"):
        clean_stamps(far, (np.zeros(3),), "x")
    assert clean_stamps(far, (np.zeros(3),), "x", max_gap_s=7200.0)[0].tolist() == [0, 1, 2]


def test_locate_names_the_file_and_line_of_a_joined_record():
    t = np.array([0, 5, 9, 3], dtype=np.int64)

    def locate(i):
        return ("b.csv", f"line {i + 2}") if i >= 2 else ("a.csv", i)

    with pytest.raises(BadInput, match=r"^b\.csv: stamps go backwards at line 5 \(t = 3e-09 s\)"):
        clean_stamps(t, (np.zeros(4),), "joined", locate=locate)


def test_one_sample_or_none_is_kept_as_it_is():
    for n in (0, 1):
        keep, dropped = clean_stamps(np.zeros(n, dtype=np.int64), (np.zeros(n),), "x")
        assert keep.tolist() == list(range(n)) and dropped == 0
