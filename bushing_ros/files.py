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
            # read(n) allocates n bytes at once: ask for what the file says it holds (+1 to
            # see its end), then in 1 MiB pieces if it grows, never past limit + 1 in all
            size = os.fstat(fh.fileno()).st_size
            parts = [fh.read(min(limit, size) + 1)]
            total = len(parts[0])
            while total <= limit and parts[-1]:
                parts.append(fh.read(min(1 << 20, limit + 1 - total)))
                total += len(parts[-1])
        except OSError as exc:
            raise error(f"{path}: cannot read {what} ({_why(exc)})") from None
    if total > limit:
        raise error(f"{path}: {what} is over {limit} bytes")
    return b"".join(parts)


def temp_beside(path, what: str):
    """A new empty temporary file beside `path` to write the output into, or None when `path`
    exists and is not a regular file (write it in place). BadInput if neither can be."""
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise BadInput(f"{path}: cannot write {what} ({_why(exc)})") from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise BadInput(f"{path}: cannot write {what} (a directory)")
    if st is not None and not stat.S_ISREG(st.st_mode):
        return None
    directory = path.parent if str(path.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=directory)
    except OSError as exc:
        why = "no such directory" if exc.errno == errno.ENOENT else _why(exc)
        raise BadInput(f"{path}: cannot write {what} ({why})") from None
    os.close(fd)
    return tmp


def commit(tmp, path, what: str):
    """Rename the finished, fsynced temporary `tmp` over `path` (keeping an old file's mode)."""
    path = Path(path)
    try:
        try:
            os.chmod(tmp, stat.S_IMODE(os.stat(path).st_mode))
        except FileNotFoundError:
            _default_mode(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        discard(tmp)
        raise BadInput(f"{path}: cannot write {what} ({_why(exc)})") from None
    _fsync_dir(path.parent if str(path.parent) else Path("."))


def discard(tmp):
    if tmp is not None:
        with contextlib.suppress(OSError):
            os.unlink(tmp)


@contextlib.contextmanager
def atomic_output(path, what: str, mode: str = "wb", encoding: str | None = None,
                  newline: str | None = None):
    """`with atomic_output(p, "parameter file", "w") as fh: fh.write(...)`: the target appears
    complete when the block ends without error, and is untouched (no temporary left) when it
    raises. OSError anywhere (full disk, missing directory, read-only) -> BadInput naming `path`.
    """
    if "b" not in mode and encoding is None:
        encoding = "utf-8"
    tmp = temp_beside(path, what)
    done = False
    try:
        with open(path if tmp is None else tmp, mode, encoding=encoding,
                  newline=newline) as fh:
            yield fh
            fh.flush()
            if tmp is not None:
                os.fsync(fh.fileno())
        if tmp is not None:
            commit(tmp, path, what)
        done = True
    except OSError as exc:
        raise BadInput(f"{path}: cannot write {what} ({_why(exc)})") from None
    finally:
        if not done:
            discard(tmp)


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


def output_dir(path, what: str = "report directory") -> Path:
    """`path` as an existing (created if need be) writable directory, or BadInput naming it."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise BadInput(f"{path}: cannot write {what} (exists and is not a directory)") from None
    except OSError as exc:
        raise BadInput(f"{path}: cannot write {what} ({_why(exc)})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise BadInput(f"{path}: cannot write {what} (not writable)")
    return path


def save_figure(fig, path, **kwargs) -> Path:
    """matplotlib's savefig through atomic_output (format from the suffix, PNG by default)."""
    path = Path(path)
    kwargs.setdefault("format", path.suffix[1:].lower() or "png")
    with atomic_output(path, "figure") as fh:
        fig.savefig(fh, **kwargs)
    return path
