"""The engine-free parts of `bushing batch` (bushing_ros/fleet/): the robust z-score against
its definition written out with numpy, the outlier rule, the flattened table read back from
CSV and Parquet, the manifest (paths, separators, extra columns, one-line errors) and the job
keys (a byte, an option or the version changed is another job)."""

import csv
import hashlib
import io
import math

import numpy as np
import pytest

from bushing_ros.errors import BadInput
from bushing_ros.fleet import keys, manifest, stats, table


def _z_by_hand(x):
    med = np.median(x)
    mad = np.median(np.abs(x - med))
    return (x - med) / (mad / 0.6744897501960817)      # the normal's 3rd quartile


def test_robust_z_is_the_mad_definition():
    rng = np.random.default_rng(7)
    x = np.r_[rng.normal(10.0, 0.5, 40), 25.0]
    np.testing.assert_allclose(stats.robust_z(x), _z_by_hand(x), rtol=1e-12)
    z = stats.robust_z(x)
    assert z[-1] > 20 and np.all(np.abs(z[:-1]) < 3.5)


def test_robust_z_with_mad_zero_and_missing_values():
    x = np.array([1.0, 1.0, 1.0, 1.0, 4.0, np.nan])
    z = stats.robust_z(x)
    assert math.isnan(z[-1])
    mean_ad = np.mean(np.abs(x[:5] - 1.0))                  # 0.6
    assert z[4] == pytest.approx(3.0 / (mean_ad * math.sqrt(math.pi / 2)))
    assert np.all(stats.robust_z([2.0, 2.0, 2.0]) == 0.0)


def test_outliers_flag_the_odd_part_and_not_a_small_fleet():
    rows = [{"part_id": f"P{i}", "command": "validate", "status": "ok",
             "overall_error_pct": v} for i, v in enumerate([0.08, 0.081, 0.079, 0.08, 1.6])]
    rows.append({"part_id": "bad", "command": "validate", "status": "error",
                 "overall_error_pct": None})
    sp = stats.spread("validate", rows)
    assert [s["column"] for s in sp] == ["overall_error_pct"] and sp[0]["n"] == 5
    assert [o["part_id"] for o in stats.outliers(sp)] == ["P4"]
    assert stats.outliers(sp, min_fleet=6) == []
    assert stats.verdicts([{"command": "diagnose", "status": "ok", "verdict.0": "friction",
                            "verdict.1": "mullins"},
                           {"command": "diagnose", "status": "ok", "verdict.0": "none"},
                           {"command": "diagnose", "status": "ok", "verdict.0": "none"}]) == {
        "none": 2, "friction": 1, "mullins": 1}


def _sheet_rows(values, u, inside=None, column="K_abs_N_per_mm"):
    """Data-sheet rows of a fleet: one cell, its value and own uncertainty per part."""
    inside = inside or [True] * len(values)
    unit = "_N_per_mm" if column.endswith("_N_per_mm") else "_deg"
    u_col = column[: -len(unit)] + "_u" + unit
    return [{"part_id": f"P{i}", "command": "datasheet", "status": "ok",
             f"cell.f1Hz.{column}": v, f"cell.f1Hz.{u_col}": w,
             "cell.f1Hz.in_calibrated_range": ok}
            for i, (v, w, ok) in enumerate(zip(values, u, inside))]


FLEET_K = [30.40, 30.41, 30.39, 30.40, 30.42, 30.38, 30.40]


def test_a_part_that_differs_beyond_the_fleet_and_its_own_uncertainty_is_flagged():
    rows = _sheet_rows(FLEET_K + [32.0], [0.01] * 8)
    sp = stats.spread("datasheet", rows)
    assert [(s["column"], s["kind"]) for s in sp] == [("cell.f1Hz.K_abs_N_per_mm", "behaviour")]
    out = stats.outliers(sp)
    assert [(o["part_id"], o["u"]) for o in out] == [("P7", 0.01)]


def test_a_difference_its_own_uncertainty_allows_is_not_flagged():
    # far outside the fleet's (tiny) spread, 5 % off, but within 3.5 of its own sigmas
    rows = _sheet_rows(FLEET_K + [32.0], [0.01] * 7 + [0.5])
    sp = stats.spread("datasheet", rows)
    assert abs(sp[0]["z"][7]) > 100 and stats.outliers(sp) == []


