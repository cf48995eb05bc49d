"""What the last bits of a numerical result depend on besides the inputs: the kernels.

A fit or a design computed on one machine may differ from the same computation on another in
the last bits (benchmarks/reference_spread.py measures by how much):
numpy picks its SIMD kernels of ``sin``/``cos``/``exp`` by the CPU, OpenBLAS (numpy's and
SciPy's) picks its linear-algebra kernel by the CPU or ``OPENBLAS_CORETYPE``. A result kept on
disk for later runs (:mod:`mjflex.chain_tuning`'s fits) is keyed on :func:`fingerprint`, so a
cache copied to, or shared with, another machine is never read there as its own.
"""

from __future__ import annotations

import ctypes
import functools
import glob
import importlib.util
import os

__all__ = ["fingerprint", "blas_kernels"]


def _library_dirs() -> list[str]:
    """The folders that hold numpy's and SciPy's bundled OpenBLAS (``*.libs`` beside them),
    found without importing SciPy."""
    out = []
    for package in ("numpy", "scipy"):
        spec = importlib.util.find_spec(package)
        if spec is None or not spec.submodule_search_locations:
            continue
        root = os.path.dirname(list(spec.submodule_search_locations)[0])
        out.append(os.path.join(root, f"{package}.libs"))
    return out


@functools.cache
def blas_kernels() -> tuple[str, ...]:
    """The kernel each bundled OpenBLAS runs here (``openblas_get_corename``, e.g.
    ``Haswell``), one per library found; ``unknown`` where a library cannot say."""
    names = []
    for folder in _library_dirs():
        for path in sorted(glob.glob(os.path.join(folder, "*openblas*"))):
            try:
                lib = ctypes.CDLL(path)
            except OSError:
                names.append("unknown")
                continue
            symbols = [s for s in ("scipy_openblas_get_corename64_",
                                   "scipy_openblas_get_corename", "openblas_get_corename64_",
                                   "openblas_get_corename") if hasattr(lib, s)]
            if not symbols:
                names.append("unknown")
                continue
            fn = getattr(lib, symbols[0])
            fn.restype = ctypes.c_char_p
            names.append((fn() or b"unknown").decode(errors="replace"))
    return tuple(names)


@functools.cache
def fingerprint() -> str:
    """One line naming the kernels that decide a result's last bits here: numpy's SIMD
    features in use, the OpenBLAS kernels, and ``OPENBLAS_CORETYPE`` if set."""
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as features
    except ImportError:  # pragma: no cover - numpy 1.x
        from numpy.core._multiarray_umath import __cpu_features__ as features
    simd = ",".join(sorted(k for k, on in features.items() if on))
    blas = ",".join(blas_kernels())
    return f"simd={simd};blas={blas};coretype={os.environ.get('OPENBLAS_CORETYPE', '')}"
