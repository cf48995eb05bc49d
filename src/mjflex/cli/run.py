"""``mjflex simulate`` (one rollout, on the single boom or, with ``--model``, on any declared
model) and ``mjflex bench`` (its speed against bare MuJoCo stepping)."""

from __future__ import annotations

import argparse
import math
import os
import sys
from typing import Any

from mjflex import outputs
from mjflex.cli.common import (
    WARNINGS,
    UsageError,
    check_outputs,
    check_run_size,
    check_spool,
    load_scenario,
    or_list,
    params_from_args,
    preset_name,
    scenario_params,
    spec_from_args,
    write_json,
)
from mjflex.cli.parser import (
    MAX_REPEATS,
    Command,
    add_json,
    add_run_options,
    add_set,
    finite_float,
    int_option,
)
from mjflex.params import ParamError, Params, parse_assignments
from mjflex.registry import CONTROLLERS, controllers_where

__all__ = ["COMMANDS", "LONG_RUN_S", "MAX_BENCH_S"]

LONG_RUN_S = 30.0  # s simulated: from here on `simulate` shows a progress bar on a terminal

MAX_BENCH_S = 3600.0
"""Most simulated time of all of a benchmark's runs together [s] (one run's cap)."""


# --- simulate ------------------------------------------------------------------------------

def _build_simulate(p: argparse.ArgumentParser) -> None:
    add_run_options(p)
    p.add_argument("--model", metavar="PATH", default=None,
                   help="run on this MJCF instead of the single boom, its cylinders declared as "
                        "models/README.md says (actuators cyl_<name>); --controller "
                        f"{or_list(controllers_where('models'))} only; --theta0 (default: the "
                        "model's first keyframe) and --theta-final act on the model's root "
                        "joint")
    add_set(p)
    add_json(p, "the metrics and parameters")
    p.add_argument("--csv", metavar="PATH|-",
                   help="write the trajectory (one row per tick) to PATH, or - for stdout")
    p.add_argument("--rrd", metavar="PATH|-",
                   help="write a rerun recording (.rrd) to PATH, or stream it to stdout with - "
                        "(| rerun -; refused when stdout is a terminal)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")


def _cmd_simulate(args: argparse.Namespace) -> int:
    if getattr(args, "model", None) is not None:
        return _simulate_model(args)
    to_stdout = _simulate_outputs(args)
    scenario = load_scenario(args)
    spec = spec_from_args(args, params_from_args(args, scenario_params(args, scenario)),
                          scenario)
    from mjflex.simulate import record, run

    try:
        if spec.duration >= LONG_RUN_S and sys.stderr.isatty() and not args.quiet:
            from tqdm import tqdm

            with tqdm(total=int(math.ceil(spec.duration)), unit="sim s", file=sys.stderr,
                      leave=False) as bar:
                def tick(obs: Any, spool: float, diagnostics: Any) -> None:
                    if obs.t - bar.n >= 1.0:  # a refresh every simulated second
                        bar.update(int(obs.t) - bar.n)

                result = run(spec, on_tick=tick)
        else:
            result = run(spec)
    except ValueError as exc:  # a design or set-up the parameters do not allow
        raise UsageError(_in_the_users_terms(exc, spec)) from None
    return _finish_run(args, result.trajectory, record(result), to_stdout)


def _simulate_outputs(args: argparse.Namespace) -> bool:
    """Check ``simulate``'s outputs up front; True if one of them is stdout."""
    to_stdout = check_outputs(json=args.json, csv=args.csv, rrd=args.rrd)
    if args.rrd == outputs.STDOUT and sys.stdout.isatty():
        raise UsageError("--rrd -: stdout is a terminal; redirect it (> run.rrd) or pipe it "
                         "(| rerun -)")
    return to_stdout


