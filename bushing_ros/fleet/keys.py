"""What identifies a job: the sha256 of its input (the log's bytes) and a key over that hash,
the command, its options and the software (its version and the digest of its source files:
`source_digest`), so that a finished job is known again after a restart and a changed log,
option, version or source is run afresh."""

import hashlib
import json
import os
from pathlib import Path

from ..errors import BadInput
from ..files import open_regular

MAX_BAG_FILES = 10_000


def input_files(log: Path) -> list:
    """The files a log is made of: itself, or a bag directory's regular files by name."""
    log = Path(log)
    if log.is_dir():
        files = sorted(p for p in log.rglob("*") if p.is_file())
        if len(files) > MAX_BAG_FILES:
            raise BadInput(f"{log}: more than {MAX_BAG_FILES} files in the bag directory")
        return files
    return [log]


def input_sha256(log) -> str:
    """Hex sha256 of a log: the file's bytes; for a bag directory each file's relative name
    and bytes in name order. BadInput naming a file that cannot be read."""
    log = Path(log)
    files = input_files(log)
    if len(files) == 1 and files[0] == log:
        with open_regular(log, "log") as fh:
            return hashlib.file_digest(fh, "sha256").hexdigest()
    h = hashlib.sha256()
    for f in files:
        rel = os.path.relpath(f, log).encode()
        with open_regular(f, "log") as fh:
            digest = hashlib.file_digest(fh, "sha256").digest()
        h.update(len(rel).to_bytes(4, "big") + rel + digest)
    return h.hexdigest()


_DIGEST = []


def source_digest() -> str:
    """16 hex of the sha256 of bushing_ros's source files (names and bytes), computed once per
    process: a job key's software is the version and this (code changed under one version
    string, a checkout being worked on, is other software)."""
    if not _DIGEST:
        root = Path(__file__).resolve().parents[1]
        h = hashlib.sha256()
        for path in sorted(root.rglob("*.py")):
            h.update(str(path.relative_to(root)).encode())
            h.update(path.read_bytes())
        _DIGEST.append(h.hexdigest()[:16])
    return _DIGEST[0]


def job_key(command: str, inputs: dict, options: list, version: str) -> str:
    """`<command>-<24 hex>`: sha256 over the command, its inputs ({role: hash or upstream
    key}), its options (argv without the paths that depend on where the batch writes) and the
    software version. The same key is the same job; anything changed is another."""
    text = json.dumps({"command": command, "inputs": inputs, "options": list(options),
                       "version": version}, sort_keys=True, separators=(",", ":"))
    return f"{command}-{hashlib.sha256(text.encode()).hexdigest()[:24]}"
