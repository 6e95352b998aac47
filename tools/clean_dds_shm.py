"""Remove Fast DDS shared-memory files in /dev/shm that no live process holds.

rmw_fastrtps adds a shared-memory transport in LOCALHOST discovery mode whatever
FASTDDS_BUILTIN_TRANSPORTS says, and Fast DDS leaves its port files and their semaphores behind
on exit; one left half-written by a process killed with SIGKILL breaks later runs
(eProsima/Fast-DDS#1144, #2790). `fastdds shm clean` handles segments with lock files, not these.
Named semaphores are only mapped while in use, so while any process holds a Fast DDS file
nothing is removed: this runs between sessions, not beside them.

    python tools/clean_dds_shm.py [--dry-run]
"""

import os
import sys
from pathlib import Path

SHM = Path(os.environ.get("BUSHING_SHM_DIR", "/dev/shm"))  # a test points it elsewhere
PATTERNS = ("fastdds_*", "sem.fastdds_*")


def held_paths() -> set:
    """Every path under SHM that a process on this machine has open or mapped."""
    prefix = str(SHM.resolve()) + "/"
    held = set()
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            for fd in (proc / "fd").iterdir():
                try:
                    target = os.readlink(fd)
                except OSError:
                    continue
                if target.startswith(prefix):
                    held.add(target.split(" (deleted)")[0])
            with open(proc / "maps", encoding="utf-8", errors="replace") as maps:
                for line in maps:
                    i = line.find(prefix)
                    if i >= 0:
                        held.add(line[i:].strip().split(" (deleted)")[0])
        except (OSError, PermissionError):
            continue
    return held


def main(argv) -> int:
    dry = "--dry-run" in argv
    held = {p for p in held_paths() if Path(p).name.startswith(("fastdds_", "sem.fastdds_"))}
    if held:
        print(f"clean_dds_shm: {len(held)} Fast DDS files in use: a DDS process is running, "
              "nothing removed")
        return 0
    removed = 0
    for pattern in PATTERNS:
        for path in SHM.glob(pattern):
            if not dry:
                try:
                    path.unlink()
                except OSError:
                    continue
            removed += 1
    print(f"clean_dds_shm: {'would remove' if dry else 'removed'} {removed} Fast DDS files "
          "left by ended processes")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
