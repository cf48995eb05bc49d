"""The ``mjflex`` command.

Angles in degrees at this edge, SI units everywhere behind it. Bad input exits with status 2 and
one line naming the offending value, never a traceback; a run that diverged or an output that
failed while being written (disk full, a closed pipe) exits 1, Ctrl-C exits 130 and SIGTERM 143
(handled alike: a sweep keeps its finished points for ``--resume``, workers are ended, locks and
temporaries removed), each with one line. Every output goes through
:mod:`mjflex.outputs` (whole files or nothing, ``-`` for stdout, two outputs on one path
refused); warnings (Python's and MuJoCo's) are captured and reported in the run's output.

Start-up stays light: ``--help``, ``--version``, ``params`` and argument errors answer without the
numerical stack (numpy, scipy, MuJoCo, numba, rerun, matplotlib); each ``_cmd_*`` imports what
it uses when it runs (``tests/test_startup.py``, ``benchmarks/bench_startup.py``).
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import os
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

from mjflex import __version__, _interrupt, outputs
from mjflex._text import format_table, suggest
from mjflex.params import ParamError, Params, accepted_range, parse_assignments, shown

__all__ = ["main", "UsageError", "build_parser", "parameter_rows", "CONTROLLERS", "PLANTS"]

# The names of mjflex.simulate.CONTROLLERS / PLANTS, repeated here so that building the parser does
# not import the simulation (tests/test_startup.py checks that the two agree).
CONTROLLERS = ("backstepping", "sliding-mode", "open-loop", "crane")
PLANTS = ("mujoco", "analytic")


class UsageError(ValueError):
    """Bad command-line input (exit status 2)."""


class Interrupted(Exception):
    """Ctrl-C (SIGINT) or SIGTERM during a command that kept what it had finished: the one line
    to print (exit status 130, or 143 for SIGTERM)."""


class _Warnings:
    """Python warnings and MuJoCo's messages captured while a command runs: none reaches the
    terminal or MUJOCO_LOG.TXT; a run's JSON lists them (``warnings``), other commands name
    them in one line at the end."""

    def __init__(self) -> None:
        self.python: list[warnings.WarningMessage] = []
        self._catcher: Any = None
        self._mujoco_start = 0
        self._done = False

    def __enter__(self) -> _Warnings:
        self.python, self._done = [], False
        self._catcher = warnings.catch_warnings(record=True)
        self.python = self._catcher.__enter__()
        warnings.simplefilter("always")
        self._mujoco_start = len(self._mujoco())
        return self

    def __exit__(self, *exc: Any) -> None:
        self._catcher.__exit__(*exc)

    @staticmethod
    def _mujoco() -> list[str]:
        if "mjflex.plants.mujoco_plant" not in sys.modules:
            return []
        return sys.modules["mjflex.plants.mujoco_plant"].mujoco_warnings()

    @staticmethod
    def install_mujoco_sink() -> None:
        """Send MuJoCo's warnings to :func:`mjflex.plants.mujoco_plant.mujoco_warnings` before any
        model is compiled (instead of stderr and MUJOCO_LOG.TXT in the current folder)."""
        from mjflex.plants.mujoco_plant import _capture_mujoco_warnings

        _capture_mujoco_warnings()

    def texts(self) -> list[str]:
        """The distinct warnings so far, each once (with its count if repeated)."""
        counts: dict[str, int] = {}
        for w in self.python:
            if w.category.__module__.startswith("numba"):
                continue  # the compiler's own notes on its types, not about the run
            where = f" ({Path(w.filename).name}:{w.lineno})" if w.filename else ""
            key = f"{w.category.__name__}: {w.message}{where}"
            counts[key] = counts.get(key, 0) + 1
        for text in self._mujoco()[self._mujoco_start:]:
            key = f"MuJoCo: {text.strip()}"
            counts[key] = counts.get(key, 0) + 1
        return [k if n == 1 else f"{k} (x{n})" for k, n in counts.items()]

    def reported(self) -> None:
        """The command put :meth:`texts` in its output: nothing to add at the end."""
        self._done = True

    def leftover(self) -> list[str]:
        return [] if self._done else self.texts()


_WARNINGS = _Warnings()


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error and exit status 2."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.commands: dict[str, argparse.ArgumentParser] = {}  # subcommand -> its parser

    def error(self, message: str) -> NoReturn:
        raise UsageError(message)

    def _check_value(self, action: argparse.Action, value: Any) -> None:
        # argparse's own check (Python 3.11-3.13 do not suggest), plus a "did you mean"
        if action.choices is not None and value not in action.choices:
            choices = [str(c) for c in action.choices]
            hint = suggest(str(value), choices)
            raise argparse.ArgumentError(
                action, f"invalid choice: {value!r} (choose from "
                        f"{', '.join(map(repr, choices))})" + (f"; {hint}" if hint else ""))


def _add_preset(p: argparse.ArgumentParser) -> None:
    from mjflex.presets import PRESETS

    p.add_argument("--preset", choices=tuple(PRESETS), default=None,
                   help="parameter set applied before any --set: paper (Table 1 as printed, "
                        "the default) or realistic (a mobile crane as built; `mjflex params "
                        "--preset realistic` lists its values and sources)")


def _add_set(p: argparse.ArgumentParser) -> None:
    _add_preset(p)
    p.add_argument("--set", dest="overrides", metavar="NAME=VALUE", action="append", default=[],
                   help="override a parameter (repeatable), e.g. payload=600 beta_e=2e9; "
                        "names: " + ", ".join(Params.field_names()))


def preset_name(args: argparse.Namespace, scenario: Any = None) -> str:
    """The preset a command runs on: ``--preset``, else the scenario file's, else ``paper``."""
    name = getattr(args, "preset", None) or (scenario.preset if scenario is not None else None)
    return name or "paper"


