"""Many rollouts: a grid or Monte Carlo sample of parameter overrides, run on threads in this
process, a local process pool or a Dask cluster, results in input order.

The default engine (``local``) runs the points on threads in this process: the compiled tick loop
(:mod:`mjflex.plants.tick_loop`) releases the GIL and no plant shares state with another, so one
process uses every core without paying each worker's imports (points whose controller has no
compiled law run in lockstep batches instead, their physics on all cores). Without the compiled
engine it falls back to a process pool (``process``, also the choice for points that spend most of
their time in Python). A Dask worker runs its points on its threads the same way.

A point that raises is reported (``failed: true`` and the error) without losing the others; on
Dask a point whose worker dies is retried once on another worker, then reported as failed.

    from mjflex.sweep import grid, run_many
    specs = [RunSpec(params=Params().replace(**point)) for point in grid({"payload": [0, 600]})]
    records = run_many(specs, workers=2)
"""

from __future__ import annotations

import contextlib
import itertools
import json
import logging
import math
import os
import signal
import stat
import sys
import threading
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mjflex import _interrupt
from mjflex.errors import ParameterError
from mjflex.params import ParamError, check_value, parse_assignments, shown
from mjflex.table1 import BETA_RANGE, PAYLOAD_RANGE

if TYPE_CHECKING:  # the simulation (numpy, numba, MuJoCo) loads when a point runs: the CLI
    # refuses a bad --set before paying for it
    from mjflex.simulate import RunResult, RunSpec

__all__ = ["grid", "parse_grid", "parse_ranges", "monte_carlo", "run_many", "run_one_record",
           "specs_for", "default_workers", "Progress", "summarize", "MC_BOUNDS", "ENGINES",
           "failed_record", "MAX_POINTS", "check_points", "grid_size", "point_key",
           "PartialLog", "PartialLogError", "SchedulerError", "SCHEDULER_TIMEOUT_S"]

ENGINES = ("local", "process", "dask")
MC_BOUNDS = {"payload": PAYLOAD_RANGE, "beta_e": BETA_RANGE}  # Table 1 ranges
MAX_POINTS = 100_000
"""Most points one sweep runs (its records, a few kB each, are held and written together)."""
SCHEDULER_TIMEOUT_S = 5.0  # an existing dask scheduler must answer within it


class SchedulerError(ParameterError):
    """The dask scheduler given cannot be used (malformed address, unreachable, not one)."""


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


def run_many(specs: Iterable[RunSpec], workers: int = 1,
             fn: Callable[[RunSpec], Any] = run_one_record,
             on_result: Callable[[int, Any], None] | None = None, *, engine: str = "local",
             scheduler: str | None = None) -> list[Any]:
    """``fn`` over ``specs``, results in input order.

    ``engine="local"``: in this process where the compiled engine runs: the points in
    batches (:func:`~mjflex.simulate.run_batch`: on ``workers`` threads, or in lockstep with
    their physics on ``workers`` cores), or a custom ``fn`` on ``workers`` threads; else
    ``workers`` processes. 1 worker runs
    the points one after another in this thread. ``"process"``: ``workers`` processes.
    ``"dask"``: a ``dask.distributed`` cluster, a new ``LocalCluster`` of ``workers``
    single-threaded processes on 127.0.0.1, or the existing scheduler at ``scheduler`` (a
    worker started with several threads runs as many points at once: the tick loop releases
    the GIL). ``on_result(index, result)`` is called as each result arrives (progress).
    """
    specs = list(specs)
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if engine == "dask":
        return _run_dask(specs, workers, fn, on_result, scheduler)
    results: list[Any] = [None] * len(specs)
    if workers == 1 or len(specs) <= 1:
        for i, spec in enumerate(specs):
            results[i] = fn(spec)
            if on_result:
                on_result(i, results[i])
        return results
    from mjflex.plants.engine import available

    in_process = engine == "local" and available()
    if in_process and fn in (run_one_record, run_guarded):
        return _run_batches(specs, workers, fn, on_result)
    if in_process:
        pool: Any = ThreadPoolExecutor(max_workers=min(workers, len(specs)))
    else:  # Ctrl-C at a terminal reaches the workers too: they leave it to this process
        pool = ProcessPoolExecutor(max_workers=min(workers, len(specs)),
                                   initializer=_worker_setup)
    try:
        futures = {pool.submit(fn, spec) if in_process else pool.submit(_captured, fn, spec): i
                   for i, spec in enumerate(specs)}
        for fut in as_completed(futures):
            i = futures[fut]
            results[i] = fut.result()
            if on_result:
                on_result(i, results[i])
    except BaseException as exc:  # Ctrl-C, SIGTERM or a failing callback: drop the queued
        # points, stop now; the workers ignore SIGINT and SIGTERM (the parent's to handle)
        procs = list((getattr(pool, "_processes", None) or {}).values())  # gone after shutdown
        for proc in procs:
            proc.kill()
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:  # reaped, not left as zombies or orphans
            proc.join(timeout=5.0)
        if isinstance(exc, BrokenProcessPool) and _interrupt.requested():
            # a signal to the whole process group reached a worker that had not yet ignored
            # it: the pool broke because of the interrupt, and the interrupt is what to report
            _interrupt.check()
        raise
    pool.shutdown()
    return results


