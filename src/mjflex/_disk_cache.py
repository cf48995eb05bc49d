"""Results kept on disk between processes: chain fits, observer designs.

A result is a small JSON object kept beside the compiled code, in the folder keyed on mjflex's
sources and the numba/numpy/MuJoCo versions (:data:`mjflex._jit.CACHE_DIR`), so a change of the
code that computes it never reuses an old one. Its key is the computation's inputs, exactly (a
float by its ``repr``, which round-trips), with the platform's :func:`mjflex._platform.fingerprint`
(numpy's SIMD kernels, OpenBLAS's), so a folder shared between machines never serves one
machine's result to another: a result read here is the one this machine would compute, to the
bit. A missing, unreadable or damaged file is computed again; a full or read-only disk keeps
nothing (the result is simply computed every time).
"""

from __future__ import annotations

import hashlib
import json
import os
import threading
from pathlib import Path
from typing import Any

__all__ = ["load", "store"]


def _full_key(key: str) -> str:
    from mjflex._platform import fingerprint

    return f"{key};{fingerprint()}"


def _path(kind: str, key: str) -> Path | None:
    from mjflex._jit import CACHE_DIR

    if CACHE_DIR is None:
        return None
    digest = hashlib.sha256(_full_key(key).encode()).hexdigest()[:16]
    return CACHE_DIR / f"{kind}-{digest}.json"


def load(kind: str, key: str) -> dict[str, Any] | None:
    """The result of kind ``kind`` (a file-name prefix, e.g. ``"hinge-fit"``) stored under
    ``key`` on this platform, or None (none yet, unreadable, or stored under another key)."""
    path = _path(kind, key)
    try:
        stored = json.loads(path.read_text()) if path is not None else None
    except (OSError, ValueError):
        return None
    if not (isinstance(stored, dict) and stored.get("key") == _full_key(key)
            and isinstance(stored.get("value"), dict)):
        return None
    return stored["value"]


def store(kind: str, key: str, value: dict[str, Any]) -> None:
    """Keep ``value`` (JSON-able) under ``key``: written whole to a temporary file, then renamed,
    so a reader never sees half of one."""
    path = _path(kind, key)
    if path is None:
        return
    text = json.dumps({"key": _full_key(key), "value": value})
    tmp = path.with_name(f"{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    except OSError:  # a full or read-only disk: nothing is kept
        tmp.unlink(missing_ok=True)