def test_a_difference_below_the_tolerance_is_not_flagged():
    rows = _sheet_rows(FLEET_K + [30.60], [0.001] * 8)      # 0.66 % off, 200 own sigmas
    sp = stats.spread("datasheet", rows)
    assert abs(sp[0]["z"][7]) > 3.5 and stats.outliers(sp) == []
    assert [o["part_id"] for o in stats.outliers(sp, tolerance_pct=0.5)] == ["P7"]


def test_a_cell_outside_the_calibrated_range_is_shown_not_judged():
    rows = _sheet_rows(FLEET_K + [32.0], [0.01] * 8, inside=[True] * 7 + ["false"])
    sp = stats.spread("datasheet", rows)
    assert sp[0]["inside"] == [True] * 7 + [False] and stats.outliers(sp) == []


def test_fitted_parameters_are_shown_never_judged():
    taus = [2.9, 3.1, 3.0, 3.0, 42.0, 3.05, 2.95]        # a part whose fit took another valley
    rows = [{"part_id": f"P{i}", "command": "calibrate-direct", "status": "ok",
             "fitted.d.tau.0": t, "fit_error_pct_max": 1.0 + (i == 5) * 5.0}
            for i, t in enumerate(taus)]
    sp = stats.spread("calibrate-direct", rows)
    assert {s["column"]: s["kind"] for s in sp} == {"fitted.d.tau.0": None,
                                                    "fit_error_pct_max": None}
    assert abs(sp[0]["z"][4]) > 100 and stats.outliers(sp) == []


def test_an_error_is_flagged_only_where_it_is_worse_than_the_fleet():
    errs = [0.080, 0.081, 0.079, 0.080, 0.082, 0.078]
    rows = [{"part_id": f"P{i}", "command": "validate", "status": "ok",
             "overall_error_pct": v} for i, v in enumerate(errs + [0.01, 0.115, 0.40])]
    sp = stats.spread("validate", rows)
    z = dict(zip(sp[0]["parts"], sp[0]["z"]))
    assert z["P6"] < -3.5 and z["P7"] > 3.5       # better, and worse by less than 1.5x
    assert [o["part_id"] for o in stats.outliers(sp)] == ["P8"]


SUMMARY = {"E_pct": {"d": 0.1 + 0.2, "d3": 1e-300}, "tests_used": ["a", "b"], "skipped": [],
           "modes": {"d": 2}, "ok": True, "note": None, "tau": [1 / 3, 2 / 3]}


def test_flatten_names_every_field():
    assert table.flatten(SUMMARY) == {
        "E_pct.d": 0.1 + 0.2, "E_pct.d3": 1e-300, "tests_used.0": "a", "tests_used.1": "b",
        "skipped": "[]", "modes.d": 2, "ok": True, "note": None, "tau.0": 1 / 3,
        "tau.1": 2 / 3}
    assert table.flatten({}) == {}


def test_csv_and_parquet_give_the_floats_back_exactly(tmp_path):
    rows = [dict(part_id="A", command="calibrate-paper", status="ok", **table.flatten(SUMMARY)),
            dict(part_id="B", command="validate", status="error", error="x.mcap: damaged",
                 overall_error_pct=0.08154507323803592)]
    table.write_csv(rows, tmp_path / "r.csv")
    got = list(csv.DictReader(io.StringIO((tmp_path / "r.csv").read_text())))
    assert list(got[0])[:len(table.ROW_COLUMNS)] == list(table.ROW_COLUMNS)
    assert float(got[0]["E_pct.d"]) == 0.1 + 0.2 and float(got[0]["tau.0"]) == 1 / 3
    assert got[0]["ok"] == "true" and got[1]["E_pct.d"] == "" and got[1]["error"]
    pq = pytest.importorskip("pyarrow.parquet")
    table.write_parquet(rows, tmp_path / "r.parquet")
    t = pq.read_table(tmp_path / "r.parquet")
    assert str(t.schema.field("E_pct.d").type) == "double"
    assert str(t.schema.field("modes.d").type) == "int64"
    assert str(t.schema.field("ok").type) == "bool"
    back = t.to_pylist()
    assert back[0]["E_pct.d3"] == 1e-300 and back[1]["overall_error_pct"] == 0.08154507323803592
    assert back[1]["E_pct.d"] is None and back[0]["tests_used.1"] == "b"


