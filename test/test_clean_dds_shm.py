"""tools/clean_dds_shm.py removes Fast DDS files left by ended processes, never in-use ones."""

import subprocess
import sys

from conftest import ROOT, ProcessGroup

TOOL = ROOT / "tools" / "clean_dds_shm.py"


def run_tool(shm_dir):
    env = {"BUSHING_SHM_DIR": str(shm_dir), "PATH": "/usr/bin:/bin"}
    out = subprocess.run([sys.executable, str(TOOL)], capture_output=True, text=True, env=env,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_keeps_everything_while_a_process_holds_a_file_then_cleans(tmp_path):
    shm = tmp_path / "shm"
    shm.mkdir()
    names = ["fastdds_port7000", "fastdds_port7000_el", "sem.fastdds_port7000_mutex",
             "fastdds_0123abcd"]
    for n in names:
        (shm / n).write_bytes(b"\0" * 64)
    (shm / "other_program").write_bytes(b"x")
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; f = open(sys.argv[1], 'rb'); time.sleep(60)",
         str(shm / "fastdds_port7000")], start_new_session=True)
    try:
        import time

        time.sleep(0.5)
        assert "nothing removed" in run_tool(shm)
        assert sorted(p.name for p in shm.iterdir()) == sorted(names + ["other_program"])
    finally:
        ProcessGroup.stop(holder)
    assert "removed 4" in run_tool(shm)
    assert [p.name for p in shm.iterdir()] == ["other_program"]
