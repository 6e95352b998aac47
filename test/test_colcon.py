"""`colcon build` of the package in a temp workspace: the executables land where `ros2 run`
looks (install/bushing_ros/lib/bushing_ros/) and answer --help."""

import os
import shutil
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
COLCON = Path(sys.executable).parent / "colcon"
PACKAGE_FILES = ("package.xml", "setup.py", "setup.cfg", "resource", "bushing_ros", "config")

pytestmark = pytest.mark.skipif(not COLCON.exists(), reason="colcon not installed in the venv")


@pytest.fixture(scope="module")
def install(tmp_path_factory):
    ws = tmp_path_factory.mktemp("ws")
    src = ws / "src" / "bushing_ros"
    src.mkdir(parents=True)
    # A copy, not a symlink: setuptools writes egg-info into the source tree it builds.
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    for name in PACKAGE_FILES:
        p = ROOT / name
        if p.is_dir():
            shutil.copytree(p, src / name, ignore=ignore)
        else:
            shutil.copy2(p, src / name)
    return ws, ws / "install"


def _run(processes, args, cwd, env=None, timeout=300):
    proc = processes.start(args, cwd=cwd, env=env or dict(os.environ))
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


def test_colcon_build_installs_executables_that_answer_help(processes, install):
    ws, prefix = install
    rc, out, err = _run(processes, [str(COLCON), "--log-base", str(ws / "log"), "build",
                                    "--base-paths", "src", "--build-base", str(ws / "build"),
                                    "--install-base", str(prefix)], cwd=ws)
    assert rc == 0, out + err
    lib = prefix / "bushing_ros" / "lib" / "bushing_ros"
    share = prefix / "bushing_ros" / "share" / "bushing_ros"
    assert (share / "config" / "table2_axial.yaml").is_file()
    assert (share / "package.xml").is_file()
    site = next((prefix / "bushing_ros" / "lib").glob("python3*/site-packages"))
    env = dict(os.environ, PYTHONPATH=str(site))  # the installed package, not the checkout
    for exe, first in (("bushing_node", "usage: bushing_node"),
                       ("rig_emulator", "usage: rig_emulator")):
        path = lib / exe
        assert path.is_file() and os.access(path, os.X_OK), exe
        rc, out, err = _run(processes, [str(path), "--help"], cwd=ws, env=env, timeout=120)
        assert rc == 0, err
        assert out.startswith(first), out
    # The installed code is what ran: it resolves its config from the install share dir.
    rc, out, err = _run(processes, [sys.executable, "-c",
                                    "import bushing_ros; print(bushing_ros.__file__)"],
                        cwd=ws, env=env)
    assert rc == 0 and str(site) in out, out + err
