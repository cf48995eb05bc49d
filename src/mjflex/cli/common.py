"""What the subcommands share: the CLI's exceptions, the warning capture, the outputs, the
parameters and the scenario file of a command, and the run spec of ``simulate`` and ``sweep``.

Light at import (the parser's modules import it): numpy, MuJoCo and the simulation are imported
inside the functions that need them.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from pathlib import Path
from typing import Any

from mjflex import outputs
from mjflex.errors import MjflexError, ParameterError
from mjflex.params import ParamError, Params, parse_assignments
from mjflex.params_check import shown
from mjflex.registry import CONTROLLERS, controllers_where, default_controller

__all__ = ["UsageError", "Interrupted", "Warnings", "WARNINGS", "preset_name",
           "params_from_args", "load_scenario", "scenario_params", "write_json", "write_text",
           "check_outputs", "check_run_size", "check_spool", "check_design", "admissible_poles",
           "set_default_controller", "spec_from_args", "or_list", "belief_from_args"]


class UsageError(ParameterError):
    """Bad command-line input (exit status 2)."""


class Interrupted(MjflexError):
    """Ctrl-C (SIGINT) or SIGTERM during a command that kept what it had finished: the one line
    to print (exit status 130, or 143 for SIGTERM)."""


class Warnings:
    """Python warnings and MuJoCo's messages captured while a command runs: none reaches the
    terminal or MUJOCO_LOG.TXT; a run's JSON lists them (``warnings``), other commands name
    them in one line at the end."""

    def __init__(self) -> None:
        self.python: list[warnings.WarningMessage] = []
        self._catcher: Any = None
        self._mujoco_start = 0
        self._done = False

    def __enter__(self) -> Warnings:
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
        from mjflex.plants.mjmodel import capture_mujoco_warnings

        capture_mujoco_warnings()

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


WARNINGS = Warnings()


def or_list(names: tuple[str, ...] | list[str], word: str = "or") -> str:
    """Names as a message lists them.

    Parameters
    ----------
    names : sequence of str
        At least one name.
    word : str
        The word before the last name.

    Returns
    -------
    str
        ``"a, b or c"`` (``"a"`` for one name).
    """
    names = list(names)
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} {word} {names[-1]}"


def preset_name(args: argparse.Namespace, scenario: Any = None) -> str:
    """The preset a command runs on: ``--preset``, else the scenario file's, else ``paper``."""
    name = getattr(args, "preset", None) or (scenario.preset if scenario is not None else None)
    return name or "paper"


def params_from_args(args: argparse.Namespace, base: Params | None = None) -> Params:
    """The :class:`Params` of the command's ``--set`` items on ``base`` (default: the
    ``--preset``'s parameters; raises ParamError)."""
    if base is None:
        from mjflex.presets import preset_params

        base = preset_params(preset_name(args))
    return base.replace(**parse_assignments(args.overrides))


def load_scenario(args: argparse.Namespace) -> Any:
    """The command's ``--scenario`` file, read and checked; a command reads it once and passes
    it on (:func:`scenario_params`, :func:`spec_from_args`).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``args.scenario``: a path, or None or absent).

    Returns
    -------
    mjflex.timeline.Scenario or None
        The file's scenario (angles in radians, times in seconds), None without one; a bad
        file raises :class:`UsageError` naming the key and the value.
    """
    if getattr(args, "scenario", None) is None:
        return None
    from mjflex.timeline import ScenarioError
    from mjflex.timeline import load_scenario as read

    try:
        return read(args.scenario)
    except ScenarioError as exc:
        raise UsageError(str(exc)) from None


def scenario_params(args: argparse.Namespace, scenario: Any) -> Params:
    """The run's parameters before the command line's ``--set``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (its ``--preset``).
    scenario : mjflex.timeline.Scenario or None
        The command's scenario file (:func:`load_scenario`).

    Returns
    -------
    Params
        The preset (``--preset``, else the scenario file's, else paper) with the scenario
        file's ``[set]`` table applied; a refused value raises :class:`UsageError`.
    """
    from mjflex.presets import preset_params

    try:
        base = preset_params(preset_name(args, scenario))
    except ParamError as exc:
        raise UsageError(f"scenario: {exc}") from None
    if scenario is None or not scenario.overrides:
        return base
    overrides = _table_values(scenario.overrides, "set")
    try:
        return base.replace(**overrides)
    except ParamError as exc:
        raise UsageError(f"scenario [set]: {exc}") from None


