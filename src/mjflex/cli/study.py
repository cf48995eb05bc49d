"""The studies of many runs: ``mjflex sweep`` (a grid or a Monte Carlo sample, batched here, on
processes or on Dask), ``mjflex robustness`` (the stress suite) and ``mjflex reproduce`` (the
paper's scenarios and the robustness grid, with scenario files)."""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

from mjflex import outputs
from mjflex.cli.common import (
    Interrupted,
    UsageError,
    belief_from_args,
    check_design,
    check_outputs,
    check_run_size,
    load_scenario,
    preset_name,
    scenario_params,
    spec_from_args,
    write_json,
)
from mjflex.cli.parser import (
    MAX_SEED,
    Command,
    add_json,
    add_preset,
    add_run_options,
    finite_float,
    int_option,
    positive_int,
    worker_count,
)
from mjflex.params import ParamError
from mjflex.registry import CONTROLLERS, default_controller

__all__ = ["COMMANDS"]

# --- sweep ---------------------------------------------------------------------------------

def _build_sweep(p: argparse.ArgumentParser) -> None:
    add_run_options(p)
    add_preset(p)
    p.add_argument("--set", dest="overrides", metavar="NAME=V1,V2,...", action="append",
                   default=[], help="a grid axis (repeatable; the first varies slowest), "
                                    "e.g. payload=0,200,400,600 beta_e=1e9,2e9; with --samples: "
                                    "NAME=LO:HI ranges or NAME=VALUE fixed values")
    p.add_argument("--samples", type=positive_int, default=None, metavar="N",
                   help="Monte Carlo: N points with payload and beta_e (and any --set range) "
                        "drawn uniformly within bounds (payload 0-600 kg, beta_e 1e9-2e9 Pa)")
    p.add_argument("--seed", type=int_option(0, MAX_SEED), default=0, metavar="S",
                   help="Monte Carlo seed")
    p.add_argument("--spec-settling", type=finite_float, default=2.5, metavar="S",
                   help="settling-time spec of the summary, seconds (default 2.5)")
    p.add_argument("--workers", type=worker_count, default=None, metavar="N",
                   help="cores: for the batched physics (--engine local) or processes "
                        "(--engine process) "
                        "(default: the cores available)")
    p.add_argument("--engine", choices=("local", "process", "dask"), default="local",
                   help="local: threads in this process (default; processes where the "
                        "compiled engine cannot run), process: a process pool, dask: "
                        "dask.distributed (mjflex[dask])")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="with --engine dask: an existing scheduler, e.g. tcp://10.0.0.5:8786 "
                        "(default: start a LocalCluster on 127.0.0.1)")
    add_json(p, "the list of simulate records, in input order (while running, each finished "
                 "point goes to PATH.partial.jsonl)")
    p.add_argument("--resume", action="store_true",
                   help="skip the points an interrupted sweep with the same --json finished "
                        "(matched by their parameters, kept in PATH.partial.jsonl)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _num(value: Any, digits: int = 3) -> str:
    """A number as a person writes it: 3 significant digits, ``1.5e9`` not ``1.5e+09``."""
    if value is None:
        return "-"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return str(value)
    text = f"{value:.{digits}g}"
    mantissa, e, exponent = text.partition("e")
    return f"{mantissa}e{int(exponent)}" if e else text


def _sweep_points(args: argparse.Namespace) -> list[dict[str, Any]]:
    from mjflex.sweep.points import (
        check_points,
        grid,
        grid_size,
        monte_carlo,
        parse_grid,
        parse_ranges,
    )

    try:
        if args.samples is not None:
            check_points(args.samples, "--samples")
            ranges, fixed = parse_ranges(args.overrides)
            return monte_carlo(args.samples, args.seed, ranges, fixed)
        axes = parse_grid(args.overrides)
        check_points(grid_size(axes), "the --set grid")
    except ParamError:
        raise
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    return grid(axes) if axes else [{}]


def _cmd_sweep(args: argparse.Namespace) -> int:
    from mjflex.sweep.engines import Progress, SchedulerError, default_workers, run_many
    from mjflex.sweep.points import PartialLog, PartialLogError, point_key, specs_for, summarize

    to_stdout = check_outputs(json=args.json)
    if args.resume and (args.json is None or to_stdout):
        raise UsageError("--resume needs --json PATH: the finished points are kept beside it")
    if args.scheduler and args.engine != "dask":
        raise UsageError("--scheduler needs --engine dask")
    if not (args.spec_settling > 0):
        raise UsageError(f"--spec-settling must be > 0 s, got {args.spec_settling:g}")
    points = _sweep_points(args)
    scenario = load_scenario(args)
    base = spec_from_args(args, scenario_params(args, scenario), scenario)
    specs = specs_for(base, points)
    for i, spec in enumerate(specs):
        try:
            spec.validate()
        except ValueError as exc:
            raise UsageError(str(exc)) from None
        check_design(spec, f"point {i}: ")
        check_run_size(spec.params, spec.duration, "--duration")
    if args.engine == "dask":
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise UsageError("--engine dask needs dask.distributed: "
                             "pip install 'mjflex[dask]'") from None
    keys = [point_key(spec) for spec in specs]
    log = PartialLog(args.json) if args.json is not None and not to_stdout else None
    if log is not None:
        outputs.check_writable(str(log.path), "--json")  # its name is longer than the JSON's
        try:
            if not args.resume and log.path.exists() and log.load():
                raise UsageError(f"{outputs.shown_path(log.path)} holds the finished points of an "
                                 "interrupted sweep: add --resume to keep them, or delete it to "
                                 "start over")
            done = log.load() if args.resume else {}
        except PartialLogError as exc:  # a directory at its name, random bytes, other shapes
            raise UsageError(f"--json {outputs.shown_path(args.json)}: {exc}") from None
    else:
        done = {}
    records: list[Any] = [done.get(k) for k in keys]
    todo = [i for i, rec in enumerate(records) if rec is None]
    if log is not None:
        log.open({k: done[k] for k in dict.fromkeys(keys) if k in done})
    if args.resume and not args.quiet:
        print(f"mjflex: resuming: {len(specs) - len(todo)} of {len(specs)} points already done "
              f"({log.path})", file=sys.stderr)
    progress = Progress(len(specs), initial=len(specs) - len(todo), disable=args.quiet)

    def on_result(j: int, rec: Any) -> None:
        i = todo[j]
        records[i] = rec
        if log is not None:
            log.add(keys[i], rec)
        progress(i, rec)

    start = time.perf_counter()
    try:
        run_many([specs[i] for i in todo], workers=args.workers or default_workers(),
                 on_result=on_result, engine=args.engine, scheduler=args.scheduler)
    except SchedulerError as exc:
        raise UsageError(str(exc)) from None
    except KeyboardInterrupt:
        progress.close()
        finished = sum(rec is not None for rec in records)
        if log is None:
            raise Interrupted(f"{finished} of {len(specs)} points had finished; none kept "
                              "(give --json PATH to keep them)") from None
        if finished == 0:  # nothing to keep: no empty file left behind
            log.remove()
            raise Interrupted(f"0 of {len(specs)} points had finished; nothing kept") from None
        log.close()
        raise Interrupted(f"{finished} of {len(specs)} points done, kept in {log.path} (the "
                          "same command with --resume runs the rest)") from None
    finally:
        progress.close()
        if log is not None:
            log.close()
    wall = time.perf_counter() - start
    write_json(args.json, records)
    if log is not None:
        log.remove()
    summary = summarize(records, args.spec_settling)
    if not args.quiet and not to_stdout:
        w = summary.get("worst", {})
        ran = len(todo)
        rate = f"{ran / wall:.2f} points/s" if wall > 0 and ran else "nothing to run"
        ts = w.get("settling_time_s")
        print(f"{summary['points']} points in {wall:.1f} s ({rate}, {args.engine}), "
              f"{summary['failed']} failed; {summary['settled_within_spec']} "
              f"({100 * summary['fraction_within_spec']:.0f} %) settle within "
              f"{args.spec_settling:g} s; worst: point {w.get('index')} (payload "
              f"{_num(w.get('payload'))} kg, beta_e {_num(w.get('beta_e'))} Pa): "
              + ("never settles" if ts is None else f"ts {_num(ts)} s")
              + (f", {w['failure']}" if w.get("failure") else ""))
    return 0


# --- robustness ----------------------------------------------------------------------------

MAX_CASES = 1000
"""Most ``robustness --cases`` (per class): 1000 x 10 classes x 3 presets x 2 controllers are
60 000 runs, days on a workstation."""


def _build_robustness(p: argparse.ArgumentParser) -> None:
    from mjflex.presets import PRESETS

    p.add_argument("--preset", choices=tuple(PRESETS), action="append", default=None,
                   help="preset(s) to run the suite on (repeatable; default: every preset)")
    p.add_argument("--controller", choices=tuple(CONTROLLERS), default="crane",
                   help="controller under test (default crane)")
    p.add_argument("--seed", type=int_option(0, MAX_SEED), default=0, metavar="N",
                   help="seed of the drawn cases (default 0)")
    p.add_argument("--cases", type=int_option(0, MAX_CASES, " per class"), default=3,
                   metavar="K", help="cases drawn per class (default 3; 0: the named cases "
                                     "only)")
    p.add_argument("--no-mismatch", action="store_true",
                   help="the drawn cases' truth at the preset's values (default: every "
                        "uncertain parameter drawn within its range, mjflex."
                        "robustness_mismatch.MISMATCH, the controller told the preset's)")
    p.add_argument("--no-named", action="store_true",
                   help="the drawn cases only (default: the named cases too)")
    p.add_argument("--quick", action="store_true", help="a few named cases per class")
    p.add_argument("--no-peer", action="store_true",
                   help="do not run pid beside the controller under test")
    p.add_argument("--min-pass", type=finite_float, default=1.0, metavar="F",
                   help="exit 1 when fewer than this fraction of the feasible cases pass "
                        "(0-1, default 1.0)")
    p.add_argument("--workers", type=worker_count, default=None, metavar="N",
                   help="cores for the batched physics (default: the cores available)")
    add_json(p, "every case (label, class, seed, drawn truth, verdict, reasons, numbers) and "
                "the per-class tables")


def _peer(args: argparse.Namespace) -> str | None:
    """The controller run beside the one under test: pid, unless it is pid or --no-peer."""
    if args.no_peer or args.controller == "pid" or "pid" not in CONTROLLERS:
        return None
    return "pid"


def _case_record(case: Any, verdict: dict[str, Any]) -> dict[str, Any]:
    draw = case.draw or {}
    return {**verdict, "seed": draw.get("seed"), "k": draw.get("k"),
            "entropy": draw.get("entropy"), "truth": draw.get("truth"),
            "mismatch": draw.get("mismatch"), "noise_seed": draw.get("noise_seed"),
            "theta0_deg": math.degrees(case.spec.theta0), "duration_s": case.spec.duration}


def _cmd_robustness(args: argparse.Namespace) -> int:
    from mjflex.presets import PRESETS
    from mjflex.robustness import (
        drawn_suite,
        pass_rate,
        run_suite,
        suite,
        summarize,
        table,
        with_controller,
    )
    from mjflex.sweep.engines import Progress, default_workers

    if not 0.0 <= args.min_pass <= 1.0:
        raise UsageError(f"--min-pass must be a fraction within [0, 1], got {args.min_pass:g}")
    if args.no_named and args.cases == 0:
        raise UsageError("nothing to run: --no-named with --cases 0")
    to_stdout = check_outputs(json=args.json)
    say = (lambda text: print(text, file=sys.stderr)) if to_stdout else print
    peer = _peer(args)
    presets = list(dict.fromkeys(args.preset or PRESETS))
    records: list[dict[str, Any]] = []
    tables: list[dict[str, Any]] = []
    mine_all: list[dict[str, Any]] = []
    peer_all: list[dict[str, Any]] = []
    for preset in presets:
        cases = [] if args.no_named else suite(preset, args.controller, quick=args.quick)
        cases += drawn_suite(preset, args.seed, args.cases, args.controller,
                             mismatch=not args.no_mismatch)
        everything = cases + (with_controller(cases, peer) if peer else [])
        progress = Progress(len(everything))
        start = time.perf_counter()
        try:
            verdicts = run_suite(everything, workers=args.workers or default_workers(),
                                 progress=progress)
        except KeyboardInterrupt:
            done = [t["preset"] for t in tables]
            if not done or args.json is None:
                raise Interrupted(f"the suite was interrupted on {preset}; nothing written"
                                  ) from None
            write_json(args.json, _suite_record(args, peer, done, tables, records,
                                                mine_all, peer_all, complete=False))
            raise Interrupted(f"the suite was interrupted on {preset}; the finished "
                              f"presets ({', '.join(done)}) are in {args.json} "
                              "(complete: false)") from None
        finally:
            progress.close()
        wall = time.perf_counter() - start
        mine, theirs = verdicts[:len(cases)], verdicts[len(cases):]
        mine_all += mine
        peer_all += theirs
        records += [_case_record(c, v) for c, v in zip(everything, verdicts, strict=True)]
        rows = summarize(mine)
        peer_rows = summarize(theirs) if peer else None
        tables.append({"preset": preset, "controller": args.controller, "rows": rows,
                       "peer": peer, "peer_rows": peer_rows,
                       "pass_rate": pass_rate(mine),
                       "peer_pass_rate": pass_rate(theirs) if peer else None,
                       "wall_time_s": wall})
        runs = len(everything)
        say(table(rows, f"{args.controller} on {preset}: {len(cases)} cases"
                        + (f" (and {peer})" if peer else "") + f", {runs} runs in {wall:.0f} s",
                  args.controller, peer_rows, peer))
        for v in mine:
            if v["verdict"] == "fail":
                say(f"  {args.controller} fails: {v['class']}: {v['label']}: {v['why']}")
        say("")
    total = pass_rate(mine_all)
    rate = total["rate"]
    ok = rate is not None and rate >= args.min_pass
    shown_rate = "no feasible case" if rate is None else f"{100 * rate:.1f} %"
    say(f"{args.controller}: {total['passed']}/{total['feasible']} feasible cases pass "
        f"({shown_rate}), {total['infeasible']} infeasible"
        + (f"; {peer}: {pass_rate(peer_all)['passed']}/{pass_rate(peer_all)['feasible']}"
           if peer else "")
        + f"; --min-pass {args.min_pass:g}: " + ("met" if ok else "not met (exit 1)"))
    write_json(args.json, _suite_record(args, peer, presets, tables, records, mine_all,
                                        peer_all, complete=True))
    return 0 if ok else 1


def _suite_record(args: argparse.Namespace, peer: str | None, presets: list[str],
                  tables: list[dict[str, Any]], records: list[dict[str, Any]],
                  mine: list[dict[str, Any]], theirs: list[dict[str, Any]], *,
                  complete: bool) -> dict[str, Any]:
    """``robustness --json``'s object over the ``presets`` run (``complete`` false: an
    interrupt stopped the suite after them; ``passed`` is then false)."""
    from mjflex.robustness import LIMITS, MISMATCH, pass_rate

    total = pass_rate(mine)
    rate = total["rate"]
    return {
        "controller": args.controller, "peer": peer, "presets": presets, "seed": args.seed,
        "cases_per_class": args.cases, "mismatch": not args.no_mismatch,
        "named": not args.no_named, "quick": args.quick, "min_pass": args.min_pass,
        "complete": complete, "limits": LIMITS,
        "mismatch_ranges": {name: {"low": lo, "high": hi, "unit": "kg" if name == "payload"
                                   else "x preset", "why": why}
                            for name, (lo, hi, why) in MISMATCH.items()},
        "pass_rate": total, "peer_pass_rate": pass_rate(theirs) if peer else None,
        "passed": complete and rate is not None and rate >= args.min_pass,
        "tables": tables, "cases": records}


# --- reproduce -----------------------------------------------------------------------------

def _build_reproduce(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    p.add_argument("--workers", type=worker_count, default=None, metavar="N",
                   help="cores for the batched physics (default: the cores available)")
    p.add_argument("--duration", type=finite_float, default=None, metavar="S",
                   help="simulated time per run, seconds (default 5, as the paper; shorter runs "
                        "are not judged against the paper's claims; also overrides scenario "
                        "files' durations)")
    add_preset(p)
    p.add_argument("--scenario", metavar="FILE.toml", action="append", default=[],
                   help="also run a scenario file (repeatable) on the MuJoCo plant with the "
                        "preset's default controller; its verdict is the run's status")


def _scenario_file_specs(args: argparse.Namespace) -> tuple[tuple[str, Any], ...]:
    """(name, RunSpec) of each ``reproduce --scenario`` file; a bad file is a UsageError."""
    from mjflex.simulate import RunSpec
    from mjflex.timeline import ScenarioError
    from mjflex.timeline import load_scenario as read_scenario

    out = []
    for path in args.scenario:
        try:
            sc = read_scenario(path)
        except ScenarioError as exc:
            raise UsageError(str(exc)) from None
        preset = preset_name(args, sc)
        belief, belief_source = belief_from_args(args, sc)
        spec = RunSpec(params=scenario_params(args, sc), belief=belief,
                       belief_source=belief_source,
                       controller=default_controller(preset),
                       theta0=sc.theta0 if sc.theta0 is not None else math.radians(30.0),
                       theta_final=sc.timeline.moves[0].theta,
                       duration=(args.duration if args.explicit_duration else
                                 sc.duration if sc.duration is not None else args.duration),
                       timeline=sc.timeline, preset=preset)
        try:
            spec.validate()
        except ValueError as exc:
            raise UsageError(f"scenario {outputs.shown_path(path)}: {exc}") from None
        out.append((Path(path).stem, spec))
    return tuple(out)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from mjflex.reproduce import reproduce
    from mjflex.sweep.engines import default_workers

    if not args.out.strip():
        raise UsageError(f"--out needs a folder name, got {args.out!r}")
    args.explicit_duration = args.duration is not None
    if args.duration is None:
        args.duration = 5.0
    if not (args.duration > 0):
        raise UsageError(f"duration must be > 0 s, got {args.duration:g}")
    outputs.check_path_length(args.out, "--out")
    out = Path(args.out)
    where = outputs.shown_path(args.out)
    try:
        if out.exists() and not out.is_dir():
            raise UsageError(f"--out {where} is not a folder")
        if out.is_dir() and not os.access(out, os.W_OK | os.X_OK):
            raise UsageError(f"cannot write to {where}: permission denied")
    except OSError as exc:  # a name the system refuses to look up
        raise UsageError(f"cannot write to {where}: {(exc.strerror or str(exc)).lower()}") \
            from None
    try:  # the folder is made (and locked) once the sizes are checked
        from tqdm import tqdm

        from mjflex.scenarios import paper_scenarios

        files = _scenario_file_specs(args)
        with tqdm(total=len(paper_scenarios()) + len(files), unit="scenario",
                  file=sys.stderr, leave=False, disable=not sys.stderr.isatty()) as bar:
            def progress(line: str) -> None:
                bar.set_postfix_str(line.split("]", 1)[-1].split(":")[0].strip())
                bar.update(1)

            summary = reproduce(out, workers=args.workers or default_workers(),
                                duration=args.duration, preset=preset_name(args),
                                scenario_files=files, progress=progress)
    except KeyboardInterrupt:
        raise Interrupted(f"{args.out} holds only complete files (the summary is written last, "
                          "so it is missing); run the command again to finish") from None
    except outputs.OutputError:
        raise
    except OSError as exc:  # the folder cannot be made
        raise UsageError(f"cannot write to {outputs.shown_path(args.out)}: "
                         f"{(exc.strerror or str(exc)).lower()}") from None
    except ValueError as exc:  # sizes: refused before anything runs
        raise UsageError(str(exc)) from None
    for sc in summary["scenarios"]:
        print(f"  {sc['key']:<5s} {sc['verdict']:<18s} {sc['title']}")
    print(f"wrote {out}/summary.md, summary.json, figures and recordings in "
          f"{summary['wall_time_s']:.1f} s")
    return 0


COMMANDS = {
    "reproduce": Command("rerun the paper's scenarios (Figs. 4-8) and the robustness grid",
                         _build_reproduce, _cmd_reproduce),
    "sweep": Command("a grid or Monte Carlo sample of runs: batched here, on processes or on "
                     "Dask", _build_sweep, _cmd_sweep),
    "robustness": Command("the stress suite: named and seeded cases with mismatch, pass rate "
                          "per class beside pid", _build_robustness, _cmd_robustness),
}
