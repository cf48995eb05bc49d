"""Many rollouts: a grid of parameter overrides run on a process pool, results in input order.

A point that raises is reported (``failed: true`` and the error) without losing the others.

    from mjflex.sweep import grid, run_many
    specs = [RunSpec(params=Params().replace(**point)) for point in grid({"payload": [0, 600]})]
    records = run_many(specs, workers=2)
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import replace
from typing import Any

from mjflex.params import ParamError, parse_assignments
from mjflex.simulate import RunSpec, record, run

__all__ = ["grid", "parse_grid", "run_many", "run_one_record", "specs_for", "default_workers"]


def parse_grid(items: Sequence[str]) -> dict[str, list[Any]]:
    """``NAME=V1,V2,...`` items (the sweep's ``--set``) to typed value lists (ParamError)."""
    out: dict[str, list[Any]] = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name.strip() or not text.strip():
            raise ParamError(f"--set expects NAME=V1,V2,..., got {item!r}")
        values = [parse_assignments([f"{name.strip()}={v}"])[name.strip()]
                  for v in text.split(",")]
        out[name.strip()] = values
    return out


def grid(axes: dict[str, Sequence[Any]]) -> list[dict[str, Any]]:
    """Cartesian product of the axes, first axis slowest, as a list of override dicts."""
    names = list(axes)
    return [dict(zip(names, combo, strict=True))
            for combo in itertools.product(*(axes[n] for n in names))]


def run_one_record(spec: RunSpec) -> dict[str, Any]:
    """The ``simulate --json`` record of one spec; an exception becomes a failed record."""
    try:
        return record(run(spec))
    except Exception as exc:  # noqa: BLE001 - one bad point must not lose the others
        return {"failed": True, "failure": f"{type(exc).__name__}: {exc}",
                "params": {**spec.params.flat(), "controller": spec.controller,
                           "plant": spec.plant}}


def run_many(specs: Iterable[RunSpec], workers: int = 1,
             fn: Callable[[RunSpec], Any] = run_one_record,
             on_result: Callable[[int, Any], None] | None = None) -> list[Any]:
    """``fn`` over ``specs`` on ``workers`` processes (1: in this process), in input order.

    ``on_result(index, result)`` is called as each result arrives (for progress lines).
    """
    specs = list(specs)
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    results: list[Any] = [None] * len(specs)
    if workers == 1 or len(specs) <= 1:
        for i, spec in enumerate(specs):
            results[i] = fn(spec)
            if on_result:
                on_result(i, results[i])
        return results
    with ProcessPoolExecutor(max_workers=min(workers, len(specs))) as pool:
        futures = {pool.submit(fn, spec): i for i, spec in enumerate(specs)}
        for fut in as_completed(futures):
            i = futures[fut]
            results[i] = fut.result()
            if on_result:
                on_result(i, results[i])
    return results


def default_workers() -> int:
    """Cores available to this process."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def specs_for(base: RunSpec, points: list[dict[str, Any]]) -> list[RunSpec]:
    """One spec per grid point, the point's overrides applied to ``base.params`` (an invalid
    value raises ParamError before anything runs)."""
    return [replace(base, params=base.params.replace(**point)) for point in points]
