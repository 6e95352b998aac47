"""bushing_ros/units.py: the one unit table of programs, rig files, parameter files and CSV
`--units`. Every unit against its definition (written here from the SI definitions, not read
from the table), every reader with every unit of its dimensions, and the per-SI factors that
parameter files use bit for bit equal to the decimal constants they replaced."""

import math
from fractions import Fraction

import numpy as np
import pytest

from bushing_ros.errors import BadInput
from bushing_ros.logs.csv_io import parse_units, read_csv
from bushing_ros.model import param_rules
from bushing_ros.model.params import model_from_flat, model_to_flat
from bushing_ros.model.pipkin_rogers import paper_model
from bushing_ros.rig.config import rig_config_from_dict
from bushing_ros.rig.program import program_from_dict
from bushing_ros.units import MM, UNITS, file_units, per_si, quantity, units_in

# The definitions: 1 in = 25.4 mm exactly; 1 lbf = 0.45359237 kg x 9.80665 m/s^2 exactly.
DEFINED = {
    "length": {"m": 1, "mm": Fraction(1, 1000), "um": Fraction(1, 10**6),
               "µm": Fraction(1, 10**6), "cm": Fraction(1, 100), "in": Fraction(254, 10000)},
    "angle": {"rad": 1, "mrad": Fraction(1, 1000), "deg": math.pi / 180.0},
    "time": {"s": 1, "ms": Fraction(1, 1000), "min": 60, "h": 3600},
    "frequency": {"Hz": 1, "hz": 1, "kHz": 1000, "mHz": Fraction(1, 1000)},
    "rate": {"m/s": 1, "mm/s": Fraction(1, 1000), "um/s": Fraction(1, 10**6),
             "mm/min": None, "cm/s": Fraction(1, 100), "in/s": Fraction(254, 10000)},
    "force": {"N": 1, "kN": 1000, "mN": Fraction(1, 1000),
              "lbf": Fraction("0.45359237") * Fraction("9.80665")},
    "torque": {"N.m": 1, "Nm": 1, "N·m": 1, "N.mm": Fraction(1, 1000)},
    "count": {"": 1},
}
# The per-SI constants parameter files were read with before the one table (units per SI unit).
PER_SI_BEFORE = {"m": 1.0, "mm": 1000.0, "um": 1e6, "in": 1.0 / 0.0254, "rad": 1.0,
                 "mrad": 1000.0, "deg": 180.0 / math.pi}
FORCE_PER_SI_BEFORE = {"N": 1.0, "kN": 1e-3, "lbf": 1.0 / 4.4482216152605, "N.m": 1.0,
                       "Nm": 1.0, "N·m": 1.0, "N.mm": 1000.0}
TIME_PER_SI_BEFORE = {"s": 1.0, "ms": 1000.0}


def test_every_unit_is_its_definition_in_si():
    assert set(UNITS) == set(DEFINED)
    for dim, table in UNITS.items():
        assert set(table) == set(DEFINED[dim]), dim
        for unit, value in table.items():
            want = DEFINED[dim][unit]
            if want is None:       # mm/min: 1e-3 / 60 as the rate it is
                want = Fraction(1, 60000)
            assert value == float(want), (dim, unit)   # the double nearest the definition
    assert UNITS["force"]["lbf"] == 4.4482216152605 and MM == 1e-3


def test_a_quantity_in_every_unit():
    for dim, table in UNITS.items():
        for unit, value in table.items():
            if dim == "angle" or dim == "torque" or dim == "count":
                continue      # programs and rig files state no angles, torques by name
            assert quantity(f"2.5 {unit}", dim, "f.yaml", "x") == 2.5 * value, (dim, unit)
            assert quantity(2.5, dim, "f.yaml", "x", {dim: value}) == 2.5 * value
    assert quantity("3", "count", "f.yaml", "cycles") == 3.0


def test_parameter_files_read_with_the_per_si_constants_they_had():
    """The old per-SI users: a parameter file's displacement unit per metre, its force and time
    units in N and s, bit for bit what the decimal tables gave."""
    for unit, before in PER_SI_BEFORE.items():
        assert param_rules.per_m(unit) == before, unit
        assert per_si(unit, "length", "angle") == before
    for unit, before in FORCE_PER_SI_BEFORE.items():
        assert param_rules.FORCE_UNITS[unit] == 1.0 / before, unit
    for unit, before in TIME_PER_SI_BEFORE.items():
        assert param_rules.TIME_UNITS[unit] == 1.0 / before, unit
    assert set(param_rules.DISPLACEMENT_UNITS) == set(units_in("length", "angle"))
    assert set(param_rules.FORCE_UNITS) == set(units_in("force", "torque"))


FLAT_N_MM = {"units.displacement": "mm", "units.force": "N", "units.time": "s",
             "model.basis": ["d", "d3"], "model.d.g_inf": 1.6222, "model.d.g": [0.0586],
             "model.d.tau": [33.9885], "model.d3.g_inf": 2.0179, "model.d3.g": [0.1994],
             "model.d3.tau": [38.3531]}


@pytest.mark.parametrize("du,fu,tu", [("in", "lbf", "ms"), ("cm", "kN", "min"),
                                      ("µm", "mN", "h"), ("m", "N", "s"), ("um", "lbf", "s")])
