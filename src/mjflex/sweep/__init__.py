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

The package's modules: :mod:`mjflex.sweep.points` (the points, their specs and records, the
partial log) and :mod:`mjflex.sweep.engines` (how they run: ``local``, ``process``, ``dask``,
and their signal handling); every name below is importable from :mod:`mjflex.sweep`.
"""

from mjflex.sweep.engines import (
    ENGINES,
    SCHEDULER_TIMEOUT_S,
    Progress,
    SchedulerError,
    default_workers,
    run_many,
)
from mjflex.sweep.points import (
    MAX_POINTS,
    MC_BOUNDS,
    PartialLog,
    PartialLogError,
    check_points,
    failed_record,
    grid,
    grid_size,
    monte_carlo,
    parse_grid,
    parse_ranges,
    point_key,
    run_guarded,
    run_one_record,
    specs_for,
    summarize,
)

__all__ = ["grid", "parse_grid", "parse_ranges", "monte_carlo", "run_many", "run_one_record",
           "specs_for", "default_workers", "Progress", "summarize", "MC_BOUNDS", "ENGINES",
           "failed_record", "MAX_POINTS", "check_points", "grid_size", "point_key",
           "PartialLog", "PartialLogError", "SchedulerError", "SCHEDULER_TIMEOUT_S",
           "run_guarded"]