def _add_json(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--json", metavar="PATH|-",
                   help=f"write {what} as JSON to PATH, or - for stdout")


def params_from_args(args: argparse.Namespace, base: Params | None = None) -> Params:
    """The :class:`Params` of the command's ``--set`` items on ``base`` (default: the
    ``--preset``'s parameters; raises ParamError)."""
    if base is None:
        from mjflex.presets import preset_params

        base = preset_params(preset_name(args))
    return base.replace(**parse_assignments(args.overrides))


def _load_scenario(args: argparse.Namespace) -> Any:
    """The ``--scenario`` file (a :class:`~mjflex.timeline.Scenario`) or None, read once per
    command; a bad file is a UsageError naming the key and the value."""
    if getattr(args, "scenario", None) is None:
        return None
    cached = getattr(args, "_scenario_read", None)
    if cached is not None and cached[0] == args.scenario:
        return cached[1]
    from mjflex.timeline import ScenarioError, load_scenario

    try:
        scenario = load_scenario(args.scenario)
    except ScenarioError as exc:
        raise UsageError(str(exc)) from None
    args._scenario_read = (args.scenario, scenario)
    return scenario


def _scenario_params(args: argparse.Namespace, scenario: Any) -> Params:
    """The run's parameters before the command line's --set: the preset (``--preset``, else the
    scenario file's, else paper), then the scenario file's ``[set]`` table."""
    from mjflex.presets import preset_params

    try:
        base = preset_params(preset_name(args, scenario))
    except ParamError as exc:
        raise UsageError(f"scenario: {exc}") from None
    if scenario is None or not scenario.overrides:
        return base
    items = []
    for name, value in scenario.overrides.items():
        if not isinstance(value, (bool, int, float, str)):
            raise UsageError(f"scenario [set]: {shown(name)[1:-1]} must be a number, a string "
                             f"or a boolean, got {shown(value)}")
        items.append(f"{name}={str(value).lower() if isinstance(value, bool) else value}")
    try:
        return base.replace(**parse_assignments(items))
    except ParamError as exc:
        raise UsageError(f"scenario [set]: {exc}") from None


def write_json(dest: str | None, obj: Any) -> None:
    """Write ``obj`` as JSON to ``dest`` (``-`` is stdout) through :mod:`mjflex.outputs`."""
    if dest is None:
        return
    from mjflex.simulate import jsonable

    _write_text(dest, json.dumps(jsonable(obj), indent=2, allow_nan=False) + "\n")


def _write_text(dest: str, text: str) -> None:
    """Write ``text`` to ``dest`` (``-`` is stdout): whole or not at all (:mod:`mjflex.outputs`)."""
    outputs.write_text(dest, text)


def _check_outputs(**named: str | None) -> bool:
    """Refuse, before anything runs, an output that cannot be written and two outputs on one path
    (``json=..., csv=...`` as the options are named); True if one of them is stdout."""
    opts = {f"--{name}": dest for name, dest in named.items()}
    outputs.check_outputs(opts)
    return any(dest == outputs.STDOUT for dest in opts.values())


# --- subcommands ---------------------------------------------------------------------------

def _cmd_modes(args: argparse.Namespace) -> int:
    from mjflex.modes import first_mode_report

    to_stdout = _check_outputs(json=args.json)
    report = first_mode_report(params_from_args(args))
    if not to_stdout:
        for key, value in report.items():
            print(f"{key:>20s}  {value:.6g}")
    write_json(args.json, report)
    return 0


def _build_modes(p: argparse.ArgumentParser) -> None:
    _add_set(p)
    _add_json(p, "the frequencies")


def _build_model(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, metavar="PATH|-",
                   help="where to write the MJCF, or - for stdout")
    _add_set(p)


