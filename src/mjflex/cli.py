"""The ``mjflex`` command.

Angles in degrees at this edge, SI units everywhere behind it. Bad input exits with status 2 and
one line naming the offending value, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

from mjflex.params import ParamError, Params, parse_assignments

__all__ = ["main", "UsageError"]


class UsageError(ValueError):
    """Bad command-line input (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error and exit status 2."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(message)


def _add_set(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", dest="overrides", metavar="NAME=VALUE", action="append", default=[],
                   help="override a parameter (repeatable), e.g. payload=600 beta_e=2e9; "
                        "names: " + ", ".join(Params.field_names()))


def _add_json(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--json", metavar="PATH|-",
                   help=f"write {what} as JSON to PATH, or - for stdout")


def params_from_args(args: argparse.Namespace) -> Params:
    """The :class:`Params` of the command's ``--set`` items (raises ParamError)."""
    return Params().replace(**parse_assignments(args.overrides))


def _finite(obj: Any) -> Any:
    """Replace non-finite floats by None so JSON output never holds NaN or Infinity."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def write_json(dest: str | None, obj: Any) -> None:
    """Write ``obj`` as JSON to ``dest`` (``-`` is stdout); an unwritable path is a UsageError."""
    if dest is None:
        return
    text = json.dumps(_finite(obj), indent=2, allow_nan=False) + "\n"
    if dest == "-":
        sys.stdout.write(text)
        return
    try:
        with open(dest, "w", encoding="utf-8") as fh:
            fh.write(text)
    except OSError as exc:
        raise UsageError(f"cannot write {dest!r}: {exc.strerror}") from None


# --- subcommands ---------------------------------------------------------------------------

def _cmd_modes(args: argparse.Namespace) -> int:
    from mjflex.modes import first_mode_report

    report = first_mode_report(params_from_args(args))
    if args.json != "-":
        for key, value in report.items():
            print(f"{key:>20s}  {value:.6g}")
    write_json(args.json, report)
    return 0


def _build_modes(p: argparse.ArgumentParser) -> None:
    _add_set(p)
    _add_json(p, "the frequencies")


# name -> (help, add arguments, run)
_COMMANDS: dict[str, tuple[str, Callable[[argparse.ArgumentParser], None],
                           Callable[[argparse.Namespace], int]]] = {
    "modes": ("first-mode frequencies: exact beam with tip mass, one-mode model",
              _build_modes, _cmd_modes),
}


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="mjflex",
        description="Simulator and controller workbench for a hydraulically driven flexible boom "
                    "(Li & Khajepour, J. Sound Vib. 280, 2005). Angles in degrees at the CLI, "
                    "SI units everywhere else.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, (help_text, build, _) in _COMMANDS.items():
        build(sub.add_parser(name, help=help_text, description=help_text))
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mjflex`` console script; returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return 2
        return _COMMANDS[args.command][2](args)
    except (UsageError, ParamError) as exc:
        print(f"mjflex: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
