"""What happens during a run: the moves the controller is told and the events it is not.

A :class:`Timeline` holds the moves (targets at times, each planned by the controller) and the
events (a payload change at an instant, a tip force held or applied for a duration), in SI units
and radians. :func:`load_scenario` reads the TOML form of ``mjflex simulate --scenario FILE``
(angles in degrees there, as everywhere at the command line; DESIGN "Scenarios")::

    preset = "realistic"        # optional
    duration = 12.0             # s
    theta0 = 30.0               # deg
    [set]                       # optional parameter overrides, as --set (the plant)
    payload = 0.0
    [belief]                    # optional: what the controller is told, as --belief
    beta_e = 1.2e9
    [[moves]]                   # target segments, in time order
    at = 0.0
    theta = 60.0                # deg
    [[events]]
    at = 3.0
    payload = 500.0             # kg: the payload changes here (a pick-up or a drop)
    [[events]]
    at = 4.0
    tip_force = [0.0, -2000.0]  # N, world x and z, on the payload body
    duration = 0.1              # s; left out = stays on

Times name control ticks: an event at t acts from tick round(t · control_rate) on, i.e. over the
physics steps of [t, t + 1/control_rate). A bad file raises :class:`ScenarioError` naming the key
and the value; so does one beyond the caps that keep a hostile file from hanging the command: more
than :data:`MAX_SCENARIO_BYTES` (read with that limit, so ``/dev/zero`` ends at once), tables
nested deeper than the TOML parser recurses, more than :data:`MAX_MOVES` moves or
:data:`MAX_EVENTS` events, a payload above the parameters' cap (``params.MAX_PAYLOAD``), a tip
force beyond :data:`MAX_TIP_FORCE`.
"""

from __future__ import annotations

import math
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mjflex.errors import ScenarioError
from mjflex.params import MAX_PAYLOAD
from mjflex.params_check import shown

__all__ = ["Move", "PayloadChange", "TipForce", "Event", "Timeline", "Scenario",
           "ScenarioError", "load_scenario", "parse_scenario", "single_move",
           "MAX_SCENARIO_BYTES", "MAX_MOVES", "MAX_EVENTS", "MAX_TIP_FORCE"]

MAX_SCENARIO_BYTES = 2**20
"""Largest scenario file read [bytes] (1 MiB: a move or an event is ~30 bytes; the parser takes
~1 s per MiB)."""
MAX_MOVES = 1000
"""Most moves of one timeline: a move takes seconds, and 1000 of them fill the 3600 s a run may
last (mjflex.simulate.MAX_DURATION_S) at one every 3.6 s."""
MAX_EVENTS = 1000
"""Most events of one timeline (as many as moves)."""
MAX_TIP_FORCE = 1.0e7
"""Largest tip force component [N]: the weight of 1000 t, ten times the heaviest payload."""


@dataclass(frozen=True)
class Move:
    """From ``at`` [s] on, the target is ``theta`` [rad]."""

    at: float
    theta: float


@dataclass(frozen=True)
class PayloadChange:
    """At ``at`` [s] the payload becomes ``payload`` [kg] (a pick-up or a drop)."""

    at: float
    payload: float


@dataclass(frozen=True)
class TipForce:
    """From ``at`` [s] a force (``fx``, ``fz``) [N] (world x and z) acts on the payload body,
    for ``duration`` [s] or, if ``None``, to the end of the run."""

    at: float
    fx: float
    fz: float
    duration: float | None = None

    @property
    def end(self) -> float:
        return math.inf if self.duration is None else self.at + self.duration


Event = PayloadChange | TipForce