def _cmd_model(args: argparse.Namespace) -> int:
    to_stdout = _check_outputs(out=args.out)
    params = params_from_args(args)
    from mjflex.mjcf import tune_chain

    tuning = tune_chain(params)
    _write_text(args.out, tuning.xml)
    where = "the MJCF to stdout" if to_stdout else args.out
    print(f"wrote {where}: stiffness scale {tuning.stiffness_scale:.6g}, first mode "
          f"{tuning.omega[0]:.5g} rad/s (exact {tuning.exact_rad_s:.5g})",
          file=sys.stderr if to_stdout else sys.stdout)
    return 0


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {shown(text)}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {shown(text)}")
    return value


def _int_option(low: int, high: int | None = None, why: str = "") -> Callable[[str], int]:
    """An argparse type: an integer within ``low`` .. ``high`` (``why``: the reason for the cap,
    told with a refusal), compared exactly, a huge one named by its size."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {shown(text)}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be >= {low}, got {shown(value)}")
        if high is not None and value > high:
            raise argparse.ArgumentTypeError(f"must be <= {high}{why}, got {shown(value)}")
        return value

    return parse


MAX_WORKERS = 1024
"""Most ``--workers``: processes (or threads) on one machine; more than its cores only cost."""
MAX_REPEATS = 100
"""Most ``bench --repeats``: each is a whole run, and the best of a few is already the floor."""
MAX_SEED = 2**63 - 1  # what a 64-bit seed holds
MAX_BENCH_S = 3600.0
"""Most simulated time of all of a benchmark's runs together [s] (one run's cap)."""

_positive_int = _int_option(1)
_workers = _int_option(1, MAX_WORKERS, " (processes on one machine)")


def _poles(text: str) -> tuple[complex, ...]:
    """Parse only: admissibility needs numpy and is checked when the run is set up."""
    try:
        return tuple(complex(part.strip().replace("i", "j")) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a list of complex numbers: {text!r}") from None


def _check_poles(poles: tuple[complex, ...], control_rate: float) -> tuple[complex, ...]:
    """Admissible poles (:func:`~mjflex.controllers.surface.check_poles`) that the controller's
    tick can follow: none faster than the Nyquist rate π·control_rate [1/s] (a faster one is not
    a design the sampled loop has; -1e300 would make every gain overflow)."""
    from mjflex.controllers.surface import PoleError, check_poles

    for z in poles:
        if not (math.isfinite(z.real) and math.isfinite(z.imag)):
            raise UsageError(f"argument --poles: every pole must be finite, got {z}")
    fastest = math.pi * control_rate
    for z in poles:
        if abs(z) > fastest:
            raise UsageError(f"argument --poles: a pole must be within |p| <= π·control_rate = "
                             f"{fastest:.4g}/s (faster than the {control_rate:g} Hz tick can "
                             f"follow), got {z.real:g}{z.imag:+g}j")
    try:
        return tuple(complex(z) for z in check_poles(poles))
    except PoleError as exc:
        raise UsageError(f"argument --poles: {exc}") from None


def _build_simulate(p: argparse.ArgumentParser) -> None:
    _add_run_options(p)
    p.add_argument("--model", metavar="PATH", default=None,
                   help="run on this MJCF instead of the single boom, its cylinders declared as "
                        "models/README.md says (actuators cyl_<name>); --controller open-loop "
                        "only; --theta0 (default: the model's first keyframe) and "
                        "--theta-final act on the model's root joint")
    _add_set(p)
    _add_json(p, "the metrics and parameters")
    p.add_argument("--csv", metavar="PATH|-",
                   help="write the trajectory (one row per tick) to PATH, or - for stdout")
    p.add_argument("--rrd", metavar="PATH|-",
                   help="write a rerun recording (.rrd) to PATH, or stream it to stdout with - "
                        "(| rerun -; refused when stdout is a terminal)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--controller", choices=CONTROLLERS, default=None,
                   help="backstepping (the paper's hybrid sliding-mode + backstepping; the "
                        "default on --preset paper), crane (the default on realistic), "
                        "sliding-mode or open-loop")
    p.add_argument("--plant", choices=PLANTS, default="mujoco")
    p.add_argument("--theta0", type=_finite_float, default=None, metavar="DEG",
                   help="initial angle, degrees (default 30, or the scenario's)")
    p.add_argument("--theta-final", type=_finite_float, default=None, metavar="DEG",
                   help="target angle, degrees (default 60; with --scenario: replaces the "
                        "first move's target)")
    p.add_argument("--duration", type=_finite_float, default=None, metavar="S",
                   help="simulated time, seconds (default 5, or the scenario's)")
    p.add_argument("--scenario", metavar="FILE.toml", default=None,
                   help="moves (targets at times) and events (payload changes, tip forces); "
                        "command-line options override the file (README: Scenarios)")
    p.add_argument("--poles", type=_poles, default=None, metavar="P1,P2,P3",
                   help="sliding-surface poles, complex as -3+5j (default case A: -5,-3+5j,-3-5j;"
                        " case B: -8,-5+5j,-5-5j)")
    p.add_argument("--observer", choices=("on", "off"), default=None,
                   help="state observer on the crane's sensors (default: on for the MuJoCo "
                        "plant, off for the analytic plant)")
    p.add_argument("--identify", choices=("on", "off"), default=None,
                   help="payload identification + EI calibration at rest (default as --observer)")
    p.add_argument("--spool", type=_finite_float, default=None, metavar="M",
                   help="open-loop spool opening, m (default: reach the target in about 1.5 s)")


def _check_size(params: Params, duration: float, option: str, runs: int = 1) -> None:
    """Refuse a run longer than the cap of simulated time, or trajectories beyond the memory
    budget (:func:`mjflex.simulate.check_size`), naming ``option``."""
    from mjflex.simulate import check_size

    try:
        check_size(params, duration, runs=runs, option=option)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _check_spool(spool: float | None, params: Params) -> None:
    """``--spool`` within the valve's travel (the valve would clip it silently)."""
    if spool is None:
        return
    limit = params.hydraulics.spool_max
    if not 0.0 < abs(spool) <= limit:
        raise UsageError(f"--spool must be within 0 < |x_v| <= spool_max ({limit:g} m; the valve "
                         f"clips anything beyond it, and the sign follows the move), got "
                         f"{spool:g}")


