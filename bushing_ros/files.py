"""Files from and for users: bounded reads of regular files only, and outputs that are complete
or absent.

Reading: `open_regular` refuses what is not a regular file (a directory, /dev/zero, a FIFO that
would block forever) before reading a byte; it opens non-blocking and checks the descriptor
itself, so a path swapped after the check cannot hang the reader either. `read_regular` reads
at most `limit + 1` bytes, so a size the file system misreports cannot make it read more.

Writing: `atomic_output(path, what)` writes beside the target (a hidden temporary in the same
directory), fsyncs it and renames it over the target: after a crash, a full disk or any error
the target is either the old file or the complete new one, never a torso. A target that exists
and is not a regular file (/dev/null, /dev/full, a FIFO) is written in place: replacing a
device node is never what the user meant. Every failure is one BadInput naming the file.
"""

import contextlib
import errno
import os
import stat
import tempfile
from pathlib import Path

from .errors import BadInput


def _why(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def open_regular(path, what: str, error=BadInput):
    """A binary file object on `path` if it is a regular file; `error` naming it otherwise."""
    path = str(path)
    try:
        st = os.stat(path)
    except (OSError, ValueError) as exc:
        why = _why(exc) if isinstance(exc, OSError) else "invalid path"
        raise error(f"{path}: cannot read {what} ({why})") from None
    if not stat.S_ISREG(st.st_mode):
        raise error(f"{path}: cannot read {what} ({_kind(st.st_mode)}, not a regular file)")
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise error(f"{path}: cannot read {what} ({_why(exc)})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise error(f"{path}: cannot read {what} ({_kind(st.st_mode)}, not a regular file)")
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_regular(path, limit: int, what: str, error=BadInput) -> bytes:
    """The bytes of a regular file of at most `limit` bytes; `error` naming it otherwise."""
    with open_regular(path, what, error) as fh:
        try:
            data = fh.read(limit + 1)
        except OSError as exc:
            raise error(f"{path}: cannot read {what} ({_why(exc)})") from None
    if len(data) > limit:
        raise error(f"{path}: {what} is over {limit} bytes")
    return data


@contextlib.contextmanager
def atomic_output(path, what: str, mode: str = "wb", encoding: str | None = None,
                  newline: str | None = None):
    """`with atomic_output(p, "parameter file", "w") as fh: fh.write(...)`: the target appears
    complete when the block ends without error, and is untouched (no temporary left) when it
    raises. OSError anywhere (full disk, missing directory, read-only) -> BadInput naming `path`.
    """
    path = Path(path)
    text = "b" not in mode
    if text and encoding is None:
        encoding = "utf-8"
    try:
        st = os.stat(path)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise BadInput(f"{path}: cannot write {what} ({_why(exc)})") from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise BadInput(f"{path}: cannot write {what} (a directory)")
    if st is not None and not stat.S_ISREG(st.st_mode):
        try:
            with open(path, mode, encoding=encoding, newline=newline) as fh:
                yield fh
                fh.flush()
        except OSError as exc:
            raise BadInput(f"{path}: cannot write {what} ({_why(exc)})") from None
        return
    directory = path.parent if str(path.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=directory)
    except OSError as exc:
        why = "no such directory" if exc.errno == errno.ENOENT else _why(exc)
        raise BadInput(f"{path}: cannot write {what} ({why})") from None
    done = False
    try:
        with os.fdopen(fd, mode, encoding=encoding, newline=newline) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        if st is not None:
            os.chmod(tmp, stat.S_IMODE(st.st_mode))
        else:
            _default_mode(tmp)
        os.replace(tmp, path)
        done = True
        _fsync_dir(directory)
    except OSError as exc:
        raise BadInput(f"{path}: cannot write {what} ({_why(exc)})") from None
    finally:
        if not done:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


def _default_mode(tmp):
    """mkstemp makes 0600; a new output gets what open() would have given it (0666 & ~umask)."""
    mask = os.umask(0)
    os.umask(mask)
    os.chmod(tmp, 0o666 & ~mask)


def _fsync_dir(directory):
    """The rename itself is durable only once the directory is synced (POSIX)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_text(path, text: str, what: str) -> Path:
    with atomic_output(path, what, "w") as fh:
        fh.write(text)
    return Path(path)