def _worker_setup() -> None:
    """A pool process: Ctrl-C and SIGTERM are the parent's to handle (it ends the workers with
    SIGKILL once it has kept what finished); MuJoCo's warnings go to the sink of
    :func:`mjflex.plants.mujoco_plant.mujoco_warnings`, not to stderr and MUJOCO_LOG.TXT."""
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, signal.SIG_IGN)
    from mjflex.plants.mjmodel import capture_mujoco_warnings

    capture_mujoco_warnings()


def _captured(fn: Callable[[RunSpec], Any], spec: RunSpec) -> Any:
    """``fn(spec)`` in a pool process (one point at a time), its Python and MuJoCo warnings
    captured: a record gets them as ``warnings`` (when there are any), none reaches stderr."""
    import warnings

    from mjflex.plants.mujoco_plant import mujoco_warnings

    before = len(mujoco_warnings())
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = fn(spec)
    texts = [f"{w.category.__name__}: {w.message}" for w in caught
             if not w.category.__module__.startswith("numba")]
    texts += [f"MuJoCo: {t.strip()}" for t in mujoco_warnings()[before:]]
    if texts and isinstance(out, dict):
        out = {**out, "warnings": list(dict.fromkeys(texts))}
    return out


BATCH = 32  # points stepped in lockstep at most: memory and progress stay bounded


