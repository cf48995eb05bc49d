"""Compare generated text files number by number (the tests marked ``reference``).

A generated MJCF holds numbers computed with numpy's and OpenBLAS's kernels, whose last bits
differ between CPUs (benchmarks/reference_spread.py measures by how much); the file's text
is compared exactly outside its numbers, and each number within a relative tolerance.
"""

from __future__ import annotations

import re

_NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


def split_numbers(text: str) -> tuple[list[str], list[float]]:
    """``text`` as its skeleton (the pieces between numbers) and its numbers."""
    numbers = [float(m.group()) for m in _NUMBER.finditer(text)]
    return _NUMBER.split(text), numbers


def number_differences(got: str, want: str) -> tuple[float, int, str]:
    """(largest relative difference between the numbers of ``got`` and ``want``, how many
    differ at all, the first skeleton difference or "") — the relative difference of a number
    is |a − b| / max(|a|, |b|), 0 where both are 0."""
    skel_a, num_a = split_numbers(got)
    skel_b, num_b = split_numbers(want)
    if skel_a != skel_b or len(num_a) != len(num_b):
        for i, (a, b) in enumerate(zip(skel_a, skel_b, strict=False)):
            if a != b:
                return float("inf"), -1, f"text differs at piece {i}: {a!r} vs {b!r}"
        return float("inf"), -1, f"{len(num_a)} numbers against {len(num_b)}"
    worst, differ = 0.0, 0
    for a, b in zip(num_a, num_b, strict=True):
        if a != b:
            differ += 1
            worst = max(worst, abs(a - b) / max(abs(a), abs(b)))
    return worst, differ, ""


def assert_numbers_close(got: str, want: str, rtol: float, what: str) -> None:
    """Raise AssertionError unless ``got`` equals ``want`` outside its numbers and every number
    within ``rtol`` (relative)."""
    worst, differ, text = number_differences(got, want)
    assert not text, f"{what}: {text}"
    assert worst <= rtol, (f"{what}: {differ} numbers differ, the largest by {worst:.3g} "
                           f"relative (allowed {rtol:g})")
