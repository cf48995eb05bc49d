"""The one way mjflex writes an output: whole files or nothing, ``-`` for stdout, one writer.

- A regular file (or a name that does not exist yet) is written to a temporary name beside it
  (``.NAME.mjflex-tmp-XXXXXXXX.SUFFIX``, same folder, so the rename cannot cross file systems) and
  renamed over it when complete (:func:`os.replace`, atomic): a reader sees the old file or the
  new one, never half of one, and an interrupted or failed write leaves neither a temporary nor a
  0-byte file. An existing file keeps its permission bits; a symlink keeps pointing where it did
  (the file it points to is replaced).
- A path that exists and is not a regular file (a device such as ``/dev/null``, a FIFO) is written
  in place, with no side files.
- ``-`` is stdout (:data:`STDOUT`).
- :func:`check_outputs` refuses, before anything runs, an output that cannot be written and the
  same path for two outputs of one command (two devices excepted: writing ``/dev/null`` twice
  is what it is for).
- :func:`lock_folder` gives an output folder one writer at a time (``fcntl.flock``; the lock
  goes with the process, so a dead writer's lock never blocks).
- A temporary carries its writer's process id (``.NAME.mjflex-tmp-PID-XXXXXXXX.SUFFIX``); a
  writer killed before it could remove it (SIGKILL, a power cut) leaves it behind, and the next
  write into that folder removes the temporaries of writers that are gone, holding the folder's
  lock (:func:`remove_stale_temporaries`; a folder another mjflex holds is left to it).
- Names are checked before anything runs: a file name over ``NAME_MAX`` (255 bytes) or a path
  over ``PATH_MAX`` is refused up front, and a refusal shows a long path cut in the middle.

Errors are :class:`OutputError`, one line, with the exit status the CLI uses: 2 for an output
refused before running, 1 for a write that failed while writing (disk full, a closed pipe).

Pure standard library: the CLI's light paths import it.
"""

from __future__ import annotations

import contextlib
import errno
import math
import os
import re
import secrets
import stat
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from mjflex.errors import OutputError

__all__ = ["STDOUT", "OutputError", "check_outputs", "check_writable", "open_output",
           "output_path", "write_text", "lock_folder", "remove_stale_temporaries",
           "is_temporary", "TEMP_MARK", "check_path_length", "shown_path", "NAME_MAX",
           "PATH_MAX", "write_failure", "jsonable"]

STDOUT = "-"
TEMP_MARK = ".mjflex-tmp-"  # in every temporary name (see remove_stale_temporaries)
LOCK_NAME = ".mjflex.lock"


def _reason(exc: OSError) -> str:
    if exc.errno == errno.ENOSPC:
        return "no space left on device"
    if exc.errno == errno.EPIPE:
        return "the reader closed the pipe"
    return (exc.strerror or str(exc)).lower() if exc.strerror else str(exc)


def shown_path(path: str | os.PathLike) -> str:
    """``path`` as a one-line message names it: its ``repr``, a long one cut in the middle with
    its length (a 5000-character path is not a line anyone reads)."""
    text = os.fspath(path)
    if isinstance(text, bytes):
        text = os.fsdecode(text)
    if len(text) <= 120:
        return repr(text)
    return f"{text[:60]!r}...{text[-40:]!r} ({len(text)} characters)"


def _failed(dest: str, exc: OSError, code: int = 1) -> OutputError:
    where = "stdout" if dest == STDOUT else shown_path(dest)
    return OutputError(f"cannot write {where}: {_reason(exc)}", code)


_OS_ERROR = re.compile(r"\(os error (\d+)\)")


def _os_error(exc: BaseException) -> OSError | None:
    """The OS error a library reported in its own exception (rerun's Rust I/O errors end in
    "(os error 28)"), or None."""
    if isinstance(exc, OSError):
        return exc
    match = _OS_ERROR.search(str(exc))
    if match is None:
        return None
    code = int(match.group(1))
    return OSError(code, os.strerror(code))