def _finish_run(args: argparse.Namespace, trajectory: Any, rec: dict[str, Any],
                to_stdout: bool) -> int:
    """Write a run's outputs (CSV, recording, JSON), then its summary; the exit status."""
    from mjflex.simulate import summary_line, write_csv

    rec["warnings"] = WARNINGS.texts()
    if args.csv:
        write_csv(trajectory, args.csv)
    if args.rrd:
        # rerun's SDK logs to the terminal from Rust (a failed write told again as ERROR and
        # WARN lines, some at exit, after the one line of the error): no library's chatter
        # reaches the terminal, as with MuJoCo's (RUST_LOG, read when rerun loads; a user's own
        # setting wins)
        os.environ.setdefault("RUST_LOG", "off")
        from mjflex.recording import save_recording

        try:
            save_recording(trajectory, args.rrd)
        except RuntimeError as exc:  # rerun's own error for a failed write (stdout streamed)
            raise outputs.write_failure(args.rrd, exc) from None
    write_json(args.json, rec)
    WARNINGS.reported()
    line = f"mjflex: {summary_line(rec)}"
    diverged = rec["status"] == "diverged"
    if not args.quiet and not to_stdout:
        _print_summary(rec)
        # a failure is told where failures go (stderr), the other endings with the summary
        print(line, file=sys.stderr if diverged else sys.stdout)
    elif not args.quiet or rec["status"] != "settled":
        # an output on stdout: the line goes to stderr; quiet: only a bad end still says so
        print(line, file=sys.stderr)
    return 1 if diverged else 0


def _print_summary(rec: dict[str, Any]) -> None:
    p = rec["params"]
    print(f"{p['controller']} on the {p['plant']} plant, {p['theta0_deg']:g} -> "
          f"{p['theta_final_deg']:g} deg, {p['duration_s']:g} s")
    from mjflex.simulate import wants_min_move_time

    timed = wants_min_move_time(p["controller"], p["preset"])
    for key, value in rec.items():
        if key in ("params", "failure", "segments", "status", "warnings", "belief",
                   "belief_source"):
            continue
        if value is None:  # not reached; a move time not asked for is not "never"
            text = "never" if key != "min_move_time_s" or timed else "not computed"
        else:
            text = f"{value:.6g}" if isinstance(value, float) else str(value)
        print(f"  {key:<24s} {text}")
    told = [f"{name}={rec['belief'][name]} ({source})"
            for name, source in rec.get("belief_source", {}).items()
            if source not in ("preset", "known")]
    if told:  # beyond the default belief (the truth of known names, the preset's of the rest)
        print(f"  {'belief':<24s} {', '.join(told)}")
    for text in rec.get("warnings") or ():
        print(f"  {'warning':<24s} {text}")


def _in_the_users_terms(exc: ValueError, spec: Any) -> str:
    """A controller design's refusal told by what the user set (it names its own constants)."""
    message = str(exc)
    sim = spec.params.sim
    identifies = CONTROLLERS[spec.controller].surface and spec.estimation()[1]
    if identifies and (isinstance(exc, ParamError) or message.startswith("cannot calibrate EI")):
        # The parameters were accepted before the run: a ParamError now is about the model the
        # controller fitted at rest from its sensors (payload identification, EI calibration:
        # EI x modelled sag / measured sag), which noisy or coarse readings can make absurd
        # (sensor_noise 1e300, before its range refused it, read the 6 mm sag as ~1e297 m and
        # made that EI ~1e-290, refused as "EI must be >= ...": the user's EI was never wrong).
        return (f"--controller {spec.controller} cannot fit its model at rest to the sensors' "
                f"readings (--identify: payload identification and EI calibration; "
                f"sensor_noise {sim.sensor_noise:g}, sensor_resolution "
                f"{sim.sensor_resolution:g}): {message}; lower sensor_noise or "
                "sensor_resolution, or use --identify off")
    if message.endswith("; raise z_rate"):
        poles = ",".join(f"{complex(z).real:g}{complex(z).imag:+g}j" if complex(z).imag else
                         f"{complex(z).real:g}" for z in spec.poles)
        return (message.removesuffix("; raise z_rate") + f" with --poles {poles}: choose slower "
                "poles (z_rate is the controller's fixed z-loop rate, not a parameter)")
    if message.startswith("z-loop too fast for"):
        return (f"control_rate {spec.params.sim.control_rate:g} Hz is too low for --controller "
                f"{spec.controller}: {message}; raise control_rate")
    return message


# --- simulate --model ----------------------------------------------------------------------