def _table_values(table: dict[str, Any], name: str) -> dict[str, Any]:
    """A scenario table's (``[set]``, ``[belief]``) values, typed as ``--set`` types them; a
    value that is not a number, string or boolean, an unknown name or a bad value raises
    :class:`UsageError` naming the table."""
    items = []
    for key, value in table.items():
        if not isinstance(value, (bool, int, float, str)):
            raise UsageError(f"scenario [{name}]: {shown(key)[1:-1]} must be a number, a string "
                             f"or a boolean, got {shown(value)}")
        items.append(f"{key}={str(value).lower() if isinstance(value, bool) else value}")
    try:
        return parse_assignments(items)
    except ParamError as exc:
        raise UsageError(f"scenario [{name}]: {exc}") from None


def belief_from_args(args: argparse.Namespace, scenario: Any
                     ) -> tuple[dict[str, Any], dict[str, str]]:
    """What the controller is told beyond its default belief, and from where: ``--belief-file``,
    then the scenario's ``[belief]``, then ``--belief`` (later ones win; DESIGN, "Belief and
    truth").

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``belief``: NAME=VALUE items, ``belief_file``: a path or None;
        either may be absent).
    scenario : mjflex.timeline.Scenario or None
        The command's scenario file.

    Returns
    -------
    tuple of dict
        ``(values, sources)``: name -> value (SI) and name -> ``file``, ``scenario`` or
        ``--belief``; a bad item, file or value raises :class:`UsageError` naming it.
    """
    from mjflex.belief import read_belief_file

    values: dict[str, Any] = {}
    sources: dict[str, str] = {}
    try:
        if getattr(args, "belief_file", None) is not None:
            told = read_belief_file(args.belief_file)
            values.update(told)
            sources.update(dict.fromkeys(told, "file"))
        if scenario is not None and scenario.belief:
            told = _table_values(scenario.belief, "belief")
            values.update(told)
            sources.update(dict.fromkeys(told, "scenario"))
        items = getattr(args, "belief", None) or []
        try:
            told = parse_assignments(items)
        except ParamError as exc:
            text = str(exc).replace("--set", "--belief")
            raise UsageError(text if text.startswith("--belief") else f"--belief: {text}"
                             ) from None
        values.update(told)
        sources.update(dict.fromkeys(told, "--belief"))
    except UsageError:
        raise
    except ParameterError as exc:  # the file: unreadable, not JSON, a bad entry
        raise UsageError(str(exc)) from None
    return values, sources


def write_json(dest: str | None, obj: Any) -> None:
    """Write ``obj`` as JSON to ``dest`` (``-`` is stdout) through :mod:`mjflex.outputs`."""
    if dest is None:
        return
    write_text(dest, json.dumps(outputs.jsonable(obj), indent=2, allow_nan=False) + "\n")


def write_text(dest: str, text: str) -> None:
    """Write ``text`` to ``dest`` (``-`` is stdout): whole or not at all (:mod:`mjflex.outputs`)."""
    outputs.write_text(dest, text)


def check_outputs(**named: str | None) -> bool:
    """Refuse, before anything runs, an output that cannot be written and two outputs on one
    path.

    Parameters
    ----------
    **named : str or None
        Each output by its option's name (``json=..., csv=...``): a path, ``-`` (stdout) or
        None (not asked for).

    Returns
    -------
    bool
        Whether one of them is stdout (the command then prints its text to stderr or not at
        all); a refusal raises :class:`mjflex.outputs.OutputError`.
    """
    opts = {f"--{name}": dest for name, dest in named.items()}
    outputs.check_outputs(opts)
    return any(dest == outputs.STDOUT for dest in opts.values())


def check_run_size(params: Params, duration: float, option: str, runs: int = 1) -> None:
    """Refuse a run longer than the cap of simulated time, or trajectories beyond the memory
    budget (:func:`mjflex.simulate.check_size`): a :class:`UsageError` naming ``option``.

    Parameters
    ----------
    params : Params
        The run's parameters (timestep, control rate, links).
    duration : float
        Simulated time of one run [s].
    option : str
        What set the duration, as the message names it (``"--duration"``).
    runs : int
        How many such runs the command records at once.
    """
    from mjflex.run_limits import check_size

    try:
        check_size(params, duration, runs=runs, option=option)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def check_spool(spool: float | None, params: Params) -> None:
    """Refuse (:class:`UsageError`) a ``--spool`` outside the valve's travel (the valve would
    clip it silently).

    Parameters
    ----------
    spool : float or None
        The open-loop opening [m] (None: not given).
    params : Params
        The run's parameters (``spool_max`` [m]).
    """
    if spool is None:
        return
    limit = params.hydraulics.spool_max
    if not 0.0 < abs(spool) <= limit:
        raise UsageError(f"--spool must be within 0 < |x_v| <= spool_max ({limit:g} m; the valve "
                         f"clips anything beyond it, and the sign follows the move), got "
                         f"{spool:g}")


