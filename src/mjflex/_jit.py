"""Optional compilation of the small physics functions with numba.

``@jit`` compiles a plain-Python function with ``numba.njit(cache=True)`` when numba is
installed (the same source then serves Python callers, other compiled functions and MuJoCo's
actuator callbacks); with ``MJFLEX_NO_JIT=1`` or without numba it leaves the function as it is,
which is the plain-Python reference of every compiled path.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import TypeVar

F = TypeVar("F", bound=Callable)

try:  # pragma: no cover - import guard
    import numba

    HAVE_NUMBA = os.environ.get("MJFLEX_NO_JIT", "") in ("", "0")
except ImportError:  # pragma: no cover
    numba = None
    HAVE_NUMBA = False

__all__ = ["jit", "HAVE_NUMBA"]


def jit(fn: F) -> F:
    """Compile ``fn`` with numba if available (no-op otherwise)."""
    if not HAVE_NUMBA:
        return fn
    return numba.njit(cache=True, error_model="numpy")(fn)