def write_failure(dest: str, exc: BaseException) -> OutputError:
    """The one-line :class:`OutputError` (code 1) of a write to ``dest`` that failed with
    ``exc``: an OSError, or a library's own error (rerun's), naming the OS error where it does."""
    os_exc = _os_error(exc)
    if os_exc is not None:
        return _failed(dest, os_exc)
    where = "stdout" if dest == STDOUT else shown_path(dest)
    return OutputError(f"cannot write {where}: the writer failed ({type(exc).__name__}: {exc})",
                       1)


NAME_MAX = 255  # bytes of one file name (Linux, macOS); os.pathconf gives the folder's own
PATH_MAX = 4096  # bytes of a path, its terminating NUL included


def _name_max(folder: Path) -> int:
    try:
        return int(os.pathconf(folder, "PC_NAME_MAX"))
    except (OSError, ValueError):
        return NAME_MAX


def check_path_length(dest: str, label: str = "") -> None:
    """Raise :class:`OutputError` (code 2) if ``dest`` is longer than the system takes: a path
    over :data:`PATH_MAX` bytes or one of its names over ``NAME_MAX`` (the same check for a
    folder, e.g. ``reproduce --out``)."""
    label = f"{label} " if label else ""
    raw = os.fsencode(dest)
    if len(raw) >= PATH_MAX:
        raise OutputError(f"cannot write {label}{shown_path(dest)}: path too long "
                          f"({len(raw)} bytes; at most {PATH_MAX - 1})")
    for part in Path(dest).parts:
        size = len(os.fsencode(part))
        if size > NAME_MAX:
            raise OutputError(f"cannot write {label}{shown_path(dest)}: file name too long "
                              f"({size} bytes in one name; at most {NAME_MAX})")


def _special(path: Path) -> bool:
    """Whether ``path`` exists and is not a regular file (a device, a FIFO, a socket)."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return False
    return not stat.S_ISREG(mode) and not stat.S_ISDIR(mode)


def check_writable(dest: str, option: str = "") -> None:
    """Raise :class:`OutputError` (code 2) unless ``dest`` can be written: ``-``, a writable
    device or FIFO, or a file name in an existing, writable folder (no file is created)."""
    label = f"{option} " if option else ""
    if dest == STDOUT:
        return
    if not dest or not dest.strip():
        raise OutputError(f"{label}needs a file name (or - for stdout), got {dest!r}")
    check_path_length(dest)
    where = shown_path(dest)
    path = Path(dest)
    try:
        if path.is_dir():
            raise OutputError(f"cannot write {where}: is a directory (give a file name)")
        if _special(path):
            if not os.access(path, os.W_OK):
                raise OutputError(f"cannot write {where}: permission denied")
            return
        folder = Path(os.path.realpath(path)).parent
        if not folder.is_dir():
            raise OutputError(f"cannot write {where}: no such directory {shown_path(folder)}")
        if not os.access(folder, os.W_OK | os.X_OK):
            raise OutputError(f"cannot write {where}: permission denied (folder "
                              f"{shown_path(folder)})")
        size = len(os.fsencode(Path(os.path.realpath(path)).name))
        if size > _name_max(folder):
            raise OutputError(f"cannot write {where}: file name too long ({size} bytes; at "
                              f"most {_name_max(folder)})")
    except OSError as exc:  # a name the system refuses to look up (ELOOP, ENAMETOOLONG, ...)
        raise OutputError(f"cannot write {where}: {_reason(exc)}") from None


def _identity(dest: str) -> tuple[Any, ...]:
    """What two output paths must not share: the file they name (after symlinks)."""
    if dest == STDOUT:
        return ("stdout",)
    try:
        st = os.stat(dest)
        return ("inode", st.st_dev, st.st_ino)
    except OSError:
        return ("path", os.path.realpath(dest))


def check_outputs(outputs: dict[str, str | None]) -> None:
    """Check every output of a command (``{option: path or None}``): each writable
    (:func:`check_writable`), no two on one path or both on stdout (:class:`OutputError`,
    code 2). Two devices (``/dev/null``) may be shared."""
    seen: dict[tuple[Any, ...], str] = {}
    for option, dest in outputs.items():
        if dest is None:
            continue
        check_writable(dest, option)
        if dest != STDOUT and _special(Path(dest)) and stat.S_ISCHR(os.stat(dest).st_mode):
            continue
        key = _identity(dest)
        if key in seen:
            where = "stdout (-)" if dest == STDOUT else shown_path(dest)
            raise OutputError(f"{seen[key]} and {option} both write to {where}: give each "
                              "output its own path")
        seen[key] = option


def _temporary(target: Path) -> Path:
    """A fresh temporary name beside ``target``, with this process's id (a later writer tells a
    dead writer's leftovers by it), that keeps the suffix (matplotlib picks the format from it),
    the stem cut so the name stays within the folder's ``NAME_MAX``."""
    middle = f"{TEMP_MARK}{os.getpid()}-{secrets.token_hex(4)}"
    suffix = target.suffix if len(os.fsencode(target.suffix)) <= 32 else ""
    room = _name_max(target.parent) - len(os.fsencode(f".{middle}{suffix}"))
    stem = os.fsencode(target.stem)[:max(0, room)].decode("utf-8", errors="ignore")
    return target.with_name(f".{stem}{middle}{suffix}")