def _check_design(spec: Any, where: str = "") -> None:
    """Set-ups a controller's design cannot take (refused instead of a gain of inf/NaN)."""
    if spec.controller == "backstepping" and spec.params.boom.gravity == 0.0:
        raise UsageError(f"{where}--controller backstepping needs gravity > 0: its gain η1 is "
                         "scaled by the static holding torque, zero without gravity; use "
                         "--controller sliding-mode, crane or open-loop")


def _default_controller(args: argparse.Namespace, scenario: Any = None) -> None:
    """DESIGN: ``crane`` is the default on the realistic preset, the paper's own
    (``backstepping``) on paper."""
    if args.controller is None:
        args.controller = ("crane" if preset_name(args, scenario) == "realistic"
                           else "backstepping")


LONG_RUN_S = 30.0  # s simulated: from here on `simulate` shows a progress bar on a terminal


def _spec_from_args(args: argparse.Namespace, params: Params) -> Any:
    from mjflex.simulate import RunSpec

    _default_controller(args, _load_scenario(args))
    options = {}
    if args.spool is not None:
        if args.controller != "open-loop":
            raise UsageError("--spool applies to --controller open-loop only")
        _check_spool(args.spool, params)
        options["spool"] = args.spool
    extra: dict[str, Any] = {}
    surface = ("backstepping", "sliding-mode")  # the controllers with a sliding surface
    if args.poles is not None:
        if args.controller not in surface:
            raise UsageError(f"--poles applies to --controller {' or '.join(surface)} only "
                             f"(got {args.controller})")
        extra["poles"] = _check_poles(args.poles, params.sim.control_rate)
    for flag in ("observer", "identify"):
        value = getattr(args, flag)
        if value is not None:
            if args.controller not in surface:
                raise UsageError(f"--{flag} applies to --controller {' or '.join(surface)} "
                                 f"only (got {args.controller})")
            extra[flag] = value == "on"
    scenario = _load_scenario(args)
    timeline = None
    # angles in radians from here on: the scenario's are carried as the file gave them (a
    # degree -> radian -> degree -> radian round trip changes 38 of the stroke's 741 0.1-degree
    # targets in the last bit, and the spec refuses a first target that is not the timeline's)
    theta0, theta_final, duration = math.radians(30.0), math.radians(60.0), 5.0
    if args.theta_final is not None:
        theta_final = math.radians(args.theta_final)
    if scenario is not None:
        from dataclasses import replace

        from mjflex.timeline import Move, ScenarioError

        timeline = scenario.timeline
        if args.theta_final is not None:
            moves = (Move(0.0, theta_final), *timeline.moves[1:])
            try:
                timeline = replace(timeline, moves=moves)
            except ScenarioError as exc:
                raise UsageError(str(exc)) from None
        theta_final = timeline.moves[0].theta
        if scenario.theta0 is not None:
            theta0 = scenario.theta0
        if scenario.duration is not None:
            duration = scenario.duration
    if args.theta0 is not None:
        theta0 = math.radians(args.theta0)
    duration_option = "--duration" if args.duration is not None else (
        "the scenario's duration" if scenario is not None and scenario.duration is not None
        else "--duration")
    duration = args.duration if args.duration is not None else duration
    if duration > 0:
        _check_size(params, duration, duration_option)
    spec = RunSpec(params=params, controller=args.controller, plant=args.plant,
                   theta0=theta0, theta_final=theta_final, duration=duration, options=options,
                   timeline=timeline, preset=preset_name(args, scenario), **extra)
    try:
        spec.validate()
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    _check_design(spec)
    return spec