def _run_batches(specs: list[RunSpec], workers: int, fn: Callable[[RunSpec], Any],
                 on_result: Callable[[int, Any], None] | None) -> list[Any]:
    import numba

    from mjflex.simulate import MEMORY_BUDGET_BYTES, record, run_batch, trajectory_bytes

    results: list[Any] = [None] * len(specs)
    size = min(BATCH, max(workers, math.ceil(len(specs) / max(1, math.ceil(len(specs) / BATCH)))))
    # the points of a batch hold their trajectories at once: keep them within the budget
    largest = max(trajectory_bytes(s.params, s.duration) for s in specs)
    size = max(1, min(size, MEMORY_BUDGET_BYTES // max(1, largest)))
    previous = numba.get_num_threads()
    numba.set_num_threads(min(workers, numba.config.NUMBA_NUM_THREADS))
    try:
        for start in range(0, len(specs), size):
            def done(j: int, res: Any, start: int = start) -> None:
                i = start + j  # a point's result is kept (and reported) as soon as it is in
                if fn is run_one_record:
                    res = failed_record(specs[i], res) if isinstance(res, str) else record(res)
                results[i] = res
                if on_result:
                    on_result(i, res)

            run_batch(specs[start:start + size], done)
    finally:
        numba.set_num_threads(previous)
    return results


def _lost(spec: RunSpec, exc: BaseException) -> dict[str, Any]:
    return failed_record(spec, f"lost: {type(exc).__name__}: {exc}")


def _run_dask(specs: list[RunSpec], workers: int, fn: Callable[[RunSpec], Any],
              on_result: Callable[[int, Any], None] | None, scheduler: str | None) -> list[Any]:
    try:
        import dask
        from distributed import Client, LocalCluster
        from distributed import as_completed as dask_completed
    except ImportError:
        raise RuntimeError("the dask engine needs dask.distributed: "
                           "pip install 'mjflex[dask]'") from None
    results: list[Any] = [None] * len(specs)
    cluster = client = None
    # A dying worker's task is rescheduled once on another worker, then reported.
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        try:
            if scheduler:
                client = _connect(Client, scheduler)
            else:
                # one process per worker, so a dying worker takes only its own point with it;
                # the workers leave Ctrl-C and SIGTERM to this process (_signals_held), and
                # distributed's log lines (a worker closed mid-task...) stay off the terminal
                with _signals_held():
                    cluster = LocalCluster(n_workers=min(workers, max(1, len(specs))),
                                           threads_per_worker=1, processes=True,
                                           host="127.0.0.1", dashboard_address=None,
                                           silence_logs=logging.CRITICAL)
                    client = Client(cluster)
            futures = [client.submit(fn, spec, pure=False) for spec in specs]
            index = {f.key: i for i, f in enumerate(futures)}
            for fut in dask_completed(futures):
                i = index[fut.key]
                try:
                    results[i] = fut.result()
                except Exception as exc:  # noqa: BLE001 - KilledWorker and the like
                    results[i] = _lost(specs[i], exc)
                if on_result:
                    on_result(i, results[i])
        finally:
            with _signals_held():  # a second Ctrl-C does not cut the workers' shutdown short
                if client is not None:
                    client.close()
                if cluster is not None:
                    cluster.close()
    return results


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM held back (blocked) in this thread for the block, and so in every
    thread and process started from it: the local cluster's threads, and the worker processes
    they spawn, keep them blocked for good (Ctrl-C at a terminal reaches the whole process
    group: the parent handles it, ends the cluster, and no worker prints a traceback). A signal
    that arrives meanwhile is delivered when the block ends, not lost. Outside the main thread
    (where no handler runs) the block runs as it is."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    # multiprocessing starts its resource tracker with the first spawned process, and unblocks
    # SIGINT and SIGTERM in the thread that started it afterwards (3.11's resource_tracker):
    # started now, it leaves the mask alone
    from multiprocessing import resource_tracker

    resource_tracker.ensure_running()
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _interrupt.HANDLED)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _connect(client_type: Any, address: str) -> Any:
    """A ``distributed.Client`` on the scheduler at ``address``, or :class:`SchedulerError`
    (one line) within :data:`SCHEDULER_TIMEOUT_S`."""
    try:
        return client_type(address, timeout=f"{SCHEDULER_TIMEOUT_S:g}s")
    except ValueError as exc:
        raise SchedulerError(f"--scheduler {address!r} is not a scheduler address ({exc}); "
                             "e.g. tcp://10.0.0.5:8786") from None
    except (OSError, TimeoutError) as exc:
        raise SchedulerError(f"--scheduler {address!r}: no dask scheduler answered within "
                             f"{SCHEDULER_TIMEOUT_S:g} s ({exc})") from None
    except Exception as exc:  # noqa: BLE001 - something answered, but not a scheduler
        raise SchedulerError(f"--scheduler {address!r}: not a dask scheduler "
                             f"({type(exc).__name__}: {exc})") from None


class Progress:
    """Progress of a sweep on stderr (a :mod:`tqdm` bar rewritten in place, on a terminal only:
    piped or redirected, nothing), as an ``on_result(index, result)`` callback; failed points
    are counted beside it."""

    def __init__(self, total: int, stream: Any = None, *, initial: int = 0,
                 disable: bool = False) -> None:
        from tqdm import tqdm

        self.total, self.done, self.failed = total, initial, 0
        stream = stream if stream is not None else sys.stderr
        try:  # a bar only on a terminal: piped elsewhere it would be control characters
            tty = stream.isatty()
        except (AttributeError, ValueError):
            tty = False
        self.bar = tqdm(total=total, initial=initial, file=stream, unit="point",
                        disable=disable or not tty, dynamic_ncols=True, mininterval=0.5,
                        leave=True)

    def __call__(self, index: int, result: Any) -> None:
        self.done += 1
        if isinstance(result, dict) and result.get("failed"):
            self.failed += 1
            self.bar.set_postfix_str(f"{self.failed} failed", refresh=False)
        self.bar.update(1)

    def close(self) -> None:
        self.bar.close()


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
        from mjflex.simulate import jsonable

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
