"""`diagnosis/split.choose`: which tests are fitted and which held out, on records assembled
from test lists whose split is known by construction: the paper's Table-1 matrix fitted whole
(three rise times per amplitude, holds of at least the paper's window), like tests (kind, sign,
hold) alternating fit / held out in time order, lone tests fitted, and the fallbacks."""

from bushing_ros.diagnosis import dataset, split
from bushing_ros.model import paper_model
from bushing_ros.synth import build_campaign, programs, table1_specs

MM = 1e-3


def _segments(specs):
    camp = build_campaign(paper_model(), specs, sample_rate_hz=2.0, rest_s=5.0)
    return dataset.to_record(camp).segments


def test_the_paper_matrix_is_fitted_whole_and_like_tests_alternate():
    matrix = table1_specs(amplitudes_m=(4e-3, 8e-3), rise_times_s=(0.5, 1.0, 2.0),
                          test_end_s=62.5)
    too_few = table1_specs(amplitudes_m=(6e-3,), rise_times_s=(0.5, 1.0), test_end_s=62.5)
    tri = [programs.triangle(f"tri{k}", 5 * MM, 2 * MM, cycles=1, rest_s=2.0) for k in range(4)]
    lone = [programs.sine("sine", 2 * MM, 0.5, cycles=2, rest_s=2.0)]
    specs = matrix + tri[:2] + too_few + tri[2:] + lone
    fit_ids, ho_ids, how = split.choose(_segments(specs))
    order = [s.id for s in specs]
    assert split.paper_matrix(_segments(specs)) == [s.id for s in matrix]
    # the two 6 mm ramp-holds are not a matrix (two rise times) but like tests: they alternate
    want_fit = [s.id for s in matrix] + ["tri0", "tri2", too_few[0].id, "sine"]
    want_ho = ["tri1", too_few[1].id, "tri3"]
    assert fit_ids == sorted(want_fit, key=order.index)
    assert ho_ids == sorted(want_ho, key=order.index)
    assert "matrix (6 tests) is fitted" in how


def test_short_holds_are_no_matrix():
    specs = table1_specs(amplitudes_m=(4e-3,), rise_times_s=(0.5, 1.0, 2.0), test_end_s=30.0)
    segs = _segments(specs)
    assert split.paper_matrix(segs) == []
    fit_ids, ho_ids, _how = split.choose(segs)
    assert (fit_ids, ho_ids) == ([specs[0].id, specs[2].id], [specs[1].id])


def test_no_two_like_tests_hold_out_every_second_one():
    specs = [programs.triangle("tri", 5 * MM, 2 * MM, cycles=1, rest_s=2.0),
             programs.sine("sine", 2 * MM, 0.5, cycles=2, rest_s=2.0),
             programs.ramp_hold("rh", 3 * MM, 1.0, 10.0, rest_s=2.0)]
    fit_ids, ho_ids, how = split.choose(_segments(specs))
    assert (fit_ids, ho_ids) == (["tri", "rh"], ["sine"])
    assert how.startswith("no two like tests")


def test_one_test_holds_nothing_out():
    fit_ids, ho_ids, how = split.choose(_segments([programs.sine("s", 2 * MM, 0.5, 2)]))
    assert (fit_ids, ho_ids, how) == (["s"], [], "one test: nothing can be held out")
