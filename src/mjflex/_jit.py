"""Optional compilation of the small physics functions with numba.

``@jit`` compiles a plain-Python function with ``numba.njit`` when numba is installed, cached on
disk in a folder keyed on mjflex's sources and the library versions (:func:`cache_key`); the same
source then serves Python callers and other compiled functions. With ``MJFLEX_NO_JIT=1`` or
without numba it leaves the function as it is, which is the plain-Python reference of every
compiled path. ``@jit(nogil=True)`` releases the GIL while the compiled function runs (the
engine's tick loop, so rollouts run on threads).
"""

from __future__ import annotations

import hashlib
import os
import sys
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import TypeVar

F = TypeVar("F", bound=Callable)

try:  # pragma: no cover - import guard
    import numba

    HAVE_NUMBA = os.environ.get("MJFLEX_NO_JIT", "") in ("", "0")
except ImportError:  # pragma: no cover
    numba = None
    HAVE_NUMBA = False

__all__ = ["jit", "HAVE_NUMBA", "CACHE_DIR", "cache_key", "parallel_call"]


def cache_key() -> str:
    """A hash of everything the compiled code depends on: every source file of mjflex (its size
    and modification time), and the versions of Python, numba, numpy and MuJoCo.

    numba keys a function's disk cache on its own file only, so a change in a function it calls
    from another module would reuse stale machine code (seen: a stepper with a shorter state
    vector reused, writing past the array). A cache folder per key rules that out, and a new
    MuJoCo never meets code cached for another.
    """
    import numpy

    digest = hashlib.sha256()
    try:
        mujoco_version = metadata.version("mujoco")  # without importing it
    except metadata.PackageNotFoundError:
        mujoco_version = "none"
    versions = (getattr(numba, "__version__", "none"), numpy.__version__, mujoco_version)
    digest.update("numba={};numpy={};mujoco={};".format(*versions).encode())
    digest.update(sys.version.encode())
    for path in sorted(Path(__file__).parent.rglob("*.py")):  # stat only: start-up stays fast
        st = path.stat()
        digest.update(f"{path.relative_to(Path(__file__).parent)}:{st.st_size}:"
                      f"{st.st_mtime_ns};".encode())
    return digest.hexdigest()[:16]


def _cache_dir() -> Path | None:
    """``$MJFLEX_CACHE_DIR`` or the user cache (``$XDG_CACHE_HOME`` or ``~/.cache``), then
    ``mjflex/numba-<cache_key()>``; None where it cannot be written (then nothing is cached)."""
    root = os.environ.get("MJFLEX_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"),
        "mjflex")
    path = Path(root) / f"numba-{cache_key()}"
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError:
        return None
    _prune(path)
    return path


def _prune(keep: Path, age_s: float = 7 * 86400.0) -> None:
    """Remove other ``numba-*`` folders beside ``keep`` unused for ``age_s`` (old versions)."""
    import shutil
    import time

    now = time.time()
    for other in keep.parent.glob("numba-*"):
        try:
            if other != keep and now - other.stat().st_mtime > age_s:
                shutil.rmtree(other, ignore_errors=True)
        except OSError:
            pass


CACHE_DIR = _cache_dir() if HAVE_NUMBA else None
if CACHE_DIR is not None:
    numba.config.CACHE_DIR = str(CACHE_DIR)


def jit(fn: F | None = None, *, nogil: bool = False):
    """Compile ``fn`` with numba if available (no-op otherwise); no fastmath, so compiled and
    plain-Python results agree bit for bit."""
    def wrap(f: F) -> F:
        if not HAVE_NUMBA:
            return f
        return numba.njit(cache=CACHE_DIR is not None, error_model="numpy", nogil=nogil)(f)
    return wrap(fn) if fn is not None else wrap


# --- the process's OpenMP thread count, kept across numba's first parallel region ------------
# numba's OpenMP threading layer sets the OpenMP thread count (omp_set_num_threads) when its
# pool first launches. Where another library's libgomp is loaded globally (PyTorch's), that is
# the same setting the library reads: one batched gym step raised torch.get_num_threads() from
# the 1 a training script had set to 2 (measured, torch 2.13, numba's omp layer). The first
# parallel call therefore restores the count it found; numba's own regions keep their threads.
_pool_started = False


def _omp(name: str):
    """The process's global OpenMP function ``name`` (ctypes), None where none is loaded."""
    import ctypes

    try:
        return getattr(ctypes.CDLL(None), name)
    except (AttributeError, OSError):
        return None


def parallel_call(fn: Callable, *args):
    """``fn(*args)`` (a numba ``parallel=True`` function), the process's OpenMP thread count as
    it was before numba's pool first launched (see above); later calls go straight through."""
    global _pool_started
    if _pool_started:
        return fn(*args)
    get = _omp("omp_get_max_threads")
    before = get() if get is not None else None
    try:
        return fn(*args)
    finally:
        _pool_started = True
        if before is not None and get() != before:
            setter = _omp("omp_set_num_threads")
            if setter is not None:
                setter(before)