def test_manifest_paths_separators_and_extra_columns(tmp_path):
    (tmp_path / "logs").mkdir()
    m = tmp_path / "week.csv"
    m.write_bytes("\ufefflog;part_id;fit_tests;holdout_tests;params;operator\n"
                  "logs/a.mcap;A-1;T1 T2;V1,V2;p.yaml;Jo\n"
                  "logs/b.mcap;;;;;\n\n".encode())
    a, b = manifest.read_manifest(m)
    assert a.log == (tmp_path / "logs" / "a.mcap").resolve() and a.part_id == "A-1"
    assert a.fit_tests == ("T1", "T2") and a.holdout_tests == ("V1", "V2")
    assert a.params == (tmp_path / "p.yaml").resolve() and a.extra == {"operator": "Jo"}
    assert b.part_id == "b" and b.params is None and b.fit_tests == ()
    assert manifest.folder_names([a, b, b, a]) == ["A-1", "b", "b-2", "A-1-2"]


@pytest.mark.parametrize("text, says", [
    ("part_id\nA\n", "no 'log' column"),
    ("log,part_id\n,A\n", "line 2: column 'log' is empty"),
    ("log\na.mcap,b\n", "line 2: 2 cells, the header has 1"),
    ("log,log\na\n", "column 'log' is given twice"),
    ("log\n", "lists no log"),
    ("", "manifest is empty"),
])
def test_manifest_errors_are_one_line(tmp_path, text, says):
    m = tmp_path / "m.csv"
    m.write_text(text)
    with pytest.raises(BadInput, match=says) as exc:
        manifest.read_manifest(m)
    assert "\n" not in str(exc.value) and str(m) in str(exc.value)


def test_paths_folders_and_globs(tmp_path):
    for name in ("b.mcap", "a.mcap", "notes.md"):
        (tmp_path / name).write_bytes(b"x")
    bag = tmp_path / "bag1"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("x")
    assert [e.part_id for e in manifest.from_paths([tmp_path])] == ["a", "b", "bag1"]
    assert [e.part_id for e in manifest.from_paths([str(tmp_path / "*.mcap")])] == ["a", "b"]
    with pytest.raises(BadInput, match="matches no log"):
        manifest.from_paths([str(tmp_path / "*.csv")])
    with pytest.raises(BadInput, match="no such log"):
        manifest.from_paths([tmp_path / "c.mcap"])


def test_input_hash_and_job_key(tmp_path):
    f = tmp_path / "a.mcap"
    f.write_bytes(b"abc" * 1000)
    assert keys.input_sha256(f) == hashlib.sha256(b"abc" * 1000).hexdigest()
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("m")
    (bag / "bag_0.mcap").write_bytes(b"1")
    h = keys.input_sha256(bag)
    (bag / "bag_0.mcap").write_bytes(b"2")
    assert keys.input_sha256(bag) != h
    (bag / "bag_0.mcap").write_bytes(b"1")
    assert keys.input_sha256(bag) == h
    with pytest.raises(BadInput, match="cannot read log"):
        keys.input_sha256(tmp_path / "missing.mcap")
    k = keys.job_key("validate", {"log": h}, ["--window", "60"], "0.1.0")
    assert k.startswith("validate-") and k == keys.job_key("validate", {"log": h},
                                                           ["--window", "60"], "0.1.0")
    assert len({k, keys.job_key("validate", {"log": h}, ["--window", "30"], "0.1.0"),
                keys.job_key("validate", {"log": h}, ["--window", "60"], "0.2.0"),
                keys.job_key("validate", {"log": h + "0"}, ["--window", "60"], "0.1.0")}) == 4


def test_a_job_run_by_other_source_code_is_another_job(monkeypatch):
    """The key's software is the version and the digest of the package's source: the same
    version string over changed code (a checkout being worked on) keys other jobs."""
    first = keys.source_digest()
    assert len(first) == 16 and keys.source_digest() == first            # once per process
    monkeypatch.setattr(keys, "_DIGEST", [])
    real = keys.Path.read_bytes
    monkeypatch.setattr(keys.Path, "read_bytes",
                        lambda p: real(p) + (b"#" if p.name == "stats.py" else b""))
    other = keys.source_digest()
    assert other != first
    assert (keys.job_key("diagnose", {"log": "a"}, [], f"0.1.0+{first}")
            != keys.job_key("diagnose", {"log": "a"}, [], f"0.1.0+{other}"))