def admissible_poles(poles: tuple[complex, ...], control_rate: float) -> tuple[complex, ...]:
    """``--poles`` checked: admissible (:func:`~mjflex.controllers.surface.check_poles`) and
    within what the controller's tick can follow.

    Parameters
    ----------
    poles : tuple of complex
        The sliding-surface poles [1/s].
    control_rate : float
        The controller's tick rate [Hz]: no pole may be faster than the Nyquist rate
        π·control_rate [1/s] (a faster one is not a design the sampled loop has; -1e300 would
        make every gain overflow).

    Returns
    -------
    tuple of complex
        The poles [1/s] as the design takes them; a refusal raises :class:`UsageError`.
    """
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


def check_design(spec: Any, where: str = "") -> None:
    """Refuse (:class:`UsageError`) a set-up the controller's design cannot take, instead of a
    gain of inf or NaN: without gravity, a controller whose registry entry ``needs_gravity``.

    Parameters
    ----------
    spec : mjflex.simulate.RunSpec
        The run.
    where : str
        Put before the message (``"point 3: "`` in a sweep).
    """
    why = CONTROLLERS[spec.controller].needs_gravity
    if why and spec.params.boom.gravity == 0.0:
        raise UsageError(f"{where}--controller {spec.controller} needs gravity > 0: {why}; use "
                         f"--controller {or_list(controllers_where('needs_gravity', False))}")


def set_default_controller(args: argparse.Namespace, scenario: Any = None) -> None:
    """Set an unset ``args.controller`` to the preset's default
    (:func:`mjflex.registry.default_controller`; DESIGN: ``crane`` on the realistic preset, the
    paper's own ``backstepping`` on paper).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (changed in place).
    scenario : mjflex.timeline.Scenario, optional
        The command's scenario file, whose preset applies when ``--preset`` is not given.
    """
    if args.controller is None:
        args.controller = default_controller(preset_name(args, scenario))


def spec_from_args(args: argparse.Namespace, params: Params, scenario: Any) -> Any:
    """The run that ``simulate``'s (and ``sweep``'s) options describe.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``args.controller`` is set to the preset's default when
        unset).
    params : Params
        The run's parameters (preset, scenario file and ``--set`` applied).
    scenario : mjflex.timeline.Scenario or None
        The command's ``--scenario`` file as :func:`load_scenario` read it (None: none).

    Returns
    -------
    mjflex.simulate.RunSpec
        The run, validated (angles in radians, duration in seconds); every refusal raises
        :class:`UsageError` naming the option.
    """
    from mjflex.simulate import RunSpec

    set_default_controller(args, scenario)
    options = {}
    if args.spool is not None:
        if not CONTROLLERS[args.controller].spool:
            raise UsageError(f"--spool applies to --controller "
                             f"{' or '.join(controllers_where('spool'))} only")
        check_spool(args.spool, params)
        options["spool"] = args.spool
    extra: dict[str, Any] = {}
    surface = controllers_where("surface")  # the controllers with a sliding surface
    if args.poles is not None:
        if args.controller not in surface:
            raise UsageError(f"--poles applies to --controller {' or '.join(surface)} only "
                             f"(got {args.controller})")
        extra["poles"] = admissible_poles(args.poles, params.sim.control_rate)
    for flag in ("observer", "identify"):
        value = getattr(args, flag)
        if value is not None:
            if args.controller not in surface:
                raise UsageError(f"--{flag} applies to --controller {' or '.join(surface)} "
                                 f"only (got {args.controller})")
            extra[flag] = value == "on"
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
        check_run_size(params, duration, duration_option)
    belief, belief_source = belief_from_args(args, scenario)
    spec = RunSpec(params=params, controller=args.controller, plant=args.plant,
                   theta0=theta0, theta_final=theta_final, duration=duration, options=options,
                   timeline=timeline, preset=preset_name(args, scenario), belief=belief,
                   belief_source=belief_source, **extra)
    try:
        spec.validate()
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    check_design(spec)
    return spec
