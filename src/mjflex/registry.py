"""The plants and the controllers by name: one registry each.

Every caller reads these: the CLI's ``--plant`` and ``--controller`` choices and its help,
:func:`mjflex.simulate.make_plant` / :func:`~mjflex.simulate.make_controller` (and
:func:`mjflex.plants.make_plant`), :class:`~mjflex.simulate.RunSpec`'s checks, the paper's
scenarios of ``mjflex reproduce`` (:data:`PAPER_PLANTS`) and the stress suite of ``mjflex
robustness``. An entry names its factory as ``"module:attribute"``, imported when the first
plant or controller is made: this module imports neither numpy nor MuJoCo (the CLI's parser
reads it on its light paths, ``tests/test_startup.py``).

Adding a controller is its module and one :class:`ControllerEntry` in :data:`CONTROLLERS` (a
law the compiled tick loop runs also needs its ``LAW_*`` kind in
:mod:`mjflex.controllers.base` and its branch in :mod:`mjflex.plants.tick_loop`). Adding a
plant is its module and one :class:`PlantEntry` in :data:`PLANTS`; it takes part in
``reproduce``'s verdicts on the paper's claims only if its entry says ``paper=True``, which only
the paper's two plants do. Code outside mjflex adds its own with :func:`register` instead
(``docs/extending.md``).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

from mjflex.errors import ParameterError

if TYPE_CHECKING:
    from mjflex.controllers.base import Controller
    from mjflex.interface import Plant
    from mjflex.params import Params

__all__ = ["PlantEntry", "ControllerEntry", "PLANTS", "CONTROLLERS", "PAPER_PLANTS",
           "plant_entry", "controller_entry", "controllers_where", "default_controller",
           "load_factory", "register"]


def load_factory(target: str) -> Callable[..., Any]:
    """The object ``"package.module:attribute"`` names (the module imported now).

    Parameters
    ----------
    target : str
        ``"module:attribute"``, e.g. ``"mjflex.controllers.crane:CraneController"``.

    Returns
    -------
    callable
        The attribute (a class or a function).
    """
    module, attribute = _split_factory(target)
    return getattr(importlib.import_module(module), attribute)


def _split_factory(target: str) -> tuple[str, str]:
    module, sep, attribute = target.partition(":") if isinstance(target, str) else ("", "", "")
    if not sep or not module or not attribute:
        raise ParameterError(f"a factory is named 'module:attribute', got {target!r}")
    return module, attribute


@dataclass(frozen=True)
class PlantEntry:
    """A plant by name: how to make it and what the callers need to know.

    Attributes
    ----------
    name : str
        The ``--plant`` name (``RunSpec.plant``).
    factory : str
        ``"module:Class"``; the class takes ``(params)``, or ``(params, compiled)`` where
        ``compiled`` is set.
    summary : str
        A few words for the help.
    compiled : bool
        The plant has the compiled engine (its factory takes ``compiled``: True, False or None
        for where available) and a controller with a compiled law runs on it in the compiled
        tick loop (:mod:`mjflex.plants.tick_loop`).
    paper : bool
        One of the paper's two plants: ``mjflex reproduce`` runs the paper's scenarios on it
        and judges the paper's claims on it (:data:`PAPER_PLANTS`). Off for any new plant, so
        that adding one never changes ``reproduce``'s verdicts.
    estimates : bool
        The controllers' observer and payload identification are on by default on this plant
        (``--observer`` / ``--identify`` unset): its states are not the controller's one-mode
        model's.
    """

    name: str
    factory: str
    summary: str
    compiled: bool = False
    paper: bool = False
    estimates: bool = False

    def make(self, params: Params, compiled: bool | None = None) -> Plant:
        """A new plant of this kind.

        Parameters
        ----------
        params : Params
            Its parameters.
        compiled : bool, optional
            The compiled engine (True), the plain-Python reference (False) or the compiled
            one where available (None), as :class:`~mjflex.plants.mujoco_plant.MujocoPlant`;
            ignored where the plant has no compiled engine.

        Returns
        -------
        Plant
            The plant (its module imported now).
        """
        cls = load_factory(self.factory)
        return cls(params, compiled) if self.compiled else cls(params)


@dataclass(frozen=True)
class ControllerEntry:
    """A controller by name: how to make it and what the callers need to know.

    Attributes
    ----------
    name : str
        The ``--controller`` name (``RunSpec.controller``).
    factory : str
        ``"module:Class"``; the class takes ``(poles, observer=, identify=, **options)`` where
        ``surface`` is set, else ``(**options)``.
    summary : str
        A few words for the help.
    surface : bool
        A sliding-surface controller: it takes ``--poles`` (checked by ``RunSpec.validate``),
        ``--observer`` and ``--identify``.
    spool : bool
        It takes ``--spool``, the open-loop valve opening [m] (its ``spool`` option).
    default_on : tuple of str
        The presets on which it is the default controller (:func:`default_controller`).
    models : bool
        It also runs on any declared model (``simulate --model``,
        :mod:`mjflex.model_sim`); the others are designed on the single boom's one-mode model.
    needs_gravity : str
        Why its design needs gravity > 0 (empty: it does not); the CLI refuses ``gravity=0``
        for it with this reason.
    tick_loop : bool
        Its law runs in the compiled tick loop (the controller has ``compiled_law``); the
        others run their Python tick.
    reports_min_move_time : bool
        Its runs report ``min_move_time_s`` on every preset (on ``realistic`` every run does:
        :func:`mjflex.simulate.wants_min_move_time`).
    """

    name: str
    factory: str
    summary: str
    surface: bool = False
    spool: bool = False
    default_on: tuple[str, ...] = ()
    models: bool = False
    needs_gravity: str = ""
    tick_loop: bool = False
    reports_min_move_time: bool = False

    def factory_callable(self) -> Callable[..., Controller]:
        """The controller class (imported now)."""
        return load_factory(self.factory)


def _by_name(*entries: Any) -> dict[str, Any]:
    return {e.name: e for e in entries}


_PLANTS: dict[str, PlantEntry] = _by_name(
    PlantEntry("mujoco", "mjflex.plants.mujoco_plant:MujocoPlant",
               "the tuned MuJoCo chain and the cylinder", compiled=True, paper=True,
               estimates=True),
    PlantEntry("analytic", "mjflex.plants.analytic_plant:AnalyticPlant",
               "the paper's corrected one-mode arm", paper=True),
)
PLANTS: Mapping[str, PlantEntry] = MappingProxyType(_PLANTS)
"""Every plant by name, in the order the CLI lists them (read-only)."""

_CONTROLLERS: dict[str, ControllerEntry] = _by_name(
    ControllerEntry("backstepping", "mjflex.controllers.backstepping:HybridBackstepping",
                    "the paper's hybrid sliding-mode + backstepping", surface=True,
                    default_on=("paper",), tick_loop=True,
                    needs_gravity="its gain η1 is scaled by the static holding torque, zero "
                                  "without gravity"),
    ControllerEntry("sliding-mode", "mjflex.controllers.direct_smc:DirectSlidingMode",
                    "direct sliding mode, the paper's Fig. 8 baseline", surface=True),
    ControllerEntry("open-loop", "mjflex.controllers.open_loop:OpenLoopStep",
                    "the open-loop valve step of Fig. 4", spool=True, models=True,
                    tick_loop=True),
    ControllerEntry("crane", "mjflex.controllers.crane:CraneController",
                    "the crane controller", default_on=("realistic", "mobile"),
                    tick_loop=True, reports_min_move_time=True),
    ControllerEntry("pid", "mjflex.controllers.pid:PidController",
                    "the honest peer: ramp, feed-forward, PI, pressure feedback",
                    default_on=(), reports_min_move_time=True),
)
CONTROLLERS: Mapping[str, ControllerEntry] = MappingProxyType(_CONTROLLERS)
"""Every controller by name, in the order the CLI lists them (read-only)."""

PAPER_PLANTS: tuple[str, ...] = tuple(name for name, e in PLANTS.items() if e.paper)
"""The plants ``reproduce`` runs the paper's scenarios on and judges its claims on."""


