"""The ``mjflex`` argument parser: a one-line error with "did you mean", the option types, the
options several subcommands share, and :func:`build_parser` (each family module,
:mod:`~mjflex.cli.run`, :mod:`~mjflex.cli.study`, :mod:`~mjflex.cli.info`, adds its
subcommands' arguments).

Light: building the parser imports no numerical module; the choices of ``--controller`` and
``--plant`` are the registries' names (:mod:`mjflex.registry`).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from typing import Any, NamedTuple, NoReturn

from mjflex import __version__
from mjflex._text import suggest
from mjflex.cli.common import UsageError, or_list
from mjflex.params import Params
from mjflex.params_check import shown
from mjflex.registry import CONTROLLERS, PLANTS

__all__ = ["Parser", "Command", "build_parser", "parse", "join_negative_values", "add_preset",
           "add_set", "add_json", "add_run_options", "controller_help", "finite_float",
           "int_option", "positive_int", "worker_count", "parse_poles", "MAX_WORKERS",
           "MAX_REPEATS", "MAX_SEED", "COMMAND_ORDER"]


class Command(NamedTuple):
    """One subcommand: its help line, what adds its arguments, and what runs it (the exit
    status)."""

    help: str
    build: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


class Parser(argparse.ArgumentParser):
    """argparse with a one-line error and exit status 2."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.commands: dict[str, argparse.ArgumentParser] = {}  # subcommand -> its parser
        self.runners: dict[str, Callable[[argparse.Namespace], int]] = {}  # -> what runs it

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


def finite_float(text: str) -> float:
    """An argparse type: a finite number.

    Parameters
    ----------
    text : str
        The option's value as typed.

    Returns
    -------
    float
        The number (in the option's unit); anything else raises ArgumentTypeError.
    """
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {shown(text)}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {shown(text)}")
    return value


def int_option(low: int, high: int | None = None, why: str = "") -> Callable[[str], int]:
    """An argparse type: an integer within ``low`` .. ``high``, compared exactly (a huge one
    named by its size).

    Parameters
    ----------
    low : int
        The smallest accepted.
    high : int, optional
        The largest accepted (None: no cap).
    why : str
        The reason for the cap, told with a refusal.

    Returns
    -------
    callable
        ``str -> int``, raising ArgumentTypeError outside the range.
    """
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

positive_int = int_option(1)
worker_count = int_option(1, MAX_WORKERS, " (processes on one machine)")