def _simulate_model(args: argparse.Namespace) -> int:
    """``simulate --model PATH``: the open-loop valve step on a declared MJCF
    (:mod:`mjflex.model_sim`); the same outputs as ``simulate``."""
    on_models = controllers_where("models")
    if args.controller is None:
        args.controller = on_models[0]
    if args.controller not in on_models:
        raise UsageError(f"--controller {args.controller} does not run on --model (it is "
                         "designed on the single boom's one-mode model); use --controller "
                         f"{or_list(on_models)}")
    for flag in ("scenario", "poles", "observer", "identify"):
        if getattr(args, flag, None) is not None:
            raise UsageError(f"--{flag} does not apply with --model")
    if args.plant != "mujoco":
        raise UsageError(f"--plant {args.plant} does not apply with --model (a MuJoCo model)")
    for name in parse_assignments(args.overrides):
        if Params.field_info(name)[0] == "boom" or name == "timestep":
            raise UsageError(f"--set {name} does not apply with --model: the MJCF defines the "
                             "structure and the timestep")
    to_stdout = _simulate_outputs(args)
    try:
        os.stat(args.model)
    except OSError as exc:  # a name the system refuses (too long, a loop) or nothing there
        raise UsageError(f"cannot read --model {outputs.shown_path(args.model)}: "
                         f"{(exc.strerror or str(exc)).lower()}") from None
    params = params_from_args(args)
    duration = 5.0 if args.duration is None else args.duration
    check_run_size(params, duration, "--duration")
    check_spool(args.spool, params)
    from mjflex.model_sim import model_record, run_model

    _check_model_angles(args, params)
    try:
        result = run_model(
            args.model, params,
            theta0=None if args.theta0 is None else math.radians(args.theta0),
            theta_final=math.radians(60.0 if args.theta_final is None else args.theta_final),
            duration=duration, spool=args.spool, preset=preset_name(args))
    except ValueError as exc:  # the model, its declarations or the angles
        raise UsageError(str(exc)) from None
    return _finish_run(args, result.trajectory, model_record(result), to_stdout)


def _model_angle_range(plant: Any) -> tuple[float, float | None, float | None]:
    """``(start, low, high)`` [rad] of a model's root joint: where its first keyframe puts it, and
    the ends of the interval around it over which every cylinder stays within its stroke
    (:meth:`~mjflex.plants.mujoco_plant.MujocoPlant.check_pose`; ``None``: no end within a turn).

    A cylinder's length is periodic in the angle and symmetric about its line: a check of the
    lengths alone passes poses a turn away or mirrored (200 deg on the knuckle boom, whose boom
    moves within -4.71..74.23 deg), which no cylinder can reach from the keyframe."""
    plant.configure(None)
    start = float(plant.data.qpos[plant.model.jnt_qposadr[plant.root_joint]])

    def within(theta: float) -> bool:
        try:
            plant.check_pose(theta)
        except ValueError:
            return False
        return True

    if not within(start):
        return start, None, None  # the model's own pose is refused by run_model, with its reason
    step = math.radians(0.5)
    ends: list[float | None] = []
    for sign in (-1.0, 1.0):
        inside, outside = start, None
        for k in range(1, 721):  # half-degree steps up to a turn
            theta = start + sign * k * step
            if not within(theta):
                outside = theta
                break
            inside = theta
        if outside is None:
            ends.append(None)
            continue
        for _ in range(40):  # bisect the edge to ~1e-14 rad
            mid = 0.5 * (inside + outside)
            inside, outside = (mid, outside) if within(mid) else (inside, mid)
        ends.append(inside)
    return start, ends[0], ends[1]


