"""How the points of a sweep (:mod:`mjflex.sweep`) run, results in input order:
:func:`run_many` on threads in this process (the compiled engine's batches), a local process
pool or a Dask cluster (a new local one, or an existing scheduler: :func:`_connect`), and the
signal handling each needs: pool processes leave Ctrl-C and SIGTERM to this process
(:func:`_worker_setup`), a local cluster is started with them held back (:func:`_signals_held`),
and an interrupted run ends its workers and drops the queued points. Also the cores a sweep may
use (:func:`default_workers`) and its progress bar (:class:`Progress`).
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import TYPE_CHECKING, Any

from mjflex import _interrupt
from mjflex.errors import ParameterError
from mjflex.sweep.points import failed_record, run_guarded, run_one_record

if TYPE_CHECKING:  # the simulation (numpy, numba, MuJoCo) loads when a point runs: the CLI
    # refuses a bad --set before paying for it
    from mjflex.simulate import RunSpec

__all__ = ["run_many", "ENGINES", "default_workers", "Progress", "SchedulerError",
           "SCHEDULER_TIMEOUT_S", "BATCH"]

ENGINES = ("local", "process", "dask")
SCHEDULER_TIMEOUT_S = 5.0  # an existing dask scheduler must answer within it


class SchedulerError(ParameterError):
    """The dask scheduler given cannot be used (malformed address, unreachable, not one)."""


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


def default_workers() -> int:
    """Cores available to this process."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)