def test_a_parameter_file_in_any_units_is_the_same_si_model(du, fu, tu):
    """The Table-2 values converted by hand (Fractions of the definitions) into other units
    load to the SI model of the N/mm file, to rounding."""
    d_per_mm = DEFINED["length"]["mm"] / DEFINED["length"][du]      # file units per mm
    n_per_f = 1 / DEFINED["force"][fu]                               # file units per N
    s_per_t = 1 / DEFINED["time"][tu]
    flat = {"units.displacement": du, "units.force": fu, "units.time": tu,
            "model.basis": ["d", "d3"]}
    for name, k in (("d", 1), ("d3", 3)):
        conv = lambda v, k=k: float(Fraction(v) * n_per_f / d_per_mm ** k)  # noqa: E731
        flat[f"model.{name}.g_inf"] = conv(FLAT_N_MM[f"model.{name}.g_inf"])
        flat[f"model.{name}.g"] = [conv(FLAT_N_MM[f"model.{name}.g"][0])]
        flat[f"model.{name}.tau"] = [float(Fraction(FLAT_N_MM[f"model.{name}.tau"][0])
                                           * s_per_t)]
    want, got = model_from_flat(FLAT_N_MM, "a.yaml"), model_from_flat(flat, "b.yaml")
    for tw, tg in zip(want.terms, got.terms):
        a, b = tw.relaxation, tg.relaxation
        np.testing.assert_allclose([b.g_inf, *b.g, *b.tau], [a.g_inf, *a.g, *a.tau],
                                   rtol=1e-14)
    assert got.calibrated_range_m == pytest.approx(8e-3, rel=1e-14)


def test_a_model_written_in_inches_reads_back():
    m = paper_model()
    back = model_from_flat(model_to_flat(m, "in"), "x.yaml")
    for ta, tb in zip(m.terms, back.terms):
        np.testing.assert_allclose(tb.relaxation.g, ta.relaxation.g, rtol=1e-15)
        assert tb.relaxation.g_inf == pytest.approx(ta.relaxation.g_inf, rel=1e-15)


def test_angles_take_torques_in_parameter_files():
    for du in units_in("angle"):
        for fu in units_in("torque"):
            flat = {**FLAT_N_MM, "units.displacement": du, "units.force": fu}
            model_from_flat(flat, "r.yaml")
        with pytest.raises(BadInput, match="'units.force'.*does not go with"):
            model_from_flat({**FLAT_N_MM, "units.displacement": du}, "r.yaml")


def test_programs_and_rig_files_take_inches_and_pounds():
    p = program_from_dict({"units": {"displacement": "in"}, "tests": [
        {"id": "a", "kind": "ramp_hold", "amplitude": 0.1, "rise_time": "1 s", "hold": 1},
        {"id": "b", "kind": "triangle", "amplitude": "0.2 in", "rate": "0.1 in/s",
         "cycles": 1}]}, "p.yaml")
    assert p.tests[0].fields["amplitude_m"] == 0.1 * 0.0254
    assert p.tests[1].fields["amplitude_m"] == 0.2 * 0.0254
    assert p.tests[1].fields["rate_m_per_s"] == 0.1 * 0.0254
    rig = rig_config_from_dict({"units": {"force": "lbf"},
                         "load_cell": {"noise_sigma": 0.1, "resolution": "10 mN"},
                         "limits": {"force": "2 kN", "stroke": "1 in"}}, "r.yaml")
    assert rig.noise_sigma_N == 0.1 * 4.4482216152605
    assert rig.resolution_N == 10 * 1e-3 and rig.force_limit_N == 2e3
    assert rig.stroke_limit_m == 0.0254


def test_csv_units_of_every_dimension():
    for role, dim in (("time", "time"), ("displacement", "length"), ("force", "force")):
        for unit, value in UNITS[dim].items():
            assert parse_units({role: unit})[role] == value
            assert parse_units(f"{role}={unit}")[role] == value
    assert parse_units("in/lbf/ms") == {"time": 1e-3, "displacement": 0.0254,
                                        "force": 4.4482216152605}


def test_a_csv_in_pounds_and_inches_reads_as_si(tmp_path):
    f = tmp_path / "c.csv"
    f.write_text("t,x,F\n0,0,0\n100,0.1,2\n200,0.2,4\n300,0.1,3\n")
    camp = read_csv(f, columns={"time": "t", "displacement": "x", "force": "F"},
                    units="ms/in/lbf")
    assert list(camp.t_ns) == [0, 100_000_000, 200_000_000, 300_000_000]
    np.testing.assert_array_equal(camp.d, np.array([0, 0.1, 0.2, 0.1]) * 0.0254)
    np.testing.assert_array_equal(camp.f, np.array([0, 2, 4, 3]) * 4.4482216152605)


@pytest.mark.parametrize("call,where", [
    (lambda: quantity("4 yard", "length", "p.yaml", "amplitude"), "p.yaml: field 'amplitude'"),
    (lambda: file_units({"units": {"force": "kgf"}}, "r.yaml"), "r.yaml: field 'units.force'"),
    (lambda: parse_units("force=kgf"), "--units: force="),
    (lambda: parse_units("mm/kgf"), "--units 'mm/kgf'"),
    (lambda: model_from_flat({**FLAT_N_MM, "units.force": "kgf"}, "m.yaml"),
     "m.yaml: parameter 'units.force'"),
])
def test_an_unknown_unit_is_one_line_naming_file_and_field(call, where):
    with pytest.raises(BadInput) as e:
        call()
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(where), msg
    if "kgf" in msg and "--units '" not in msg:
        assert "lbf" in msg or "yard" in msg      # the known units are listed
