"""The README's colcon recipe, run as written: clone into a workspace's src/, colcon build,
source install/setup.bash, run from install/.

The recipe is read from the README's "On a ROS 2 install" block, so that this test breaks when
the README drifts. Two substitutions only: HOME is a temporary directory (so `~/ws` is a fresh
workspace) and `<this repository>` is this checkout (its committed HEAD: a clone, as a user gets).
`ros2 run bushing_ros X` becomes install/bushing_ros/lib/bushing_ros/X where the venv has no
`ros2` command (the pip wheels carry no ros2cli); that is the file `ros2 run` would start.
"""

import os
import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT, ProcessGroup, ros_env

VENV_BIN = Path(sys.executable).parent
COLCON = VENV_BIN / "colcon"
README = ROOT / "README.md"
TABLE2_INSTANT_N = {  # Table 2 at t = 0: G1(0) (N/mm) and G3(0) (N/mm^3)
    "d": 1.6222 + 0.0586 + 0.1860, "d3": 2.0179 + 0.1994 + 0.2814}

pytestmark = [pytest.mark.skipif(not COLCON.exists(), reason="colcon not installed in the venv"),
              pytest.mark.skipif(shutil.which("git") is None, reason="git not installed")]


def readme_recipe(text=None):
    """The shell commands of the README's colcon block, continuation lines joined."""
    text = README.read_text(encoding="utf-8") if text is None else text
    section = text.split("## On a ROS 2 install", 1)[1]
    block = re.search(r"```bash\n(.*?)```", section, re.S)
    assert block, "README: no ```bash block under 'On a ROS 2 install'"
    return [line.strip() for line in block.group(1).replace("\\\n", " ").splitlines()
            if line.strip()]


def test_readme_recipe_is_the_one_this_test_runs():
    """Clone into src/, build, source, ros2 run from install/: the steps the README gives."""
    lines = readme_recipe()
    assert re.fullmatch(r"mkdir -p ~/ws/src && git clone <this repository> ~/ws/src/bushing_ros",
                        lines[0]), lines[0]
    assert "colcon build" in lines[1] and "source install/setup.bash" in lines[1]
    assert lines[2].startswith("ros2 run bushing_ros bushing_node --ros-args")
    assert "install/bushing_ros/share/bushing_ros/config/table2_axial.yaml" in lines[2]
    assert lines[3].startswith("ros2 run bushing_ros rig_emulator")


def _ros2_run(line, ws):
    if shutil.which("ros2", path=os.environ.get("PATH")):
        return line
    return re.sub(r"ros2 run bushing_ros (\S+)",
                  lambda m: str(ws / "install" / "bushing_ros" / "lib" / "bushing_ros" /
                                m.group(1)), line)


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    """HOME with ~/ws built by the README's first two lines; returns (home, ws, env)."""
    if subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"],
                      capture_output=True).returncode != 0:
        pytest.skip("not a git checkout: nothing to clone")
    home = tmp_path_factory.mktemp("home")
    env = ros_env(HOME=home, PATH=f"{VENV_BIN}{os.pathsep}{os.environ.get('PATH', '')}")
    env.pop("PYTHONPATH", None)
    env.pop("AMENT_PREFIX_PATH", None)
    lines = readme_recipe()
    script = "set -e\n" + "\n".join(lines[:2]).replace("<this repository>", str(ROOT)) + "\n"
    group = ProcessGroup()
    try:
        proc = group.start(["bash", "-c", script], cwd=home, env=env)
        out, err = proc.communicate(timeout=600)
    finally:
        group.close()
    assert proc.returncode == 0, (out + err)[-3000:]
    return home, home / "ws", env


def _sourced(ws, command):
    """command after `source install/setup.bash` in the workspace (as the recipe's shell is)."""
    return ["bash", "-c", f"cd {ws} && source install/setup.bash && {command}"]


def test_build_installs_the_package_where_ros2_run_looks(workspace):
    home, ws, env = workspace
    assert (ws / "src" / "bushing_ros" / ".git").exists()       # a clone, not a copy
    share = ws / "install" / "bushing_ros" / "share" / "bushing_ros"
    for rel in ("package.xml", "config/table2_axial.yaml", "config/programs/paper_table1.yaml",
                "tools/check_log_contract.py"):
        assert (share / rel).is_file(), rel
    lib = ws / "install" / "bushing_ros" / "lib" / "bushing_ros"
    for exe in ("bushing_node", "rig_emulator"):
        assert os.access(lib / exe, os.X_OK), exe
    # the sourced workspace imports the installed package, not this checkout's editable one
    out = subprocess.run(_sourced(ws, f"{sys.executable} -c "
                                      "'import bushing_ros; print(bushing_ros.__file__)'"),
                         capture_output=True, text=True, env=env, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().startswith(str(ws / "install")), out.stdout


@pytest.mark.parametrize("exe", ["bushing_node", "rig_emulator"])
def test_installed_executables_answer_help(processes, workspace, exe):
    home, ws, env = workspace
    line = _ros2_run(f"ros2 run bushing_ros {exe} --help", ws)
    proc = processes.start(_sourced(ws, line), env=env)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert out.startswith(f"usage: {exe}"), out


def test_node_started_by_the_readme_line_answers_a_sample(processes, workspace):
    """The README's bushing_node line, from install/: one sample from rest at 4 mm gives the
    instantaneous force of Table 2, G1(0) d + G3(0) d^3 (a jump from rest)."""
    pytest.importorskip("rclpy")
    from ros_peer import Peer, private_context

    home, ws, env = workspace
    node = processes.start(_sourced(ws, "exec " + _ros2_run(readme_recipe()[2], ws)),
                           env=env, stdout=subprocess.DEVNULL)
    try:
        with private_context() as context:
            peer = Peer(context)
            try:
                peer.connect(timeout=60)
                force = peer.exchange(10**9, 0.004)
            finally:
                peer.close()
    finally:
        rc = ProcessGroup.stop(node, signal.SIGINT, timeout=20)
    d_mm = 4.0
    expected = TABLE2_INSTANT_N["d"] * d_mm + TABLE2_INSTANT_N["d3"] * d_mm**3
    assert force == pytest.approx(expected, rel=1e-12)
    assert rc == 0, node.stderr.read()[-2000:]
