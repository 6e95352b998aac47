"""Many joints' parameters (`model/joint_params`): `joints` + `joint_params.<name>.*`, the
shipped examples."""

import math
from pathlib import Path

import pytest

from bushing_ros.model.joint_params import load_joint_models
from bushing_ros.model.params import ParamsError, load_model, read_ros_params_yaml

ROOT = Path(__file__).resolve().parents[1]
VEHICLE = ROOT / "config" / "vehicle_8.yaml"
SIX_DOF = ROOT / "config" / "bushing_6dof.yaml"
TABLE2_FILE = ROOT / "config" / "table2_axial.yaml"


def test_vehicle_example_in_si():
    names, models = load_joint_models(VEHICLE)
    assert names == ["lca_front_left", "lca_rear_left", "uca_left", "strut_top_left",
                     "lca_front_right", "lca_rear_right", "uca_right", "strut_top_right"]
    lca = models[0]
    assert [t.basis_name for t in lca.terms] == ["d", "d3"]
    d, d3 = (t.relaxation for t in lca.terms)
    # 3000 N/mm = 3e6 N/m; 60 N/mm^3 = 6e10 N/m^3; time constants in s as written
    assert d.g_inf == pytest.approx(3e6, rel=1e-15) and d.tau == (0.02, 2.8, 34.0)
    assert d3.g_inf == pytest.approx(6e10, rel=1e-15) and d3.g == pytest.approx((6e9, 8e9))
    assert lca.calibrated_range_m == pytest.approx(4e-3)
    assert [t.basis_name for t in models[1].terms] == ["d", "d_abs_d"]
    assert models[1].terms[1].relaxation.g_inf == pytest.approx(40.0 * 1e6)
    for left, right in zip(models[:4], models[4:]):   # mirror images, written out twice
        assert left == right
    assert len({m.n_modes for m in models}) == 3


def test_six_dof_example_rotations_in_rad_and_newton_metres():
    names, models = load_joint_models(SIX_DOF)
    assert names == ["tx", "ty", "tz", "rx", "ry", "rz"]
    rx, ry = models[3], models[4]
    assert rx.terms[0].relaxation.g_inf == 570.0           # N.m/rad: no unit conversion
    assert rx.calibrated_range_m == 0.2                    # rad
    assert ry.terms[1].relaxation.g_inf == 700000.0        # N.m/rad^3
    assert models[0].terms[0].relaxation.g_inf == pytest.approx(6e5)   # 600 N/mm


def test_examples_read_the_same_through_rcl(tmp_path):
    """What rclpy hands the node from --params-file gives the same models as the file."""
    rclpy = pytest.importorskip("rclpy")
    from rclpy.context import Context

    for path in (VEHICLE, SIX_DOF):
        ctx = Context()
        rclpy.init(args=["--ros-args", "--params-file", str(path)], context=ctx)
        try:
            node = rclpy.create_node("bushing_node", context=ctx,
                                     automatically_declare_parameters_from_overrides=True)
            flat = {k: p.value for k, p in node._parameters.items() if k != "use_sim_time"}
            node.destroy_node()
        finally:
            rclpy.shutdown(context=ctx)
        assert load_joint_models(flat) == load_joint_models(path)


def test_defaults_and_fallbacks(tmp_path):
    names, models = load_joint_models({})
    assert names == ["axial"] and models == [load_model(TABLE2_FILE)]
    table2 = read_ros_params_yaml(TABLE2_FILE)
    flat = {**table2, "joints": ["a", "b", "c"], "joint_name": "x",
            "joint_params.b.model.basis": ["d"], "joint_params.b.model.d.g_inf": 2.0,
            "joint_params.b.units.displacement": "m"}
    names, models = load_joint_models(flat)
    assert names == ["a", "b", "c"]
    assert models[0] == models[2] == load_model(TABLE2_FILE)
    assert models[1].terms[0].relaxation.g_inf == 2.0 and models[1].n_modes == 0
    # a per-joint file, relative to the file that names it
    (tmp_path / "joint.yaml").write_text(TABLE2_FILE.read_text())
    main = tmp_path / "main.yaml"
    main.write_text("bushing_node:\n  ros__parameters:\n    joints: [p, q]\n"
                    "    joint_params:\n      q:\n        params_file: joint.yaml\n")
    names, models = load_joint_models(main)
    assert models[1] == load_model(TABLE2_FILE)
    assert models[0] == load_model(TABLE2_FILE)   # no node model: the paper's Table 2


@pytest.mark.parametrize("flat, match", [
    ({"joints": "a b"}, r"'joints\[0\]'.*not a joint name"),
    ({"joints": []}, "non-empty list"),
    ({"joints": 3}, "non-empty list"),
    ({"joints": ["a", "a"]}, "names joint 'a' twice"),
    ({"joints": ["a.b"]}, "not a joint name"),
    ({"joints": ["x" * 65]}, "not a joint name"),
    ({"joints": [f"j{i}" for i in range(10_001)]}, "over the limit 10000"),
    ({"joints": ["a"], "joint_params.b.model.basis": ["d"]}, "joint 'b' is not in 'joints'"),
    ({"joints": ["a"], "joint_params.a.colour": "red"}, "'joint_params.a.colour': not a joint"),
    ({"joints": ["a"], "joint_params.a.units.displacement": "m"},
     r"joint 'a'.*'model.basis': is required"),
    ({"joints": ["a"], "joint_params.a.model.basis": ["d"], "joint_params.a.model.d.g_inf": "x"},
     r"joint 'a' \(joint_params.a.\*\): parameter 'model.d.g_inf': must be a number"),
    ({"joints": ["a"], "joint_params.a.model.basis": ["d"], "joint_params.a.model.d.g_inf": 1.0,
      "joint_params.a.units.displacement": "rad"}, "an angle takes a torque"),
    ({"joints": ["a"], "joint_params.a.params_file": "missing.yaml"},
     r"joint 'a'.*missing.yaml: cannot read"),
    ({"joints": ["a"], "joint_params.a.params_file": "x.yaml",
      "joint_params.a.model.basis": ["d"]}, "excludes inline"),
    ({"joints": ["a"], "joint_params.a.params_file": 5}, "must be a file path"),
])
def test_bad_joint_parameters_are_one_line_errors(flat, match):
    with pytest.raises(ParamsError, match=match) as err:
        load_joint_models(flat, source="f.yaml")
    assert "\n" not in str(err.value) and str(err.value).startswith("f.yaml")


def test_torque_units_convert():
    flat = {"joints": ["r"], "joint_params.r.units.displacement": "deg",
            "joint_params.r.units.force": "N.mm", "joint_params.r.model.basis": ["d"],
            "joint_params.r.model.d.g_inf": 1.0}
    _, (m,) = load_joint_models(flat)
    # 1 N.mm per degree = 1e-3 N.m per (pi/180) rad
    assert m.terms[0].relaxation.g_inf == pytest.approx(1e-3 * 180.0 / math.pi, rel=1e-15)
