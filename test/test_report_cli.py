"""`bushing report`: real PNG files with content, report.md naming them, clear bad-input errors."""

import json
import subprocess
import sys

import numpy as np
import pytest


def bushing(*args, check=True):
    out = subprocess.run([sys.executable, "-m", "bushing_ros", *map(str, args)],
                         capture_output=True, text=True, timeout=300)
    if check:
        assert out.returncode == 0, out.stderr
    return out


@pytest.fixture(scope="module")
def smoke_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("report") / "smoke.mcap"
    bushing("simulate", "--program", "config/programs/smoke.yaml", "-o", path)
    return path


def test_report_figures_and_markdown(smoke_log, tmp_path):
    import matplotlib.image as mpimg

    out = tmp_path / "rep"
    res = bushing("report", smoke_log, "--params", "config/examples/friction.yaml", "-o", out,
                  "--json")
    summary = json.loads(res.stdout.strip().splitlines()[-1])
    assert summary["tests"] == 3
    # the log is the Table 2 bushing, the model has friction: the error is real, not zero
    assert summary["overall_error_pct"] > 1.0
    md = (out / "report.md").read_text()
    assert len(summary["figures"]) >= 5
    for fig in summary["figures"]:
        with open(fig, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
        img = mpimg.imread(fig)
        assert img.shape[0] > 200 and img.shape[1] > 300
        assert float(np.std(img[..., :3])) > 0.02  # not a blank canvas
        assert f"({fig.split('/')[-1]})" in md
    for test_id in ("ramp_4mm", "tri_neg", "sine_pre"):
        assert f"| {test_id} |" in md


def test_report_same_model_has_zero_error(smoke_log, tmp_path):
    res = bushing("report", smoke_log, "-o", tmp_path / "same", "--json")
    assert json.loads(res.stdout.strip().splitlines()[-1])["overall_error_pct"] == 0.0


def test_report_bad_input_exits_2_with_one_line(tmp_path):
    res = bushing("report", tmp_path / "missing.mcap", "-o", tmp_path / "x", check=False)
    assert res.returncode == 2
    assert len(res.stderr.strip().splitlines()) == 1 and "missing.mcap" in res.stderr
    bad = tmp_path / "junk.mcap"
    bad.write_bytes(b"not an mcap file at all")
    res = bushing("report", bad, "-o", tmp_path / "y", check=False)
    assert res.returncode == 2 and "junk.mcap" in res.stderr