def _simulate_outputs(args: argparse.Namespace) -> bool:
    """Check ``simulate``'s outputs up front; True if one of them is stdout."""
    to_stdout = _check_outputs(json=args.json, csv=args.csv, rrd=args.rrd)
    if args.rrd == outputs.STDOUT and sys.stdout.isatty():
        raise UsageError("--rrd -: stdout is a terminal; redirect it (> run.rrd) or pipe it "
                         "(| rerun -)")
    return to_stdout


def _finish_run(args: argparse.Namespace, trajectory: Any, rec: dict[str, Any],
                to_stdout: bool) -> int:
    """Write a run's outputs (CSV, recording, JSON), then its summary; the exit status."""
    from mjflex.simulate import summary_line, write_csv

    rec["warnings"] = _WARNINGS.texts()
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
    _WARNINGS.reported()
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


def _cmd_simulate(args: argparse.Namespace) -> int:
    if getattr(args, "model", None) is not None:
        return _simulate_model(args)
    to_stdout = _simulate_outputs(args)
    scenario = _load_scenario(args)
    spec = _spec_from_args(args, params_from_args(args, _scenario_params(args, scenario)))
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


def _in_the_users_terms(exc: ValueError, spec: Any) -> str:
    """A controller design's refusal told by what the user set (it names its own constants)."""
    message = str(exc)
    sim = spec.params.sim
    identifies = spec.controller in ("backstepping", "sliding-mode") and spec.estimation()[1]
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


def _simulate_model(args: argparse.Namespace) -> int:
    """``simulate --model PATH``: the open-loop valve step on a declared MJCF
    (:mod:`mjflex.model_sim`); the same outputs as ``simulate``."""
    if args.controller is None:
        args.controller = "open-loop"
    if args.controller != "open-loop":
        raise UsageError(f"--controller {args.controller} does not run on --model (it is "
                         "designed on the single boom's one-mode model); use --controller "
                         "open-loop")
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
    _check_size(params, duration, "--duration")
    _check_spool(args.spool, params)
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


def _print_summary(rec: dict[str, Any]) -> None:
    p = rec["params"]
    print(f"{p['controller']} on the {p['plant']} plant, {p['theta0_deg']:g} -> "
          f"{p['theta_final_deg']:g} deg, {p['duration_s']:g} s")
    for key, value in rec.items():
        if key in ("params", "failure", "segments", "status", "warnings"):
            continue
        text = "never" if value is None else (f"{value:.6g}" if isinstance(value, float)
                                              else str(value))
        print(f"  {key:<24s} {text}")
    for text in rec.get("warnings") or ():
        print(f"  {'warning':<24s} {text}")