def is_temporary(path: str | Path) -> bool:
    """Whether ``path`` is one of this module's temporary names."""
    name = Path(path).name
    return name.startswith(".") and TEMP_MARK in name


_WRITER = re.compile(re.escape(TEMP_MARK) + r"(\d+)-[0-9a-f]{8}")


def _writer_alive(name: str) -> bool:
    """Whether the process that made the temporary ``name`` still runs (a name without a
    process id, from an older mjflex, counts as dead)."""
    match = _WRITER.search(name)
    if match is None:
        return False
    pid = int(match.group(1))
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # alive, another user's
        return True
    return True


def remove_stale_temporaries(folder: str | Path) -> list[Path]:
    """Delete the temporaries that writers which are gone (killed before they could) left in
    ``folder``; a live writer's, this process's included, are kept. Call it holding the
    folder's :func:`lock_folder` (every writer of this module does, :func:`_clean_folder`);
    returns what was removed."""
    removed = []
    try:
        found = list(Path(folder).glob(f".*{TEMP_MARK}*"))
    except OSError:
        return removed
    for p in found:
        if _writer_alive(p.name):
            continue
        with contextlib.suppress(OSError):
            p.unlink()
            removed.append(p)
    return removed


_HELD: dict[str, int] = {}  # folders whose lock this process holds (lock_folder), and how often


def _clean_folder(folder: Path) -> None:
    """Before a write into ``folder``: remove what killed writers left there, holding the
    folder's lock. A folder another mjflex holds (a ``reproduce`` writing it, another writer
    cleaning) is left to it: the write goes ahead either way."""
    if os.path.realpath(folder) in _HELD:
        remove_stale_temporaries(folder)
        return
    with contextlib.suppress(OutputError):
        with lock_folder(folder):
            remove_stale_temporaries(folder)


def _commit(tmp: Path, target: Path) -> None:
    with contextlib.suppress(OSError):  # keep an existing file's permission bits
        os.chmod(tmp, stat.S_IMODE(os.stat(target).st_mode))
    os.replace(tmp, target)


@contextlib.contextmanager
def output_path(dest: str | Path) -> Iterator[Path]:
    """The path a library should write ``dest`` to (matplotlib, rerun): a temporary beside it,
    renamed over ``dest`` when the block ends without an exception, deleted otherwise; ``dest``
    itself if it is a device or FIFO. ``-`` is refused (ValueError: stream it instead)."""
    dest = str(dest)
    if dest == STDOUT:
        raise ValueError("output_path cannot take '-': write to stdout with open_output")
    path = Path(dest)
    if _special(path):
        try:
            yield path
        except Exception as exc:  # noqa: BLE001 - a library's own error naming an OS error
            os_exc = _os_error(exc)
            if os_exc is None:
                raise
            raise _failed(dest, os_exc) from None
        return
    target, tmp = _staging(path)
    try:
        yield tmp
        if not tmp.exists():  # the library wrote nothing: an empty output is still an output
            tmp.touch()
        _commit(tmp, target)
    except Exception as exc:  # noqa: BLE001 - OSError, or a library's error naming one
        os_exc = _os_error(exc)
        if os_exc is None:
            raise
        raise _failed(dest, os_exc) from None
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()


