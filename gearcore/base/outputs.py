"""Output files: checked before a run starts, written atomically, never over an input.

Every command follows the same rules:

* an output path is checked before any work: its folder must exist and be writable, it
  must not be an existing folder (for a file) or an existing file (for a folder), must not
  be one of the command's inputs, and must carry an allowed suffix where there is a choice
  (plots: .png, .svg, .pdf);
* an existing output file is replaced (documented in docs/usage.md); the replacement is
  atomic: the data go to a temporary file of a unique name in the same folder, which is
  renamed over the target only once complete, so a reader never sees a half-written file, an
  interrupted or failed write (a full disk) leaves the previous file as it was and no
  temporary file behind, and concurrent commands never share a temporary file;
* only a regular file is replaced: an output path that is a symbolic link, a FIFO, a device,
  a socket is refused (a rename would put a file in place of the node, and writing through a
  link would change what it points to), before the run and again just before the rename;
* a problem is one :class:`~gearcore.base.errors.ParameterError` line naming the option, the path
  and what is allowed.
"""

from __future__ import annotations

import contextlib
import os
import signal
import stat
import tempfile
from pathlib import Path

from .errors import ParameterError

PLOT_SUFFIXES = (".png", ".svg", ".pdf")


def _same(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def check_file(path, key: str = "--out", inputs=(), suffixes=None) -> Path:
    """Check an output file path before the run; returns it as a Path."""
    out = Path(path)
    if str(path).strip() == "" or out.name in ("", ".", ".."):
        raise ParameterError(key, str(path), "must name a file, not a folder")
    if out.is_dir():
        raise ParameterError(key, str(out), "is a folder; give a file name")
    if suffixes and out.suffix.lower() not in suffixes:
        raise ParameterError(key, str(out), f"must end in {', '.join(suffixes)}")
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise ParameterError(key, str(out), "its folder does not exist")
    check_replaceable(out, key)
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ParameterError(key, str(out), "its folder is not writable")
    if out.exists() and not os.access(out, os.W_OK):
        raise ParameterError(key, str(out), "exists and is read-only")
    for item in inputs:
        if item is not None and (_same(out, Path(item)) or out.resolve() == Path(item).resolve()):
            raise ParameterError(key, str(out), f"is the input {item}; choose another output")
    return out


def check_folder(path, key: str = "--out", inputs=()) -> Path:
    """Check an output folder path before the run (it is created when missing)."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise ParameterError(key, str(out), "exists as a file; give a folder")
    parent = out.parent if str(out.parent) else Path(".")
    if not out.exists() and not parent.is_dir():
        raise ParameterError(key, str(out), "its parent folder does not exist")
    target = out if out.exists() else parent
    if not os.access(target, os.W_OK | os.X_OK):
        raise ParameterError(key, str(out), "is not writable")
    for item in inputs:
        if item is not None and out.resolve() == Path(item).resolve():
            raise ParameterError(key, str(out), f"is the input {item}; choose another output")
    return out


def check_replaceable(out: Path, key: str = "--out") -> None:
    """Refuse an output path that exists as anything but a regular file (see the module)."""
    try:
        st = os.lstat(out)
    except FileNotFoundError:
        return
    except OSError as exc:
        raise ParameterError(key, str(out), f"cannot be inspected ({exc.strerror})") from None
    if stat.S_ISLNK(st.st_mode):
        raise ParameterError(key, str(out), "is a symbolic link; give the path of a regular file "
                                            "(outputs are never written through a link)")
    if not stat.S_ISREG(st.st_mode):
        what = ("a FIFO" if stat.S_ISFIFO(st.st_mode) else "a device" if stat.S_ISCHR(st.st_mode)
                or stat.S_ISBLK(st.st_mode) else "a socket" if stat.S_ISSOCK(st.st_mode) else "not a file")
        raise ParameterError(key, str(out), f"is {what}, not a regular file; outputs only replace "
                                            "regular files (write to a file, then copy it there)")


@contextlib.contextmanager
def deferred_signals():
    """Hold SIGINT and SIGTERM back while a result is being put in place, so an interrupt
    cannot leave half a file; they are delivered when the block ends."""
    from . import interrupt

    sigs = {signal.SIGINT, signal.SIGTERM}
    try:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    except (AttributeError, ValueError, OSError):  # not the main thread, or no sigmask
        with interrupt.deferred():
            yield
        return
    try:
        # a signal that arrived just before the mask runs its Python handler inside the block:
        # interrupt.deferred holds its KeyboardInterrupt back to the block's end as well
        with interrupt.deferred():
            yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path``; on success it is renamed over ``path``."""
    target = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent or ".")
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        place(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()


def place(tmp: Path, target: Path) -> None:
    """Rename the complete temporary file ``tmp`` over ``target``: mode 0644 less the umask
    (every output alike; mkstemp makes 0600), never over anything but a regular file."""
    os.chmod(tmp, 0o644 & ~_umask())
    check_replaceable(target)  # it may have changed since the run began
    os.replace(tmp, target)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text(path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (UTF-8)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