def _build_sweep(p: argparse.ArgumentParser) -> None:
    _add_run_options(p)
    _add_preset(p)
    p.add_argument("--set", dest="overrides", metavar="NAME=V1,V2,...", action="append",
                   default=[], help="a grid axis (repeatable; the first varies slowest), "
                                    "e.g. payload=0,200,400,600 beta_e=1e9,2e9; with --samples: "
                                    "NAME=LO:HI ranges or NAME=VALUE fixed values")
    p.add_argument("--samples", type=_positive_int, default=None, metavar="N",
                   help="Monte Carlo: N points with payload and beta_e (and any --set range) "
                        "drawn uniformly within bounds (payload 0-600 kg, beta_e 1e9-2e9 Pa)")
    p.add_argument("--seed", type=_int_option(0, MAX_SEED), default=0, metavar="S",
                   help="Monte Carlo seed")
    p.add_argument("--spec-settling", type=_finite_float, default=2.5, metavar="S",
                   help="settling-time spec of the summary, seconds (default 2.5)")
    p.add_argument("--workers", type=_workers, default=None, metavar="N",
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
    _add_json(p, "the list of simulate records, in input order (while running, each finished "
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
    from mjflex.sweep import check_points, grid, grid_size, monte_carlo, parse_grid, parse_ranges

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
    from mjflex.sweep import (
        PartialLog,
        PartialLogError,
        Progress,
        SchedulerError,
        default_workers,
        point_key,
        run_many,
        specs_for,
        summarize,
    )

    to_stdout = _check_outputs(json=args.json)
    if args.resume and (args.json is None or to_stdout):
        raise UsageError("--resume needs --json PATH: the finished points are kept beside it")
    if args.scheduler and args.engine != "dask":
        raise UsageError("--scheduler needs --engine dask")
    if not (args.spec_settling > 0):
        raise UsageError(f"--spec-settling must be > 0 s, got {args.spec_settling:g}")
    points = _sweep_points(args)
    base = _spec_from_args(args, _scenario_params(args, _load_scenario(args)))
    specs = specs_for(base, points)
    for i, spec in enumerate(specs):
        try:
            spec.validate()
        except ValueError as exc:
            raise UsageError(str(exc)) from None
        _check_design(spec, f"point {i}: ")
        _check_size(spec.params, spec.duration, "--duration")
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


def _build_reproduce(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    p.add_argument("--workers", type=_workers, default=None, metavar="N",
                   help="cores for the batched physics (default: the cores available)")
    p.add_argument("--duration", type=_finite_float, default=None, metavar="S",
                   help="simulated time per run, seconds (default 5, as the paper; shorter runs "
                        "are not judged against the paper's claims; also overrides scenario "
                        "files' durations)")
    _add_preset(p)
    p.add_argument("--scenario", metavar="FILE.toml", action="append", default=[],
                   help="also run a scenario file (repeatable) on the MuJoCo plant with the "
                        "preset's default controller; its verdict is the run's status")


def _scenario_file_specs(args: argparse.Namespace) -> tuple[tuple[str, Any], ...]:
    """(name, RunSpec) of each ``reproduce --scenario`` file; a bad file is a UsageError."""
    from mjflex.simulate import RunSpec
    from mjflex.timeline import ScenarioError, load_scenario

    out = []
    for path in args.scenario:
        try:
            sc = load_scenario(path)
        except ScenarioError as exc:
            raise UsageError(str(exc)) from None
        preset = preset_name(args, sc)
        spec = RunSpec(params=_scenario_params(args, sc),
                       controller="crane" if preset == "realistic" else "backstepping",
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
    from mjflex.sweep import default_workers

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


def _build_bench(p: argparse.ArgumentParser) -> None:
    p.add_argument("--controller", choices=CONTROLLERS, default="backstepping",
                   help="backstepping, crane and open-loop run in the compiled tick loop, "
                        "sliding-mode its Python tick")
    p.add_argument("--duration", type=_finite_float, default=5.0, metavar="S")
    p.add_argument("--repeats", type=_int_option(1, MAX_REPEATS, " (each is a whole run)"),
                   default=3, metavar="N")
    p.add_argument("--reference", action="store_true",
                   help="time the plain-Python plant (chamber model stepped from Python) instead "
                        "of the compiled one")
    _add_set(p)
    _add_json(p, "the timings")


def _cmd_bench(args: argparse.Namespace) -> int:
    to_stdout = _check_outputs(json=args.json)
    if not (args.duration > 0):
        raise UsageError(f"duration must be > 0 s, got {args.duration:g}")
    params = params_from_args(args)
    # the timed runs one after another: the cap per run, and the duration of all of them
    _check_size(params, args.duration, "--duration")
    total = (args.repeats + 2) * args.duration  # the warm-up, the repeats, the analytic run
    if total > MAX_BENCH_S:
        raise UsageError(f"--repeats {args.repeats} x --duration {args.duration:g} s would "
                         f"simulate {total:g} s (the warm-up and the analytic run included), "
                         f"beyond the {MAX_BENCH_S:g} s one benchmark may take; lower either")
    from mjflex.bench import benchmark
    from mjflex.simulate import RunSpec

    try:
        res = benchmark(RunSpec(params=params, controller=args.controller,
                                duration=args.duration, preset=preset_name(args),
                                compiled=False if args.reference else None),
                        repeats=args.repeats)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if not to_stdout:
        for key, value in res.items():
            print(f"{key:>26s}  {value:.6g}" if isinstance(value, float) else
                  f"{key:>26s}  {value}")
    write_json(args.json, res)
    return 0


def parameter_rows(params: Params | None = None) -> list[dict[str, Any]]:
    """Every ``--set`` parameter in declaration order: name, group, unit, default, range,
    range_text, source.

    ``default`` is the value in ``params`` (the built-in defaults if None; pass a preset's
    :class:`Params` to list its values). ``range`` is what the parameter accepts: ``[low, high]``
    for a number (``range_text`` says whether ``low`` itself is accepted: ``[0, 1]`` or
    ``(0, 1]``), the choices for a string, ``[false, true]`` for a switch.
    """
    params = Params() if params is None else params
    values = params.flat()
    rows = []
    for name in Params.field_names():
        group, f = Params.field_info(name)
        if "choices" in f.metadata:
            accepts: list[Any] = list(f.metadata["choices"])
        elif isinstance(f.default, bool):
            accepts = [False, True]
        else:
            accepts = list(f.metadata.get("range", (None, None)))
        rows.append({"name": name, "group": group, "unit": f.metadata.get("unit", ""),
                     "default": values[name], "range": accepts,
                     "range_text": accepted_range(name), "source": f.metadata.get("source", "")})
    return rows


def _format_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def params_table(rows: Sequence[dict[str, Any]]) -> str:
    """The aligned text table of :func:`parameter_rows`."""
    return format_table([(r["name"], r["group"], r["unit"], _format_value(r["default"]),
                          r["range_text"], r["source"]) for r in rows],
                        header=("name", "group", "unit", "default", "range", "source"))


def _build_params(p: argparse.ArgumentParser) -> None:
    _add_preset(p)
    _add_json(p, "the list of {name, group, unit, default, range, range_text, source} (range: "
                 "[low, high] accepted, a round bracket in range_text excluding its end)")


def _cmd_params(args: argparse.Namespace) -> int:
    from mjflex.presets import PRESET_SOURCES, preset_params

    to_stdout = _check_outputs(json=args.json)
    name = preset_name(args)
    rows = parameter_rows(preset_params(name))
    for row in rows:  # a value the preset sets carries the preset's source
        if row["name"] in PRESET_SOURCES[name]:
            row["source"] = f"{name} preset: {PRESET_SOURCES[name][row['name']]}"
    if not to_stdout:
        print(params_table(rows))
    if args.json is not None:
        _write_text(args.json, json.dumps(rows, indent=2, allow_nan=False) + "\n")
    return 0


def _build_robustness(p: argparse.ArgumentParser) -> None:
    from mjflex.presets import PRESETS

    p.add_argument("--preset", choices=tuple(PRESETS), action="append", default=None,
                   help="preset(s) to run the suite on (repeatable; default: both)")
    p.add_argument("--controller", choices=CONTROLLERS, default="crane",
                   help="controller under test (default crane)")
    p.add_argument("--quick", action="store_true", help="a few cases per class")
    p.add_argument("--workers", type=_workers, default=None, metavar="N",
                   help="cores for the batched physics (default: the cores available)")
    _add_json(p, "every case's verdict and numbers")


def _cmd_robustness(args: argparse.Namespace) -> int:
    from mjflex.robustness import run_suite, suite, summarize, table, with_controller
    from mjflex.sweep import default_workers

    to_stdout = _check_outputs(json=args.json)
    out: list[dict[str, Any]] = []
    for preset in args.preset or ["paper", "realistic"]:
        cases = suite(preset, "crane", quick=args.quick)
        if args.controller != "crane":
            cases = with_controller(cases, args.controller)
        start = time.perf_counter()
        verdicts = run_suite(cases, workers=args.workers or default_workers())
        wall = time.perf_counter() - start
        for v in verdicts:
            v["preset"] = preset
        out += verdicts
        if not to_stdout:
            print(table(summarize(verdicts), f"{args.controller} on {preset}: {len(cases)} "
                                             f"cases in {wall:.0f} s"))
            for v in verdicts:
                if not v["pass"]:
                    print(f"  fails: {v['class']}: {v['label']}: {v['why']}")
            print()
    write_json(args.json, out)
    return 0


# name -> (help, add arguments, run)
_COMMANDS: dict[str, tuple[str, Callable[[argparse.ArgumentParser], None],
                           Callable[[argparse.Namespace], int]]] = {
    "simulate": ("one rollout: plant + controller, metrics as JSON, trajectory as CSV",
                 _build_simulate, _cmd_simulate),
    "modes": ("first-mode frequencies: exact beam, one-mode model, MuJoCo chain",
              _build_modes, _cmd_modes),
    "model": ("write the tuned MJCF of the boom for the given parameters",
              _build_model, _cmd_model),
    "reproduce": ("rerun the paper's scenarios (Figs. 4-8) and the robustness grid",
                  _build_reproduce, _cmd_reproduce),
    "sweep": ("a grid or Monte Carlo sample of runs: batched here, on processes or on Dask",
              _build_sweep, _cmd_sweep),
    "bench": ("speed of the closed loop against bare MuJoCo stepping",
              _build_bench, _cmd_bench),
    "params": ("every --set parameter with its unit, default and source",
               _build_params, _cmd_params),
    "robustness": ("the stress suite: pass rate, worst settling and deviation per class",
                   _build_robustness, _cmd_robustness),
}


def build_parser() -> _Parser:
    parser = _Parser(
        prog="mjflex",
        description="Simulator and controller workbench for a hydraulically driven flexible boom "
                    "(Li & Khajepour, J. Sound Vib. 280, 2005). Angles in degrees at the CLI, "
                    "SI units everywhere else.")
    parser.add_argument("--version", action="version", version=f"mjflex {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, (help_text, build, _) in _COMMANDS.items():
        parser.commands[name] = sub.add_parser(name, help=help_text, description=help_text)
        build(parser.commands[name])
    return parser


def _parse(parser: _Parser, argv: list[str]) -> argparse.Namespace:
    """``parser.parse_args`` with a "did you mean" for a mistyped option."""
    args, extras = parser.parse_known_args(argv)
    if extras:
        message = f"unrecognized arguments: {' '.join(extras)}"
        option = next((e.partition("=")[0] for e in extras if e.startswith("--")), None)
        if option is not None:
            hint = suggest(option, _option_strings(parser, getattr(args, "command", None)))
            message += f"; {hint}" if hint else ""
        raise UsageError(message)
    return args


def _option_strings(parser: _Parser, command: str | None) -> list[str]:
    """The long options of ``command``'s parser (the top level's if None)."""
    target = parser.commands.get(command, parser) if command else parser
    return [o for a in target._actions for o in a.option_strings if o.startswith("--")]


_VALUE_OPTIONS = ("--poles", "--theta0", "--theta-final", "--spool")


def _join_negative_values(argv: list[str]) -> list[str]:
    """Let ``--poles -5,-3+5j,-3-5j`` (a value starting with '-') through argparse."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        if argv[i] in _VALUE_OPTIONS and i + 1 < len(argv) and argv[i + 1].startswith("-"):
            out.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
        else:
            out.append(argv[i])
            i += 1
    return out


def _stdout_closed() -> None:
    """The reader of stdout went away (``| head``): send what is still buffered, and anything
    the interpreter flushes at exit, to devnull (Python's documented recipe for SIGPIPE)."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # stdout is not a file (tests capture it)
        pass


def _say(text: str) -> None:
    try:
        print(text, file=sys.stderr)
    except (OSError, ValueError):  # stderr is gone too: nothing left to tell
        pass


BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def single_threaded_blas() -> None:
    """One BLAS thread for this process unless the environment says otherwise (set before numpy
    loads, and inherited by process-pool workers). mjflex's matrices are 4x4 to 40x40, for which
    BLAS threads only cost: after each call OpenBLAS's workers spin for a while, and a sweep's
    rollout on the other core ran 1.3-1.6x slower beside them (`benchmarks/bench_engine.py`)."""
    for name in BLAS_THREADS:
        os.environ.setdefault(name, "1")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mjflex`` console script; returns the exit status.

    Exit status: 0 done, 1 the run diverged or an output failed while being written (disk
    full, stdout closed), 2 bad input refused before running, 130 interrupted (Ctrl-C), 143
    terminated (SIGTERM, handled as Ctrl-C is); every failure is one line on stderr, never a
    traceback.
    """
    exiting = argv is None  # the console script: the process ends when this returns
    if exiting:  # SIGINT and SIGTERM through one handler; a Ctrl-C swallowed by a callback
        _interrupt.install()  # from C is raised again (mjflex._interrupt)
        single_threaded_blas()
    parser = build_parser()
    argv = _join_negative_values(list(sys.argv[1:] if argv is None else argv))
    try:
        args = _parse(parser, argv)
        if args.command is None:
            parser.print_help()
            return 2
        with _WARNINGS:
            if args.command != "params":
                _WARNINGS.install_mujoco_sink()
            code = _COMMANDS[args.command][2](args)
            left = _WARNINGS.leftover()
        if left and not getattr(args, "quiet", False):
            _say(f"mjflex: note: {len(left)} warning(s) captured: {'; '.join(left)}")
        sys.stdout.flush()
        return code
    except (UsageError, ParamError) as exc:
        _say(f"mjflex: error: {exc}")
        return 2
    except outputs.OutputError as exc:
        _say(f"mjflex: error: {exc}")
        return exc.code
    except BrokenPipeError:
        _stdout_closed()
        _say("mjflex: error: cannot write stdout: the reader closed the pipe")
        return 1
    except OSError as exc:
        import errno

        if exc.filename is None and exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG,
                                                  errno.EIO):
            # stdout on a full disk or a device that refuses writes (> /dev/full)
            _stdout_closed()
            _say(f"mjflex: error: cannot write stdout: {exc.strerror.lower()}")
            return 1
        raise
    except Interrupted as exc:  # Ctrl-C or SIGTERM: 130 or 143 (mjflex._interrupt)
        status = _interrupt.exit_status(exc)
        _say(f"mjflex: {_interrupt.signal_word(status)}: {exc}")
        return status
    except KeyboardInterrupt as exc:
        status = _interrupt.exit_status(exc)
        _say(f"mjflex: {_interrupt.signal_word(status)}")
        return status
    finally:
        if exiting:
            # Exempt everything alive from the collections of interpreter shutdown: with numba,
            # MuJoCo and scipy loaded they scan ~10^5 objects several times (0.1-0.2 s) to free
            # memory the OS takes back anyway. atexit handlers and reference-count finalizers run.
            gc.freeze()


if __name__ == "__main__":
    sys.exit(main())