def _staging(path: Path) -> tuple[Path, Path]:
    """The file ``path`` resolves to (links followed) and a new temporary beside it, the
    folder's stale temporaries of dead writers cleared first."""
    target = Path(os.path.realpath(path))
    _clean_folder(target.parent)
    return target, _temporary(target)


@contextlib.contextmanager
def open_output(dest: str | Path, mode: str = "w", *, encoding: str | None = "utf-8",
                newline: str | None = None) -> Iterator[IO[Any]]:
    """Open ``dest`` for writing: stdout for ``-``, a device or FIFO in place, anything else
    through a temporary renamed over it when the block ends (deleted on any exception).
    ``mode`` is ``"w"`` (text) or ``"wb"``. A failed write raises :class:`OutputError` (code 1);
    a closed stdout raises :class:`BrokenPipeError` (the CLI ends with one line)."""
    dest = str(dest)
    binary = "b" in mode
    if dest == STDOUT:
        stream = sys.stdout.buffer if binary else sys.stdout
        yield stream
        try:
            stream.flush()
        except BrokenPipeError:
            raise
        except OSError as exc:
            raise _failed(dest, exc) from None
        return
    kwargs: dict[str, Any] = {} if binary else {"encoding": encoding, "newline": newline}
    path = Path(dest)
    if _special(path):
        try:
            fh = open(path, mode, **kwargs)  # noqa: SIM115 - closed below
        except OSError as exc:
            raise _failed(dest, exc) from None
        try:
            with fh:
                yield fh
        except OutputError:
            raise
        except OSError as exc:
            raise _failed(dest, exc) from None
        return
    target, tmp = _staging(path)
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    except OSError as exc:
        raise _failed(dest, exc) from None
    try:
        with open(fd, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        _commit(tmp, target)
    except OutputError:
        raise
    except OSError as exc:
        raise _failed(dest, exc) from None
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()


def write_text(dest: str | Path, text: str) -> None:
    """Write ``text`` to ``dest`` as :func:`open_output` does (UTF-8)."""
    with open_output(dest) as fh:
        fh.write(text)


@contextlib.contextmanager
def lock_folder(folder: str | Path, what: str = "--out") -> Iterator[Path]:
    """Hold ``folder``'s writer lock (``.mjflex.lock`` in it, ``fcntl.flock``) for the block;
    a second writer gets :class:`OutputError` (code 2) at once. The lock is released when the
    block ends or the process dies (a stale lock file never blocks); the file is removed on
    release. Without ``fcntl`` (not POSIX) the block runs unlocked."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield Path(folder) / LOCK_NAME
        return
    path = Path(folder) / LOCK_NAME
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        except OSError as exc:
            raise OutputError(f"cannot write to {str(folder)!r}: {_reason(exc)}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = ""
            with contextlib.suppress(OSError, ValueError):
                holder = os.pread(fd, 32, 0).decode().strip()
            os.close(fd)
            raise OutputError(
                f"{what} {shown_path(str(folder))} is being written by another mjflex"
                + (f" (pid {holder})" if holder.isdigit() else "")
                + ": wait for it to finish or choose another folder") from None
        try:  # the file we locked must still be the one at the path (a releaser unlinks it)
            same = os.path.samestat(os.fstat(fd), os.stat(path))
        except OSError:
            same = False
        if same:
            break
        os.close(fd)
    key = os.path.realpath(folder)
    _HELD[key] = _HELD.get(key, 0) + 1
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield path
    finally:
        _HELD[key] -= 1
        if not _HELD[key]:
            del _HELD[key]
        with contextlib.suppress(OSError):
            path.unlink()
        os.close(fd)


def jsonable(obj: Any) -> Any:
    """``obj`` with non-finite floats replaced by None (JSON null): no NaN in an output file.

    Parameters
    ----------
    obj : object
        A float, or dicts, lists and tuples of them (nested); anything else is kept.

    Returns
    -------
    object
        The same structure (tuples become lists) with every NaN and ±inf float None.
    """
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    return obj