def _check_model_angles(args: argparse.Namespace, params: Params) -> None:
    """``--theta0`` and ``--theta-final`` within the angles the model's cylinders reach from its
    keyframe (:func:`_model_angle_range`), refused up front with that range: in the words of the
    stroke check where a cylinder is outside its stroke, in the angles' where every cylinder is
    inside it but at a pose no move from the keyframe reaches."""
    given = [(opt, what, value) for opt, what, value in (
        ("--theta0", "initial angle", args.theta0),
        ("--theta-final", "target angle", args.theta_final)) if value is not None]
    if not given:
        return
    from mjflex.plants.cylinders import ModelError
    from mjflex.plants.mujoco_plant import MujocoPlant

    try:
        plant = MujocoPlant(params, model=args.model)
        start, low, high = _model_angle_range(plant)
    except (ModelError, ValueError):
        return  # the model itself is refused by run_model, with its reason
    lo = -math.inf if low is None else low
    hi = math.inf if high is None else high
    shown_lo = "-inf" if low is None else f"{math.ceil(math.degrees(lo) * 100) / 100:g}"
    shown_hi = "inf" if high is None else f"{math.floor(math.degrees(hi) * 100) / 100:g}"
    reach = (f"its root joint moves within {shown_lo} .. {shown_hi} deg from the keyframe's "
             f"{math.degrees(start):g} deg")
    for option, what, degrees in given:
        theta = math.radians(degrees)
        if lo <= theta <= hi:
            continue
        try:
            plant.check_pose(theta, what)
        except ValueError as exc:  # a cylinder outside its stroke: said so, and the range
            raise UsageError(f"{exc}; {option}: {reach}") from None
        raise UsageError(
            f"{option} {degrees:g} deg is outside what the cylinders' strokes allow on "
            f"{outputs.shown_path(args.model)}: {reach} (every cylinder 0.5 % of its stroke "
            "inside its ends)")


# --- bench ---------------------------------------------------------------------------------

def _build_bench(p: argparse.ArgumentParser) -> None:
    compiled, python = controllers_where("tick_loop"), controllers_where("tick_loop", False)
    p.add_argument("--controller", choices=tuple(CONTROLLERS), default="backstepping",
                   help=f"{or_list(compiled, 'and')} run in the compiled tick loop"
                        + (f", {or_list(python, 'and')} "
                           f"{'its' if len(python) == 1 else 'their'} Python tick"
                           if python else ""))
    p.add_argument("--duration", type=finite_float, default=5.0, metavar="S")
    p.add_argument("--repeats", type=int_option(1, MAX_REPEATS, " (each is a whole run)"),
                   default=3, metavar="N")
    p.add_argument("--reference", action="store_true",
                   help="time the plain-Python plant (chamber model stepped from Python) instead "
                        "of the compiled one")
    p.add_argument("--model", metavar="PATH", default=None,
                   help="time the open-loop valve step on this MJCF (its cylinders declared as "
                        "models/README.md says) against bare mj_step of the same model")
    add_set(p)
    add_json(p, "the timings")


def _cmd_bench(args: argparse.Namespace) -> int:
    to_stdout = check_outputs(json=args.json)
    if not (args.duration > 0):
        raise UsageError(f"duration must be > 0 s, got {args.duration:g}")
    params = params_from_args(args)
    # the timed runs one after another: the cap per run, and the duration of all of them
    check_run_size(params, args.duration, "--duration")
    total = (args.repeats + 2) * args.duration  # the warm-up, the repeats, the analytic run
    if total > MAX_BENCH_S:
        raise UsageError(f"--repeats {args.repeats} x --duration {args.duration:g} s would "
                         f"simulate {total:g} s (the warm-up and the analytic run included), "
                         f"beyond the {MAX_BENCH_S:g} s one benchmark may take; lower either")
    from mjflex.bench import benchmark, benchmark_model
    from mjflex.simulate import RunSpec

    compiled = False if args.reference else None
    try:
        if args.model is not None:
            if args.controller not in controllers_where("models"):
                raise UsageError(f"--controller {args.controller} does not run on --model; use "
                                 f"--controller {or_list(controllers_where('models'))}")
            try:
                os.stat(args.model)
            except OSError as exc:
                raise UsageError(f"cannot read --model {outputs.shown_path(args.model)}: "
                                 f"{(exc.strerror or str(exc)).lower()}") from None
            res = benchmark_model(args.model, params, duration=args.duration,
                                  repeats=args.repeats, compiled=compiled)
        else:
            res = benchmark(RunSpec(params=params, controller=args.controller,
                                    duration=args.duration, preset=preset_name(args),
                                    compiled=compiled), repeats=args.repeats)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if not to_stdout:
        for key, value in res.items():
            print(f"{key:>26s}  {value:.6g}" if isinstance(value, float) else
                  f"{key:>26s}  {value}")
    write_json(args.json, res)
    return 0


COMMANDS = {
    "simulate": Command("one rollout: plant + controller, metrics as JSON, trajectory as CSV",
                        _build_simulate, _cmd_simulate),
    "bench": Command("speed of the closed loop against bare MuJoCo stepping",
                     _build_bench, _cmd_bench),
}
