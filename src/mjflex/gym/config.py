"""The configuration of :class:`~mjflex.gym.env.FlexBoomEnv` and its episodes:
:class:`FlexBoomConfig` (every field, SI units and radians), the episode fields a
``reset(options=...)`` may override (:data:`EPISODE_FIELDS`), and how the configuration and the
options become one episode (``_resolve_episode``: the preset, the scenario, the parameter
overrides, a randomised payload and β_e, the start angle, the moves and the duration, the sensor
seed), each mistake refused with a ``ValueError`` naming the option or the config field.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mjflex._text import suggest
from mjflex.errors import ParameterError
from mjflex.interface import check_in_stroke
from mjflex.params import ParamError, Params
from mjflex.presets import preset_params
from mjflex.table1 import BETA_RANGE, PAYLOAD_RANGE
from mjflex.timeline import Move, Scenario, ScenarioError, Timeline, load_scenario, single_move

__all__ = ["FlexBoomConfig", "EPISODE_FIELDS"]

EPISODE_FIELDS = ("preset", "payload", "beta_e", "theta0", "theta_target", "duration",
                  "scenario", "randomize", "overrides")
_DEFAULTS = {"theta0": math.radians(30.0), "theta_target": math.radians(60.0), "duration": 5.0}
RANDOM_MARGIN = math.radians(2.0)  # rad: randomised starts and targets stay this far inside


@dataclass(frozen=True)
class FlexBoomConfig:
    """The environment's configuration, SI units and radians. The episode fields
    (:data:`EPISODE_FIELDS`) are the defaults every ``reset`` starts from; ``reset(options=...)``
    overrides them for one episode.

    ``preset`` ("paper", "realistic", "mobile"; None: the scenario file's, else "paper"),
    ``payload`` [kg] and ``beta_e`` [Pa] (None: the preset's), ``overrides`` (any parameter by its
    ``--set`` name), ``theta0`` and ``theta_target`` [rad] (None: the scenario's, else 30° and
    60°; a given target replaces the scenario's first move), ``duration`` [s] (the episode
    length; None: the scenario's, else 5 s), ``scenario`` (a :class:`~mjflex.timeline.Timeline`,
    a :class:`~mjflex.timeline.Scenario` or a TOML path: moves reach the observation's target at
    their ticks, events the plant), ``randomize`` (payload and β_e uniform over Table 1's ranges,
    :mod:`mjflex.table1`, and the start and the target uniform over the stroke,
    :data:`RANDOM_MARGIN` inside its ends, where neither the options, the configuration nor a
    scenario gives them; drawn from the env's RNG each reset). ``control_period`` [s]: how long
    one action is held, a whole number of control ticks (None: one tick, 1/control_rate).
    ``observation``: "scaled" (order one, :mod:`mjflex.gym.observation`) or "raw" (SI). Reward
    weights (module docstring of :mod:`mjflex.gym.env`): ``w_theta`` [1/rad²], ``w_theta_abs``
    [1/rad],
    ``w_vibration`` [s²/m²], ``w_effort`` [-]. ``dtype`` of both spaces ("float32" or
    "float64"), ``compiled`` (the plant's engine,
    :class:`~mjflex.plants.mujoco_plant.MujocoPlant`), ``render_size`` (height, width) [px]."""

    preset: str | None = None
    payload: float | None = None
    beta_e: float | None = None
    theta0: float | None = None
    theta_target: float | None = None
    duration: float | None = None
    scenario: Timeline | Scenario | str | os.PathLike | None = None
    randomize: bool = False
    overrides: Mapping[str, Any] = field(default_factory=dict)
    control_period: float | None = 0.02
    observation: str = "scaled"
    w_theta: float = 1.0
    w_theta_abs: float = 1.0
    w_vibration: float = 2.5e-4
    w_effort: float = 1.0e-3
    dtype: str = "float32"
    compiled: bool | None = None
    render_size: tuple[int, int] = (480, 640)


def _refuse_unknown(names, known, what: str) -> None:
    for name in names:
        if name not in known:
            hint = suggest(str(name), known)
            raise ParameterError(f"unknown {what} {name!r}" + (f"; {hint}" if hint else "")
                             + f" (known: {', '.join(known)})")


def _number(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(f"{where} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(f"{where} must be finite, got {value}")
    return value


def _scenario(where: str, value: Any) -> Scenario | None:
    if value is None or isinstance(value, Scenario):
        return value
    if isinstance(value, Timeline):
        return Scenario(value)
    if isinstance(value, (str, os.PathLike)):
        try:
            return load_scenario(Path(value))
        except ScenarioError as exc:
            raise ParameterError(f"{where}: {exc}") from None
    raise ParameterError(f"{where} must be a Timeline, a Scenario or a TOML path, got {value!r}")


@dataclass(frozen=True)
class _Episode:
    params: Params  # the plant's (its seed untouched)
    preset: str
    theta0: float
    timeline: Timeline
    duration: float
    sensor_seed: int


def _resolve_episode(config: FlexBoomConfig, options: Mapping[str, Any],
                     rng: np.random.Generator | None) -> _Episode:
    """The episode ``options`` (over ``config``, the env's) describe; ValueError naming the
    option."""
    cfg, opts = config, dict(options)
    _refuse_unknown(opts, (*EPISODE_FIELDS, "sensor_seed"), "reset option")

    def where(name: str) -> str:
        return f"options[{name!r}]" if name in opts else f"config.{name}"

    def get(name: str) -> Any:
        return opts[name] if name in opts else getattr(cfg, name)

    def apply(params: Params, values: Mapping[str, Any], at: str) -> Params:
        if not isinstance(values, Mapping):
            raise ParameterError(f"{at} must be a mapping of parameter names, got {values!r}")
        try:
            return params.replace(**values)
        except (ParamError, TypeError) as exc:
            raise ParameterError(f"{at}: {exc}") from None

    scenario = _scenario(where("scenario"), get("scenario"))
    preset = get("preset") or (scenario.preset if scenario is not None else None) or "paper"
    try:
        params = preset_params(preset)
    except ParamError as exc:
        raise ParameterError(f"{where('preset') if get('preset') else 'scenario'}: {exc}") \
            from None
    if scenario is not None and scenario.overrides:
        params = apply(params, scenario.overrides, f"{where('scenario')} [set]")
    params = apply(params, get("overrides"), where("overrides"))
    for name in ("payload", "beta_e"):
        if get(name) is not None:
            params = apply(params, {name: _number(where(name), get(name))}, where(name))
    randomize = get("randomize")
    if not isinstance(randomize, (bool, np.bool_)):
        raise ParameterError(f"{where('randomize')} must be True or False, got {randomize!r}")
    if randomize:
        given = [n for n in ("payload", "beta_e") if n in opts]
        if given:
            raise ParameterError(f"options[{given[0]!r}] conflicts with randomize=True (which "
                             f"draws payload and beta_e): give one or the other")
        if rng is not None:
            params = params.replace(payload=float(rng.uniform(*PAYLOAD_RANGE)),
                                    beta_e=float(rng.uniform(*BETA_RANGE)))

    def angle_or_time(name: str, from_scenario: float | None) -> float:
        value = get(name)
        if value is None:
            return from_scenario if from_scenario is not None else _DEFAULTS[name]
        return _number(where(name), value)

    drawn: dict[str, float] = {}
    if randomize and rng is not None:
        # the start and the target uniform over the stroke, RANDOM_MARGIN inside its ends,
        # where neither the options, the configuration nor a scenario gives them
        h = params.hydraulics
        low, high = h.theta_min + RANDOM_MARGIN, h.theta_max - RANDOM_MARGIN
        for name in ("theta0", "theta_target"):
            value = float(rng.uniform(low, high))
            from_scenario = scenario is not None and (
                scenario.theta0 is not None if name == "theta0" else True)
            if get(name) is None and not from_scenario:
                drawn[name] = value
    theta0 = drawn["theta0"] if "theta0" in drawn else angle_or_time(
        "theta0", scenario.theta0 if scenario is not None else None)
    duration = angle_or_time("duration", scenario.duration if scenario is not None else None)
    timeline = scenario.timeline if scenario is not None else None
    if "theta_target" in drawn:
        timeline = single_move(drawn["theta_target"])
    elif get("theta_target") is not None or timeline is None:
        target = angle_or_time("theta_target", None)
        timeline = (single_move(target) if timeline is None else dataclasses.replace(
            timeline, moves=(Move(0.0, target), *timeline.moves[1:])))
    geometry = _geometry(params)
    check_in_stroke(geometry, theta0, where("theta0"))
    for i, move in enumerate(timeline.moves):
        given = i == 0 and get("theta_target") is not None
        check_in_stroke(geometry, move.theta, where("theta_target") if given
                        else f"{where('scenario')} moves[{i}] target")
    rate = params.sim.control_rate
    if duration < 1.0 / rate:
        raise ParameterError(f"{where('duration')} must span at least one control tick "
                         f"({1.0 / rate:g} s), got {duration:g}")
    try:
        timeline.check(duration, rate)
    except ScenarioError as exc:
        raise ParameterError(f"{where('scenario')}: {exc}") from None
    seed = opts.get("sensor_seed")
    if seed is None:
        seed = int(rng.integers(2**31)) if rng is not None else params.sim.seed
    elif isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f"options['sensor_seed'] must be an integer >= 0, got {seed!r}")
    return _Episode(params, preset, theta0, timeline, duration, int(seed))


def _geometry(params: Params):
    from mjflex.hydraulics import CylinderGeometry

    return CylinderGeometry.from_params(params.boom, params.hydraulics)