def parse_poles(text: str) -> tuple[complex, ...]:
    """An argparse type: ``--poles`` parsed only (admissibility needs numpy and is checked when
    the run is set up: :func:`mjflex.cli.common.admissible_poles`).

    Parameters
    ----------
    text : str
        Comma-separated complex numbers, ``-3+5j`` (or ``-3+5i``) [1/s].

    Returns
    -------
    tuple of complex
        The poles [1/s].
    """
    try:
        return tuple(complex(part.strip().replace("i", "j")) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a list of complex numbers: {text!r}") from None


def add_preset(p: argparse.ArgumentParser) -> None:
    """``--preset`` (default None: the scenario file's, else paper)."""
    from mjflex.presets import PRESETS

    p.add_argument("--preset", choices=tuple(PRESETS), default=None,
                   help="parameter set applied before any --set: paper (Table 1 as printed, "
                        "the default), realistic (a crane as built: constant-pressure supply, "
                        "servo-proportional valve) or mobile (a loader crane: load-sensing "
                        "pump, pressure-compensated sections); `mjflex params --preset P` "
                        "lists the values and their sources")


def add_set(p: argparse.ArgumentParser) -> None:
    """``--preset`` and ``--set NAME=VALUE`` (repeatable)."""
    add_preset(p)
    p.add_argument("--set", dest="overrides", metavar="NAME=VALUE", action="append", default=[],
                   help="override a parameter (repeatable), e.g. payload=600 beta_e=2e9; "
                        "names: " + ", ".join(Params.field_names()))


def add_json(p: argparse.ArgumentParser, what: str) -> None:
    """``--json PATH|-``, writing ``what``."""
    p.add_argument("--json", metavar="PATH|-",
                   help=f"write {what} as JSON to PATH, or - for stdout")


def controller_help(default_note: bool = True) -> str:
    """``--controller``'s help from the registry (:data:`mjflex.registry.CONTROLLERS`).

    Parameters
    ----------
    default_note : bool
        Also say which presets each is the default on.

    Returns
    -------
    str
        Each controller with its summary, in registry order.
    """
    parts = []
    for name, entry in CONTROLLERS.items():
        note = entry.summary
        if default_note and entry.default_on:
            note += f"; the default on --preset {' and '.join(entry.default_on)}"
        parts.append(f"{name} ({note})")
    return or_list(parts)


def add_run_options(p: argparse.ArgumentParser) -> None:
    """The options of one run, shared by ``simulate`` and ``sweep``."""
    p.add_argument("--controller", choices=tuple(CONTROLLERS), default=None,
                   help=controller_help())
    p.add_argument("--plant", choices=tuple(PLANTS), default="mujoco",
                   help=or_list([f"{name} ({entry.summary})" for name, entry in PLANTS.items()])
                   + " (default mujoco)")
    p.add_argument("--theta0", type=finite_float, default=None, metavar="DEG",
                   help="initial angle, degrees (default 30, or the scenario's)")
    p.add_argument("--theta-final", type=finite_float, default=None, metavar="DEG",
                   help="target angle, degrees (default 60; with --scenario: replaces the "
                        "first move's target)")
    p.add_argument("--duration", type=finite_float, default=None, metavar="S",
                   help="simulated time, seconds (default 5, or the scenario's)")
    p.add_argument("--scenario", metavar="FILE.toml", default=None,
                   help="moves (targets at times) and events (payload changes, tip forces); "
                        "command-line options override the file (README: Scenarios)")
    p.add_argument("--poles", type=parse_poles, default=None, metavar="P1,P2,P3",
                   help="sliding-surface poles, complex as -3+5j (default case A: -5,-3+5j,-3-5j;"
                        " case B: -8,-5+5j,-5-5j)")
    p.add_argument("--observer", choices=("on", "off"), default=None,
                   help="state observer on the crane's sensors (default: on for the MuJoCo "
                        "plant, off for the analytic plant)")
    p.add_argument("--identify", choices=("on", "off"), default=None,
                   help="payload identification + EI calibration at rest (default as --observer)")
    p.add_argument("--spool", type=finite_float, default=None, metavar="M",
                   help="open-loop spool opening, m (default: reach the target in about 1.5 s)")
    p.add_argument("--belief", dest="belief", metavar="NAME=VALUE", action="append",
                   default=[],
                   help="tell the controller a parameter's value (repeatable; --set sets the "
                        "plant): by default it is told the truth of known parameters and the "
                        "preset's value of uncertain ones (`mjflex params` says which)")
    p.add_argument("--belief-file", metavar="FILE.json", default=None,
                   help="tell the controller the 'belief' of a JSON file (another run's "
                        "--json output); the scenario's [belief] and --belief win over it")


COMMAND_ORDER = ("simulate", "modes", "model", "reproduce", "sweep", "bench", "params",
                 "robustness")
"""The subcommands in the order ``--help`` lists them."""


def commands() -> dict[str, Command]:
    """Every subcommand by name, in :data:`COMMAND_ORDER`.

    Returns
    -------
    dict of str to Command
        From the family modules' ``COMMANDS`` (imported now: they import nothing numerical).
    """
    from mjflex.cli import info, run, study

    table = {**run.COMMANDS, **study.COMMANDS, **info.COMMANDS}
    return {name: table[name] for name in COMMAND_ORDER}


def build_parser() -> Parser:
    """The ``mjflex`` parser.

    Returns
    -------
    Parser
        With ``parser.commands`` mapping each subcommand to its parser and ``parser.runners``
        to what runs it (a function of the parsed arguments returning the exit status).
    """
    parser = Parser(
        prog="mjflex",
        description="Simulator and controller workbench for a hydraulically driven flexible boom "
                    "(Li & Khajepour, J. Sound Vib. 280, 2005). Angles in degrees at the CLI, "
                    "SI units everywhere else.")
    parser.add_argument("--version", action="version", version=f"mjflex {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    for name, command in commands().items():
        parser.commands[name] = sub.add_parser(name, help=command.help,
                                               description=command.help)
        command.build(parser.commands[name])
        parser.runners[name] = command.run
    return parser


def parse(parser: Parser, argv: list[str]) -> argparse.Namespace:
    """``parser.parse_args`` with a "did you mean" for a mistyped option.

    Parameters
    ----------
    parser : Parser
        From :func:`build_parser`.
    argv : list of str
        The arguments (after :func:`join_negative_values`).

    Returns
    -------
    argparse.Namespace
        The parsed arguments; bad input raises :class:`~mjflex.cli.common.UsageError`.
    """
    args, extras = parser.parse_known_args(argv)
    if extras:
        message = f"unrecognized arguments: {' '.join(extras)}"
        option = next((e.partition("=")[0] for e in extras if e.startswith("--")), None)
        if option is not None:
            hint = suggest(option, option_strings(parser, getattr(args, "command", None)))
            message += f"; {hint}" if hint else ""
        raise UsageError(message)
    return args


def option_strings(parser: Parser, command: str | None) -> list[str]:
    """The long options of ``command``'s parser (the top level's if None).

    Parameters
    ----------
    parser : Parser
        From :func:`build_parser`.
    command : str or None
        A subcommand.

    Returns
    -------
    list of str
        Its ``--`` options.
    """
    target = parser.commands.get(command, parser) if command else parser
    return [o for a in target._actions for o in a.option_strings if o.startswith("--")]


VALUE_OPTIONS = ("--poles", "--theta0", "--theta-final", "--spool")


def join_negative_values(argv: list[str]) -> list[str]:
    """Let ``--poles -5,-3+5j,-3-5j`` (a value starting with '-') through argparse.

    Parameters
    ----------
    argv : list of str
        The command line's arguments.

    Returns
    -------
    list of str
        The same, each of :data:`VALUE_OPTIONS` followed by a value starting with ``-`` joined
        to it as ``--option=value``.
    """
    out: list[str] = []
    i = 0
    while i < len(argv):
        if argv[i] in VALUE_OPTIONS and i + 1 < len(argv) and argv[i + 1].startswith("-"):
            out.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
        else:
            out.append(argv[i])
            i += 1
    return out
