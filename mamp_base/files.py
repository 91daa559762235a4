"""Output files that are never half-written, and checksums that catch damaged cache files.

Every output (solution, picture, GIF, HLUT, primitive set, run rows) goes through
:func:`output`: the writer writes a temporary file next to the target, which is flushed,
fsynced and renamed over the target, so a kill at any moment leaves the old file or the new
one. Targets that are not regular files are never replaced by a rename (that would turn
``/dev/full`` into a regular file, or replace the ``/dev/stdout`` link): their bytes are
copied into them, and a failed write (``/dev/full``: no space) is an error, never a silent
"wrote". ``-`` means standard output. Symbolic links to regular files are followed (the
target file is replaced, the link kept).

Temporary files are named ``.NAME.tmp-PID-N.SUFFIX`` (:func:`is_temporary`); a SIGKILL between
creation and rename can leave one behind, never a truncated target.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import stat
import sys
from pathlib import Path
from collections.abc import Iterator

from mamp_base.errors import Problem, UserError

_serial = itertools.count()


def is_temporary(path: str | Path) -> bool:
    """True for a temporary file of :func:`output` (left only by a kill before its rename)."""
    name = Path(path).name
    return name.startswith(".") and ".tmp-" in name


def _target_kind(path: Path) -> str:
    """'stdout', 'new', 'regular' or 'special' (device, pipe, socket: written in place)."""
    if str(path) == "-":
        return "stdout"
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return "new"
    except OSError:
        return "new"  # e.g. a dangling link: the rename will tell
    if stat.S_ISDIR(st.st_mode):
        raise UserError(Problem(str(path), "", "is a directory, not a file", "give a file name"))
    return "regular" if stat.S_ISREG(st.st_mode) else "special"


def _fail(path: Path, err: OSError, what: str) -> UserError:
    fix = None
    if err.errno in (13, 30):  # EACCES, EROFS
        fix = "choose a writable place (--out)"
    elif err.errno == 28:  # ENOSPC
        fix = "free some space or write elsewhere"
    elif err.errno == 2:
        fix = "create the folder first"
    return UserError(Problem(str(path), "", f"cannot write the {what}: {err.strerror or err}", fix))


@contextlib.contextmanager
def output(path: str | Path, what: str = "file") -> Iterator[Path]:
    """Yield a temporary path to write ``path``'s new content to; on a clean exit it becomes
    ``path`` (renamed in, or copied into a non-regular target). Any OSError becomes one
    UserError line (file, what, why, a fix); on an exception the temporary file is removed."""
    target = Path(path)
    kind = _target_kind(target)
    real = Path(os.path.realpath(target)) if kind == "regular" else target
    if kind in ("stdout", "special"):
        folder = Path(os.environ.get("TMPDIR", "/tmp"))
        name = "stdout" if kind == "stdout" else target.name
    else:
        folder = real.parent
        name = real.name
    suffix = "".join(target.suffixes[-1:]) if kind != "stdout" else ""
    tmp = folder / f".{name}.tmp-{os.getpid()}-{next(_serial)}{suffix}"
    try:
        yield tmp
        if kind == "stdout":
            _copy_into(tmp, None)
        elif kind == "special":
            _copy_into(tmp, target)
        else:
            _sync(tmp)
            os.replace(tmp, real)
            _sync_dir(real.parent)
    except OSError as err:
        raise _fail(target, err, what) from None
    finally:
        with contextlib.suppress(OSError):
            if tmp.exists():
                tmp.unlink()


def write_bytes(path: str | Path, data: bytes, what: str = "file") -> Path:
    with output(path, what) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)
    return Path(path)


def write_text(path: str | Path, text: str, what: str = "file") -> Path:
    return write_bytes(path, text.encode("utf-8"), what)


def _sync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _sync_dir(folder: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _copy_into(src: Path, target: Path | None) -> None:
    """Copy src's bytes into an existing non-regular target (or stdout), raising on any failure."""
    data = src.read_bytes()
    if target is None:
        sys.stdout.flush()
        out = sys.stdout.buffer
        out.write(data)
        out.flush()
        return
    with open(target, "wb", buffering=0) as f:
        view = memoryview(data)
        while view:
            n = f.write(view)
            if not n:
                raise OSError(28, "short write")
            view = view[n:]


class CorruptFile(UserError):
    """A file that exists but is damaged (truncated, checksum mismatch): rebuild it."""