@dataclass(frozen=True)
class Timeline:
    """Moves in time order (the first at 0 s) and events in time order."""

    moves: tuple[Move, ...]
    events: tuple[Event, ...] = ()

    def __post_init__(self) -> None:
        if not self.moves:
            raise ScenarioError("a timeline needs at least one move (moves is empty)")
        for kind, items, cap in (("moves", self.moves, MAX_MOVES),
                                 ("events", self.events, MAX_EVENTS)):
            if len(items) > cap:
                raise ScenarioError(_too_many(kind, cap, len(items)))
        if self.moves[0].at != 0.0:
            raise ScenarioError(f"moves[0].at must be 0 (the target from the start), "
                                f"got {self.moves[0].at:g}")
        for i in range(1, len(self.moves)):
            if not self.moves[i].at > self.moves[i - 1].at:
                raise ScenarioError(f"moves[{i}].at must be after moves[{i - 1}].at "
                                    f"({self.moves[i - 1].at:g} s), got {self.moves[i].at:g}")
        for i in range(1, len(self.events)):
            if self.events[i].at < self.events[i - 1].at:
                raise ScenarioError(f"events[{i}].at must not be before events[{i - 1}].at "
                                    f"({self.events[i - 1].at:g} s), got {self.events[i].at:g}")

    @property
    def targets(self) -> tuple[float, ...]:
        return tuple(m.theta for m in self.moves)

    def check(self, duration: float, control_rate: float) -> None:
        """Refuse times past ``duration`` or not on a control tick (ScenarioError)."""
        for kind, items in (("moves", self.moves), ("events", self.events)):
            for i, item in enumerate(items):
                if not item.at < duration:
                    raise ScenarioError(f"{kind}[{i}].at must be before the end of the run "
                                        f"({duration:g} s), got {item.at:g}")
                ticks = item.at * control_rate
                if abs(ticks - round(ticks)) > 1e-6 * max(1.0, ticks):
                    raise ScenarioError(f"{kind}[{i}].at must fall on a control tick "
                                        f"(a multiple of {1 / control_rate:g} s), got "
                                        f"{item.at:g}")
                if isinstance(item, TipForce) and item.duration is not None:
                    ticks = item.duration * control_rate
                    if abs(ticks - round(ticks)) > 1e-6 * max(1.0, ticks) or ticks < 0.5:
                        raise ScenarioError(f"events[{i}].duration must be a whole number "
                                            f"(>= 1) of control ticks ({1 / control_rate:g} s),"
                                            f" got {item.duration:g}")


def single_move(theta_final: float) -> Timeline:
    """The first stage's run: one move to ``theta_final`` [rad] at 0 s, no events."""
    return Timeline((Move(0.0, theta_final),))


@dataclass(frozen=True)
class Scenario:
    """A scenario file's content: everything optional but the moves."""

    timeline: Timeline
    preset: str | None = None
    duration: float | None = None
    theta0: float | None = None  # rad
    overrides: dict[str, Any] = field(default_factory=dict)
    belief: dict[str, Any] = field(default_factory=dict)  # the [belief] table, as --belief


_TOP = ("preset", "duration", "theta0", "set", "belief", "moves", "events")
_MOVE = ("at", "theta")
_EVENT = ("at", "payload", "tip_force", "duration")


def _number(where: str, value: Any, *, low: float | None = None, strict: bool = False,
            high: float | None = None, unit: str = "") -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{where} must be a number, got {shown(value)}")
    if isinstance(value, int) and abs(value) > 1e300:  # TOML integers have any length
        raise ScenarioError(f"{where} must be finite, got {shown(value)}")
    value = float(value)
    u = f" {unit}" if unit else ""
    if not math.isfinite(value):
        raise ScenarioError(f"{where} must be finite, got {value}")
    if low is not None and (value <= low if strict else value < low):
        raise ScenarioError(f"{where} must be {'>' if strict else '>='} {low:g}{u}, got "
                            f"{value:g}")
    if high is not None and value > high:
        raise ScenarioError(f"{where} must be <= {high:g}{u}, got {value:g}")
    return value


def _table(where: str, value: Any, keys: tuple[str, ...]) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ScenarioError(f"{where} must be a table, got {shown(value)}")
    for key in value:
        if key not in keys:
            from mjflex._text import suggest

            hint = suggest(key, keys)
            name = shown(key)[1:-1]
            raise ScenarioError(f"unknown key {where}.{name}" if where else f"unknown key {name}"
                                + (f"; {hint}" if hint else "")
                                + f" (known: {', '.join(keys)})")
    return value


def _names_table(where: str, value: Any) -> dict[str, Any]:
    """A table of parameter names (``[set]``, ``[belief]``: the names are checked later, as
    ``--set``'s are)."""
    return _table(where, value, tuple(value) if isinstance(value, dict) else ())


def _list(where: str, value: Any, cap: int) -> list[Any]:
    if not isinstance(value, list):
        raise ScenarioError(f"{where} must be an array of tables ([[{where}]]), got "
                            f"{shown(value)}")
    if len(value) > cap:
        raise ScenarioError(_too_many(where, cap, len(value)))
    return value


def _too_many(kind: str, cap: int, count: int) -> str:
    return (f"{kind} must be at most {cap} entries (a move takes seconds: {cap} fill an hour, the "
            f"longest run), got {count}")