def plant_entry(name: str) -> PlantEntry:
    """The entry of plant ``name`` (a name of :data:`PLANTS`); a
    :class:`~mjflex.errors.ParameterError` (a ValueError) naming the valid names if there is
    none."""
    return _entry(PLANTS, "plant", name)


def controller_entry(name: str) -> ControllerEntry:
    """The entry of controller ``name`` (a name of :data:`CONTROLLERS`); a
    :class:`~mjflex.errors.ParameterError` (a ValueError) naming the valid names if there is
    none."""
    return _entry(CONTROLLERS, "controller", name)


def _entry(table: Mapping[str, Any], kind: str, name: str) -> Any:
    entry = table.get(name) if isinstance(name, str) else None
    if entry is None:
        raise ParameterError(f"{kind} must be one of {', '.join(table)}, got {name!r}")
    return entry


def controllers_where(flag: str, value: bool = True) -> tuple[str, ...]:
    """The controllers with (or without) a property.

    Parameters
    ----------
    flag : str
        An attribute of :class:`ControllerEntry`, e.g. ``"surface"``, ``"models"``.
    value : bool
        Whether the attribute is to be true (a non-empty ``needs_gravity`` is) or false.

    Returns
    -------
    tuple of str
        Their names, in registry order.
    """
    return tuple(name for name, e in CONTROLLERS.items() if bool(getattr(e, flag)) == value)


