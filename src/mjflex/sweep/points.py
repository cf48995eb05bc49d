"""The points of a sweep (:mod:`mjflex.sweep`) and their records: a grid or a Monte Carlo
sample of parameter overrides from the sweep's ``--set`` items (each value checked on its range
before the simulation is loaded, at most :data:`MAX_POINTS`), the specs they make, the record of
one point (:func:`run_one_record`; :func:`failed_record` for a point that did not run to its
end), the summary of a sweep, each point's key (:func:`point_key`) and the partial log a sweep
keeps its finished points in (:class:`PartialLog`, read back by ``--resume``). How the points
run: :mod:`mjflex.sweep.engines`.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import stat
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mjflex.errors import ParameterError
from mjflex.params import ParamError, check_value, parse_assignments
from mjflex.params_check import shown
from mjflex.table1 import BETA_RANGE, PAYLOAD_RANGE

if TYPE_CHECKING:  # the simulation (numpy, numba, MuJoCo) loads when a point runs: the CLI
    # refuses a bad --set before paying for it
    from mjflex.simulate import RunResult, RunSpec

__all__ = ["grid", "parse_grid", "parse_ranges", "monte_carlo", "grid_size", "check_points",
           "specs_for", "summarize", "point_key", "run_guarded", "run_one_record", "failed_record",
           "PartialLog", "PartialLogError", "MC_BOUNDS", "MAX_POINTS", "MAX_LINE_BYTES"]

MC_BOUNDS = {"payload": PAYLOAD_RANGE, "beta_e": BETA_RANGE}  # Table 1 ranges
MAX_POINTS = 100_000
"""Most points one sweep runs (its records, a few kB each, are held and written together)."""


def check_points(count: int, what: str) -> None:
    """Refuse (ValueError naming ``what``) more than :data:`MAX_POINTS` points."""
    if count > MAX_POINTS:
        raise ValueError(f"{what} must give at most {MAX_POINTS} points (the cap of one sweep: "
                         f"its records are held in memory and written together), got "
                         f"{shown(count)}; "
                         "split the sweep")


def grid_size(axes: dict[str, Sequence[Any]]) -> int:
    """Points of :func:`grid` (without building them)."""
    return math.prod(len(v) for v in axes.values())


def parse_grid(items: Sequence[str]) -> dict[str, list[Any]]:
    """``NAME=V1,V2,...`` items (the sweep's ``--set``) to typed value lists (ParamError)."""
    out: dict[str, list[Any]] = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name.strip() or not text.strip():
            raise ParamError(f"--set expects NAME=V1,V2,..., got {item!r}")
        values = [parse_assignments([f"{name.strip()}={v}"])[name.strip()]
                  for v in text.split(",")]
        for value in values:  # each on its own range now, before the simulation is loaded
            check_value(name.strip(), value)
        if name.strip() in out:
            raise ParamError(f"--set {name.strip()} given twice; list its values once: "
                             f"{name.strip()}=V1,V2,...")
        out[name.strip()] = values
    return out


def parse_ranges(items: Sequence[str]) -> tuple[dict[str, tuple[float, float]], dict[str, Any]]:
    """Monte Carlo ``--set`` items: ``NAME=LO:HI`` ranges and ``NAME=VALUE`` fixed values."""
    ranges: dict[str, tuple[float, float]] = {}
    fixed: dict[str, Any] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if name in ranges or name in fixed:
            raise ParamError(f"--set {name} given twice")
        if ":" in text:
            lo_text, _, hi_text = text.partition(":")
            lo = parse_assignments([f"{name}={lo_text}"])[name]
            hi = parse_assignments([f"{name}={hi_text}"])[name]
            if not isinstance(lo, float) or not isinstance(hi, float) or not lo <= hi:
                raise ParamError(f"--set {name}=LO:HI needs numbers with LO <= HI, got "
                                 f"{shown(text)}")
            for bound, value in (("LO", lo), ("HI", hi)):  # both ends drawable: each accepted
                try:
                    check_value(name, value)
                except ParamError as exc:
                    item_text = f"{name}={text}" if len(text) <= 60 else shown(item)
                    raise ParamError(f"--set {item_text}: {bound} {value:g} is refused: {exc}",
                                     name=name) from None
            ranges[name] = (lo, hi)
        else:
            value = parse_assignments([item])
            for key, v in value.items():
                check_value(key, v)
            fixed.update(value)
    return ranges, fixed


def monte_carlo(samples: int, seed: int,
                ranges: dict[str, tuple[float, float]] | None = None,
                fixed: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """``samples`` points drawn uniformly within bounds: payload and β_e over their Table 1
    ranges (:data:`MC_BOUNDS`) unless ``ranges`` overrides them or ``fixed`` pins them, plus
    every extra range; ``fixed`` values are set in every point. The same seed gives the same
    points (numpy's PCG64, names in sorted order)."""
    if samples < 1:
        raise ValueError(f"samples must be >= 1, got {samples}")
    fixed = dict(fixed or {})
    bounds = {n: b for n, b in {**MC_BOUNDS, **(ranges or {})}.items() if n not in fixed}
    import numpy as np

    rng = np.random.default_rng(seed)
    names = sorted(bounds)
    draws = {n: rng.uniform(bounds[n][0], bounds[n][1], samples) for n in names}
    return [{**{n: float(draws[n][i]) for n in names}, **fixed} for i in range(samples)]


def summarize(records: list[dict[str, Any]], settling_spec: float) -> dict[str, Any]:
    """Worst case and the fraction of points that settle within ``settling_spec`` seconds."""
    def ts(r: dict[str, Any]) -> float:
        v = r.get("settling_time_s")
        return math.inf if r.get("failed") or v is None else float(v)

    worst = max(range(len(records)), key=lambda i: ts(records[i])) if records else None
    ok = sum(ts(r) <= settling_spec for r in records)
    out: dict[str, Any] = {"points": len(records), "settling_spec_s": settling_spec,
                           "settled_within_spec": ok,
                           "fraction_within_spec": ok / len(records) if records else None,
                           "failed": sum(bool(r.get("failed")) for r in records)}
    if worst is not None:
        w = records[worst]
        out["worst"] = {"index": worst, "settling_time_s": w.get("settling_time_s"),
                        "overshoot_pct": w.get("overshoot_pct"),
                        "failure": w.get("failure"),
                        "payload": w.get("params", {}).get("payload"),
                        "beta_e": w.get("params", {}).get("beta_e")}
    return out


def grid(axes: dict[str, Sequence[Any]]) -> list[dict[str, Any]]:
    """Cartesian product of the axes, first axis slowest, as a list of override dicts."""
    names = list(axes)
    return [dict(zip(names, combo, strict=True))
            for combo in itertools.product(*(axes[n] for n in names))]


def specs_for(base: RunSpec, points: list[dict[str, Any]]) -> list[RunSpec]:
    """One spec per grid point, the point's overrides applied to ``base.params`` (an invalid
    value raises ParamError before anything runs)."""
    return [replace(base, params=base.params.replace(**point)) for point in points]


def point_key(spec: RunSpec) -> str:
    """What a point's result depends on, as canonical JSON: the same key is the same run
    (``sweep --resume`` matches finished points by it)."""
    return json.dumps({
        "params": spec.params.flat(), "controller": spec.controller, "plant": spec.plant,
        "theta0": spec.theta0, "theta_final": spec.theta_final, "duration": spec.duration,
        "poles": [repr(complex(z)) for z in spec.poles], "observer": spec.observer,
        "identify": spec.identify, "compiled": spec.compiled,
        "options": {k: repr(v) for k, v in sorted(spec.options.items())},
        "timeline": repr(spec.timeline), "preset": spec.preset}, sort_keys=True)


def run_guarded(spec: RunSpec) -> RunResult | str:
    """:func:`~mjflex.simulate.run`, or the text of the exception it raised (one bad point of
    a sweep or a reproduction must not lose the others)."""
    from mjflex.simulate import run

    try:
        return run(spec)
    except Exception as exc:  # noqa: BLE001 - reported by the caller
        return f"{type(exc).__name__}: {exc}"


def failed_record(spec: RunSpec, failure: str) -> dict[str, Any]:
    """The record of a point that did not run to its end: ``failed``, the reason, and the
    point's ``params`` (the one place such a record is built)."""
    return {"failed": True, "failure": failure, "settling_time_s": None,
            "params": {**spec.params.flat(), "controller": spec.controller,
                       "plant": spec.plant}}


def run_one_record(spec: RunSpec) -> dict[str, Any]:
    """The ``simulate --json`` record of one spec; an exception becomes a failed record."""
    from mjflex.simulate import record

    res = run_guarded(spec)
    if isinstance(res, str):
        return failed_record(spec, res)
    return record(res)


MAX_LINE_BYTES = 64 * 2**20
"""Longest line of a partial log read back (a record is a few kB; one with a thousand segments
a few hundred kB)."""


class PartialLogError(ParameterError):
    """A sweep's partial log that cannot be read back: not a file, or a line that is not a
    record it wrote (the CLI refuses it, exit 2)."""


def _strerror(exc: OSError) -> str:
    return (exc.strerror or str(exc)).lower()


def _logged(item: Any) -> tuple[str, dict[str, Any]]:
    """``(key, record)`` of one line of a partial log, or ValueError saying what is wrong."""
    if not isinstance(item, dict) or not isinstance(item.get("key"), str) \
            or not isinstance(item.get("record"), dict):
        raise ValueError('not an object {"key": text, "record": object}')
    rec = item["record"]
    if not isinstance(rec.get("params"), dict):
        raise ValueError("its record has no params object")
    settling = rec.get("settling_time_s")
    if settling is not None and (isinstance(settling, bool)
                                 or not isinstance(settling, (int, float))):
        raise ValueError(f"settling_time_s must be a number or null, got {shown(settling)}")
    if not isinstance(rec.get("failure"), (str, type(None))):
        raise ValueError(f"failure must be text or null, got {shown(rec.get('failure'))}")
    if not isinstance(rec.get("failed", False), bool):
        raise ValueError(f"failed must be true or false, got {shown(rec.get('failed'))}")
    return item["key"], rec


class PartialLog:
    """A sweep's finished points as they arrive: JSON Lines ``{"key", "record"}`` in
    ``<json>.partial.jsonl`` beside the final JSON, flushed line by line and held under an
    exclusive ``flock`` (one sweep writes it at a time). It is removed once the final JSON is
    written; an interrupted sweep keeps it, and ``--resume`` reads it back."""

    SUFFIX = ".partial.jsonl"

    def __init__(self, json_path: str | os.PathLike) -> None:
        self.path = Path(str(json_path) + self.SUFFIX)
        self._fh: Any = None

    def load(self) -> dict[str, dict[str, Any]]:
        """The finished records by :func:`point_key`; a torn last line (a killed writer: no
        newline at its end) and points lost with a dask worker are left out (they run again).
        Anything else that is not a record this log wrote (a directory or a device at its name,
        bytes that are not UTF-8 JSON, a line of another shape, a line over
        :data:`MAX_LINE_BYTES`) raises :class:`PartialLogError` naming the file and the line."""
        done: dict[str, dict[str, Any]] = {}
        where = shown(str(self.path))
        try:
            st = os.stat(self.path)
        except FileNotFoundError:
            return done
        except OSError as exc:
            raise PartialLogError(f"cannot read {where}: {_strerror(exc)}") from None
        if not stat.S_ISREG(st.st_mode):
            raise PartialLogError(f"{where} is not a file (a sweep keeps its finished points in a "
                                  "regular file at that name): remove it or give another --json")
        try:
            with open(self.path, "rb") as fh:
                for number in itertools.count(1):
                    raw = fh.readline(MAX_LINE_BYTES + 1)
                    if not raw:
                        break
                    torn = not raw.endswith(b"\n")
                    try:
                        if len(raw) > MAX_LINE_BYTES:
                            raise ValueError(f"longer than {MAX_LINE_BYTES // 2**20} MiB")
                        key, rec = _logged(json.loads(raw.decode("utf-8")))
                    except ValueError as exc:
                        if torn and len(raw) <= MAX_LINE_BYTES:
                            break  # the last line, cut short by a killed writer
                        raise PartialLogError(
                            f"{where} line {number} is not a finished sweep point ({exc}): not "
                            "written by mjflex sweep, or damaged; delete the file to start "
                            "over") from None
                    if str(rec.get("failure") or "").startswith("lost:"):
                        continue
                    done[key] = rec
        except OSError as exc:
            raise PartialLogError(f"cannot read {where}: {_strerror(exc)}") from None
        return done

    def open(self, keep: dict[str, dict[str, Any]]) -> None:
        """Start the log with the ``keep`` records (a resumed sweep's), locked."""
        import fcntl

        from mjflex.outputs import OutputError

        try:
            self._fh = open(self.path, "a+", encoding="utf-8")  # noqa: SIM115 - see close()
        except OSError as exc:
            raise OutputError(f"cannot write {shown(str(self.path))}: {_strerror(exc)}") from None
        try:
            fcntl.flock(self._fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._fh.close()
            self._fh = None
            raise OutputError(f"{str(self.path)!r} is being written by another sweep: wait for "
                              "it or give another --json") from None
        self._fh.truncate(0)
        for key, rec in keep.items():
            self._fh.write(self._line(key, rec))
        self._fh.flush()

    @staticmethod
    def _line(key: str, rec: dict[str, Any]) -> str:
        from mjflex.outputs import jsonable

        return json.dumps({"key": key, "record": jsonable(rec)}, allow_nan=False) + "\n"

    def add(self, key: str, rec: dict[str, Any]) -> None:
        self._fh.write(self._line(key, rec))
        self._fh.flush()

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def remove(self) -> None:
        self.close()
        self.path.unlink(missing_ok=True)