def parse_scenario(data: dict[str, Any]) -> Scenario:
    """A :class:`Scenario` from the parsed TOML (a dict), degrees converted to radians."""
    data = _table("", data, _TOP)
    if "moves" not in data:
        raise ScenarioError("a scenario needs [[moves]] (at least one target)")
    moves = []
    for i, item in enumerate(_list("moves", data["moves"], MAX_MOVES)):
        where = f"moves[{i}]"
        item = _table(where, item, _MOVE)
        for key in _MOVE:
            if key not in item:
                raise ScenarioError(f"{where} needs {key}")
        moves.append(Move(_number(f"{where}.at", item["at"], low=0.0),
                          math.radians(_number(f"{where}.theta", item["theta"]))))
    events: list[Event] = []
    for i, item in enumerate(_list("events", data.get("events", []), MAX_EVENTS)):
        where = f"events[{i}]"
        item = _table(where, item, _EVENT)
        if "at" not in item:
            raise ScenarioError(f"{where} needs at")
        at = _number(f"{where}.at", item["at"], low=0.0)
        kinds = [k for k in ("payload", "tip_force") if k in item]
        if len(kinds) != 1:
            raise ScenarioError(f"{where} needs exactly one of payload, tip_force, got "
                                f"{', '.join(kinds) or 'neither'}")
        if kinds[0] == "payload":
            if "duration" in item:
                raise ScenarioError(f"{where}.duration applies to tip_force events only "
                                    "(a payload change is an instant)")
            # the payload parameter's own cap (params.MAX_PAYLOAD): the same crane
            events.append(PayloadChange(at, _number(f"{where}.payload", item["payload"],
                                                    low=0.0, high=MAX_PAYLOAD, unit="kg")))
        else:
            force = item["tip_force"]
            if not isinstance(force, list) or len(force) != 2:
                raise ScenarioError(f"{where}.tip_force must be [fx, fz] in N, got "
                                    f"{shown(force)}")
            fx, fz = (_number(f"{where}.tip_force[{k}]", force[k], low=-MAX_TIP_FORCE,
                              high=MAX_TIP_FORCE, unit="N") for k in (0, 1))
            duration = (None if "duration" not in item else
                        _number(f"{where}.duration", item["duration"], low=0.0, strict=True))
            events.append(TipForce(at, fx, fz, duration))
    overrides = _names_table("set", data.get("set", {}))
    belief = _names_table("belief", data.get("belief", {}))
    preset = data.get("preset")
    if preset is not None:
        from mjflex.presets import PRESETS

        if not isinstance(preset, str) or preset not in PRESETS:
            from mjflex._text import suggest

            hint = suggest(str(preset), PRESETS)
            raise ScenarioError(f"preset must be one of {', '.join(PRESETS)}, got "
                                f"{shown(preset)}" + (f"; {hint}" if hint else ""))
    duration = data.get("duration")
    if duration is not None:
        duration = _number("duration", duration, low=0.0, strict=True)
    theta0 = data.get("theta0")
    if theta0 is not None:
        theta0 = math.radians(_number("theta0", theta0))
    return Scenario(Timeline(tuple(moves), tuple(events)), preset, duration, theta0,
                    dict(overrides), dict(belief))


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario TOML file (ScenarioError for a missing, unreadable or bad file, one
    larger than :data:`MAX_SCENARIO_BYTES` or nested deeper than the parser recurses)."""
    from mjflex.outputs import shown_path

    path = Path(path)
    where = shown_path(path)
    try:
        with open(path, "rb") as fh:  # at most the cap and one byte: /dev/zero ends here
            raw = fh.read(MAX_SCENARIO_BYTES + 1)
    except OSError as exc:
        raise ScenarioError(f"cannot read scenario {where}: "
                            f"{(exc.strerror or str(exc)).lower()}") from None
    if len(raw) > MAX_SCENARIO_BYTES:
        raise ScenarioError(f"scenario {where} is larger than {MAX_SCENARIO_BYTES // 2**20} MiB "
                            "(a scenario is a few kB of moves and events)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ScenarioError(f"scenario {where} is not UTF-8 text") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"scenario {where} is not valid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(f"scenario {where} nests arrays or tables deeper than the TOML "
                            "parser recurses (a scenario needs two levels)") from None
    except ValueError:  # an integer of more digits than Python converts
        raise ScenarioError(f"scenario {where} holds an integer of more than "
                            f"{sys.get_int_max_str_digits()} digits (no number a scenario "
                            "takes)") from None
    try:
        return parse_scenario(data)
    except ScenarioError as exc:
        raise ScenarioError(f"scenario {where}: {exc}") from None