def default_controller(preset: str) -> str:
    """The controller a run on a preset uses unless told.

    Parameters
    ----------
    preset : str
        A preset's name (:data:`mjflex.presets.PRESETS`).

    Returns
    -------
    str
        The controller whose ``default_on`` names the preset, else the paper preset's
        (``backstepping`` on ``paper``, ``crane`` on ``realistic``: DESIGN).
    """
    for name, entry in CONTROLLERS.items():
        if preset in entry.default_on:
            return name
    return next(name for name, entry in CONTROLLERS.items() if "paper" in entry.default_on)


def register(entry: PlantEntry | ControllerEntry) -> None:
    """Add a plant or a controller from outside mjflex (a plug-in), for this process.

    Everything that reads the registry sees it from then on: ``make_plant`` /
    ``make_controller``, :class:`~mjflex.simulate.RunSpec`, and :func:`mjflex.cli.main`'s
    ``--plant`` / ``--controller`` choices (the parser is built per call). The ``mjflex``
    console script runs in a process of its own, so a plug-in calls :func:`mjflex.cli.main`
    from its own script. Walk-through: ``docs/extending.md``.

    Parameters
    ----------
    entry : PlantEntry or ControllerEntry
        The new entry. Its factory is imported when the first one is made, not now.

    Raises
    ------
    ParameterError
        The name is taken or empty, the factory is not ``"module:attribute"``, or a plant
        entry says ``paper=True`` (only the paper's two plants judge its claims) or a
        controller entry says ``tick_loop=True`` (the compiled loop runs only the laws it was
        built with, :mod:`mjflex.plants.tick_loop`).
    """
    if isinstance(entry, PlantEntry):
        table, kind = _PLANTS, "plant"
        if entry.paper:
            raise ParameterError(f"plant {entry.name!r}: paper=True is for the paper's two "
                                 f"plants ({', '.join(PAPER_PLANTS)}) only")
    elif isinstance(entry, ControllerEntry):
        table, kind = _CONTROLLERS, "controller"
        if entry.tick_loop:
            raise ParameterError(f"controller {entry.name!r}: tick_loop=True needs a law built "
                                 "into the compiled tick loop (docs/extending.md)")
    else:
        raise ParameterError("register takes a PlantEntry or a ControllerEntry, got "
                             f"{type(entry).__name__}")
    if not (isinstance(entry.name, str) and entry.name.strip()):
        raise ParameterError(f"a {kind}'s name is a non-empty string, got {entry.name!r}")
    if entry.name in table:
        raise ParameterError(f"{kind} {entry.name!r} is already registered")
    _split_factory(entry.factory)
    table[entry.name] = entry
