"""The cases of the stress suite (:mod:`mjflex.robustness`): the named ones and the seeded ones.

:func:`suite` builds the named cases, fixed numbers (the suite of issue 13, less its ``ei``
class: an EI error is now part of the mismatch). :func:`drawn_suite` draws ``K`` cases per class
of :data:`DRAWN_CLASSES` from a seed (DESIGN "Honest robustness"), each with its own random
generator ``numpy.random.default_rng([seed, class number, k, stream])`` (stream 0: the task,
stream 1: the mismatch), so that a case depends on the seed, its class and its number only:
``--cases 3`` begins with the cases of ``--cases 2``, and ``--no-mismatch`` keeps the tasks.

Mismatch (:data:`~mjflex.robustness_mismatch.MISMATCH`, on by default): the truth of every
``uncertain`` parameter of a drawn case is drawn around the preset's value
(:func:`~mjflex.robustness_mismatch.draw_truth`), while the controller's belief stays at the
preset's value (``RunSpec.preset``: the default belief, DESIGN "Belief and truth").

Named cases keep their own numbers (no mismatch). Every case starts at rest on the MuJoCo plant,
every target at least :data:`EDGE_DEG` inside the stroke ends (``RunSpec.validate`` refuses
closer than 0.5 deg).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from mjflex.params import Params
from mjflex.presets import preset_params
from mjflex.robustness_mismatch import MISMATCH, draw_truth
from mjflex.simulate import RunSpec
from mjflex.timeline import Event, Move, PayloadChange, Timeline, TipForce

__all__ = ["Case", "CLASSES", "DRAWN_CLASSES", "EDGE_DEG", "suite", "drawn_suite",
           "with_controller"]

EDGE_DEG = 0.51  # every start and target this far inside a stroke end [deg] (validate: 0.5)


@dataclass(frozen=True)
class Case:
    """One stress case: its class, a label and the run.

    Attributes
    ----------
    cls : str
        Its class, one of :data:`CLASSES` or :data:`DRAWN_CLASSES`.
    label : str
        What the case is, with its numbers (units in the text), e.g.
        ``"m_p 0 kg, beta_e 1e+09 Pa"``.
    spec : RunSpec
        The run (angles [rad], duration [s], its timeline of moves and events); its
        ``params`` are the truth, its ``preset`` the source of the controller's belief.
    draw : dict or None
        For a drawn case: ``seed`` (the suite's), ``k`` (its number in its class),
        ``entropy`` (what seeded its generators), ``truth`` (the value of every parameter of
        :data:`MISMATCH` in the run, SI), ``mismatch`` (each drawn one's factor over the
        preset's value, payload None: drawn in kg; empty without mismatch) and ``noise_seed``
        (the sensors' seed, drawn with the task). None for a named case.
    """

    cls: str
    label: str
    spec: RunSpec
    draw: dict[str, Any] | None = field(default=None, compare=False)


# --- the named cases -----------------------------------------------------------------------

CLASSES = ("grid", "stroke", "pickup-hold", "drop-hold", "pickup-move", "drop-move",
           "force-step", "force-impulse", "sequence", "noise", "beam-mount", "links", "supply")
"""The classes of the named cases (:func:`suite`), in its order."""


def _deg(x: float) -> float:
    return math.radians(x)


def _case(cls: str, label: str, params: Params, preset: str, controller: str, theta0: float,
          moves: list[tuple[float, float]], events: tuple[Event, ...] = (),
          duration: float = 6.0, draw: dict[str, Any] | None = None) -> Case:
    timeline = Timeline(tuple(Move(at, _deg(th)) for at, th in moves), events)
    spec = RunSpec(params=params, controller=controller, theta0=_deg(theta0),
                   theta_final=_deg(moves[0][1]), duration=duration, timeline=timeline,
                   preset=preset)
    return Case(cls, label, spec, draw)


def suite(preset: str, controller: str = "crane", quick: bool = False,
          options: dict[str, Any] | None = None) -> list[Case]:
    """The named cases on ``preset`` for ``controller`` (``quick``: a few per class;
    ``options`` go to every case's controller).

    Classes (:data:`CLASSES`): ``grid`` (payload 0-600 kg x β_e 1e9-2e9, Table 1's ranges,
    30 -> 60 deg); ``stroke`` (starts anywhere in the stroke, up and down, short and long);
    ``pickup-hold`` / ``drop-hold`` (the payload changes while the boom holds); ``pickup-move``
    / ``drop-move`` (in the middle of a move); ``force-step`` (a held tip force, up, down,
    sideways); ``force-impulse`` (a short hard push); ``sequence`` (three moves up and down);
    ``noise`` (sensor noise and quantisation levels); ``beam-mount`` (the cylinder pinned on
    the flexible boom); ``links`` (5, 20 and 40 links, each at a stable physics step);
    ``supply`` (6-35 MPa). 6 s each (``stroke`` and ``supply`` 8 s, ``sequence`` 12 s).

    Parameters
    ----------
    preset : str
        A preset name (:func:`mjflex.presets.preset_params`), e.g. ``"paper"``,
        ``"realistic"``; each case's parameters are the preset's with the case's changes.
    controller : str
        A name of :data:`~mjflex.registry.CONTROLLERS` (default ``"crane"``).
    quick : bool
        A subset of every class (26 cases instead of 44).
    options : dict, optional
        Controller options for every case.

    Returns
    -------
    list of Case
        Class by class as listed above (the pick-up and drop cases interleaved).

    Examples
    --------
    >>> from collections import Counter
    >>> from mjflex.robustness import suite
    >>> cases = suite("paper")
    >>> len(cases), len(suite("paper", quick=True)), len(suite("paper", "backstepping"))
    (44, 26, 44)
    >>> Counter(c.cls for c in cases)["grid"], cases[0].label
    (12, 'm_p 0 kg, beta_e 1e+09 Pa')
    """
    cases = _suite(preset, controller, quick)
    if options:
        cases = [replace(c, spec=replace(c.spec, options={**options, **c.spec.options}))
                 for c in cases]
    return cases


def _suite(preset: str, controller: str, quick: bool) -> list[Case]:
    base = preset_params(preset)
    c = controller
    cases: list[Case] = []
    add = cases.append
    payloads = (0.0, 600.0) if quick else (0.0, 200.0, 400.0, 600.0)
    betas = (1.0e9, 2.0e9) if quick else (1.0e9, 1.5e9, 2.0e9)
    for m in payloads:
        for b in betas:
            add(_case("grid", f"m_p {m:g} kg, beta_e {b:.2g} Pa",
                      base.replace(payload=m, beta_e=b), preset, c, 30, [(0.0, 60)]))
    moves = ((16, 40), (20, 70), (40, 16), (70, 20), (30, 89), (89, 30), (50, 55), (16, 89))
    for a, b in moves[:4] if quick else moves:
        add(_case("stroke", f"{a} -> {b} deg", base, preset, c, a, [(0.0, b)], duration=8.0))
    for m0, m1, cls in ((0.0, 500.0, "pickup-hold"), (500.0, 0.0, "drop-hold"),
                        (600.0, 0.0, "drop-hold"), (0.0, 600.0, "pickup-hold")):
        if quick and m1 == 600.0 or quick and m0 == 600.0:
            continue
        add(_case(cls, f"hold 45 deg, {m0:g} -> {m1:g} kg at 2 s", base.replace(payload=m0),
                  preset, c, 45, [(0.0, 45)], (PayloadChange(2.0, m1),)))
    for m0, m1, cls in ((400.0, 600.0, "pickup-move"), (400.0, 0.0, "drop-move"),
                        (0.0, 400.0, "pickup-move")):
        add(_case(cls, f"30 -> 60 deg, {m0:g} -> {m1:g} kg at 0.8 s", base.replace(payload=m0),
                  preset, c, 30, [(0.0, 60)], (PayloadChange(0.8, m1),)))
    for f, label in (((0.0, -2000.0), "-2 kN z"), ((0.0, 2000.0), "+2 kN z"),
                     ((1500.0, 0.0), "+1.5 kN x")):
        add(_case("force-step", f"{label} held from 3 s", base, preset, c, 30, [(0.0, 60)],
                  (TipForce(3.0, *f),)))
    for f in (-10000.0, 10000.0):
        add(_case("force-impulse", f"{f / 1e3:+g} kN z for 0.1 s at 3 s", base, preset, c, 30,
                  [(0.0, 60)], (TipForce(3.0, 0.0, f, 0.1),)))
    add(_case("sequence", "30 -> 60 -> 35 -> 70 deg at 0 / 4 / 8 s", base, preset, c, 30,
              [(0.0, 60), (4.0, 35), (8.0, 70)], duration=12.0))
    for level in (1.0, 3.0) if quick else (1.0, 3.0, 5.0):
        add(_case("noise", f"sensor_noise {level:g}, resolution {level:g}",
                  base.replace(sensor_noise=level, sensor_resolution=level, seed=1), preset, c,
                  30, [(0.0, 60)]))
    add(_case("beam-mount", "mount = beam", base.replace(mount="beam"), preset, c, 30,
              [(0.0, 60)]))
    for links, dt in ((5, 1.0e-4), (20, 5.0e-5), (40, 2.5e-5)):
        if quick and links == 40:
            continue
        add(_case("links", f"links {links}, dt {dt:g} s", base.replace(links=links, timestep=dt),
                  preset, c, 30, [(0.0, 60)]))
    for ps in (6e6, 1e7, 1.6e7, 3.5e7):
        if quick and ps in (1e7, 1.6e7):
            continue
        add(_case("supply", f"supply_pressure {ps / 1e6:g} MPa", base.replace(supply_pressure=ps),
                  preset, c, 30, [(0.0, 60)], duration=8.0))
    return cases


# --- the drawn cases -----------------------------------------------------------------------

DRAWN_CLASSES = ("move", "small-move", "end-move", "close-sequence", "load-hold", "load-move",
                 "step-hold", "step-move", "pulse-hold", "pulse-move")
"""The classes :func:`drawn_suite` draws, in its order (their numbers seed the generators:
append new classes at the end). Angles in deg, within [θ_min + :data:`EDGE_DEG`, θ_max −
:data:`EDGE_DEG`]; times on control ticks:

- ``move``: start and target anywhere in the stroke, up or down, at least 5 deg apart; 8 s;
- ``small-move``: a 1-3 deg step up or down from anywhere; 4 s;
- ``end-move``: a move of at least 5 deg ending 0.51-3 deg inside a stroke end (either); 8 s;
- ``close-sequence``: 3 or 4 moves of 3-25 deg each, the next 0.4-1.5 s after the last
  (closer than a settling time); the last one given 6 s;
- ``load-hold``: holding anywhere, the payload becomes 0-600 kg (at least 150 kg away) at
  1-3 s; 4 s after it;
- ``load-move``: the same change at 0.2-1.2 s of a move of at least 10 deg; 8 s;
- ``step-hold`` / ``step-move``: a tip force held from then on, fz ±0.5-2 kN, fx −1-1 kN
  (hold: at 1-3 s, 4 s after it; move: at 0.2-1.2 s, 8 s);
- ``pulse-hold`` / ``pulse-move``: a push of fz ±2-10 kN, fx −2-2 kN for 20-100 ms (at most
  1 kN·s), at the same times.
"""


@dataclass
class _Stroke:
    """The allowed angles [deg] and the control tick [s] of a preset."""

    lo: float
    hi: float
    tick: float

    def angle(self, rng: np.random.Generator, lo: float | None = None,
              hi: float | None = None) -> float:
        a = max(self.lo, lo if lo is not None else self.lo)
        b = min(self.hi, hi if hi is not None else self.hi)
        return min(max(round(float(rng.uniform(a, b)), 2), self.lo), self.hi)

    def time(self, rng: np.random.Generator, lo: float, hi: float) -> float:
        return round(round(float(rng.uniform(lo, hi)) / self.tick) * self.tick, 9)

    def move(self, rng: np.random.Generator, least: float) -> tuple[float, float]:
        """A start and a target at least ``least`` deg apart, up or down at random."""
        while True:
            a, b = self.angle(rng), self.angle(rng)
            if abs(b - a) >= least:
                return a, b

    def step(self, rng: np.random.Generator, at: float, low: float, high: float) -> float:
        """A target ``low``-``high`` deg from ``at``, up or down at random (the other way where
        the stroke ends first)."""
        size = float(rng.uniform(low, high))
        sign = 1.0 if rng.uniform() < 0.5 else -1.0
        target = round(at + sign * size, 2)
        if not self.lo <= target <= self.hi:
            target = round(at - sign * size, 2)
        return min(max(target, self.lo), self.hi)


def _fmt_t(t: float) -> str:
    return f"{t:.3f}".rstrip("0").rstrip(".")


def _new_payload(rng: np.random.Generator, m0: float) -> float:
    while True:
        m1 = float(round(rng.uniform(0.0, 600.0)))
        if abs(m1 - m0) >= 150.0:
            return m1


def _force(rng: np.random.Generator, pulse: bool) -> tuple[float, float, float | None]:
    """(fx, fz [N], duration [s] or None): a held step or a short pulse."""
    sign = 1.0 if rng.uniform() < 0.5 else -1.0
    if pulse:
        fz = sign * round(float(rng.uniform(2.0e3, 1.0e4)), -1)
        fx = round(float(rng.uniform(-2.0e3, 2.0e3)), -1)
        return fx, fz, round(float(rng.uniform(0.02, 0.1)), 3)
    fz = sign * round(float(rng.uniform(500.0, 2000.0)), -1)
    return round(float(rng.uniform(-1000.0, 1000.0)), -1), fz, None


def _force_label(fx: float, fz: float, dur: float | None, at: float) -> str:
    what = f"tip force fx {fx / 1e3:+.2f} kN, fz {fz / 1e3:+.2f} kN"
    return (f"{what} for {dur * 1e3:.0f} ms at {_fmt_t(at)} s" if dur is not None
            else f"{what} held from {_fmt_t(at)} s")


_Draw = Callable[[np.random.Generator, _Stroke, float],
                 tuple[str, float, list[tuple[float, float]], tuple[Event, ...], float]]


def _d_move(rng: np.random.Generator, s: _Stroke, m: float):
    a, b = s.move(rng, 5.0)
    return f"{a:.2f} -> {b:.2f} deg", a, [(0.0, b)], (), 8.0


def _d_small(rng: np.random.Generator, s: _Stroke, m: float):
    a = s.angle(rng)
    b = s.step(rng, a, 1.0, 3.0)
    return f"{a:.2f} -> {b:.2f} deg ({b - a:+.2f})", a, [(0.0, b)], (), 4.0


def _d_end(rng: np.random.Generator, s: _Stroke, m: float):
    inset = float(rng.uniform(EDGE_DEG, 3.0))
    high = rng.uniform() < 0.5
    b = round(s.hi + EDGE_DEG - inset if high else s.lo - EDGE_DEG + inset, 2)
    b = min(max(b, s.lo), s.hi)
    while True:
        a = s.angle(rng)
        if abs(a - b) >= 5.0:
            break
    end = "upper" if high else "lower"
    edge = (s.hi + EDGE_DEG) - b if high else b - (s.lo - EDGE_DEG)
    return f"{a:.2f} -> {b:.2f} deg ({edge:.2f} deg from the {end} end)", a, [(0.0, b)], (), 8.0


def _d_sequence(rng: np.random.Generator, s: _Stroke, m: float):
    n = 3 if rng.uniform() < 0.5 else 4
    a = s.angle(rng)
    moves, prev, at = [], a, 0.0
    for i in range(n):
        if i:
            at = round(at + s.time(rng, 0.4, 1.5), 9)
        prev = s.step(rng, prev, 3.0, 25.0)
        moves.append((at, prev))
    text = f"{a:.2f}" + "".join(f" -> {th:.2f} at {_fmt_t(t)} s" for t, th in moves)
    return f"{text} deg", a, moves, (), round(at + 6.0, 9)


def _event_task(rng: np.random.Generator, s: _Stroke, hold: bool
                ) -> tuple[float, float, float, str]:
    """Start [deg], target [deg], the event's time [s] and the label's head of an event case:
    a hold anywhere in the stroke (the event at 1-3 s) or a move of 10 deg or more (at
    0.2-1.2 s)."""
    if hold:
        a = b = s.angle(rng)
        at = s.time(rng, 1.0, 3.0)
    else:
        a, b = s.move(rng, 10.0)
        at = s.time(rng, 0.2, 1.2)
    return a, b, at, (f"hold {a:.2f} deg" if hold else f"{a:.2f} -> {b:.2f} deg")


def _d_load(hold: bool):
    def draw(rng: np.random.Generator, s: _Stroke, m: float):
        a, b, at, where = _event_task(rng, s, hold)
        m1 = _new_payload(rng, m)
        return (f"{where}, payload {m:g} -> {m1:g} kg at {_fmt_t(at)} s", a, [(0.0, b)],
                (PayloadChange(at, m1),), round(at + 4.0, 9) if hold else 8.0)
    return draw


def _d_force(hold: bool, pulse: bool):
    def draw(rng: np.random.Generator, s: _Stroke, m: float):
        a, b, at, where = _event_task(rng, s, hold)
        fx, fz, dur = _force(rng, pulse)
        return (f"{where}, {_force_label(fx, fz, dur, at)}", a, [(0.0, b)],
                (TipForce(at, fx, fz, dur),), round(at + 4.0, 9) if hold else 8.0)
    return draw


_DRAWERS: dict[str, Any] = {
    "move": _d_move, "small-move": _d_small, "end-move": _d_end,
    "close-sequence": _d_sequence, "load-hold": _d_load(True), "load-move": _d_load(False),
    "step-hold": _d_force(True, False), "step-move": _d_force(False, False),
    "pulse-hold": _d_force(True, True), "pulse-move": _d_force(False, True),
}
assert tuple(_DRAWERS) == DRAWN_CLASSES


def drawn_suite(preset: str, seed: int, cases: int, controller: str = "crane",
                mismatch: bool = True, classes: tuple[str, ...] = DRAWN_CLASSES,
                options: dict[str, Any] | None = None) -> list[Case]:
    """``cases`` cases of every class of ``classes`` drawn from ``seed`` on ``preset``.

    Parameters
    ----------
    preset : str
        A preset name: the truth is drawn around its values, the belief stays at them.
    seed : int
        The suite's seed (>= 0).
    cases : int
        Cases per class (>= 0).
    controller : str
        The controller of every case (default ``"crane"``).
    mismatch : bool
        Draw the truth of every uncertain parameter (:data:`MISMATCH`; default True); False:
        the preset's values, the payload its nominal.
    classes : tuple of str
        A subset of :data:`DRAWN_CLASSES` (default all).
    options : dict, optional
        Controller options for every case.

    Returns
    -------
    list of Case
        Class by class in the order of :data:`DRAWN_CLASSES`, ``cases`` each, every one with
        its ``draw``.

    Examples
    --------
    >>> from mjflex.robustness import drawn_suite
    >>> a = drawn_suite("paper", seed=1, cases=2)
    >>> len(a), a[0].cls, a == drawn_suite("paper", seed=1, cases=2)
    (20, 'move', True)
    >>> a[:1] == drawn_suite("paper", seed=1, cases=1)[:1]      # K + 1 begins with K
    True
    """
    if cases < 0 or seed < 0:
        raise ValueError(f"seed and cases must be >= 0, got seed {seed}, cases {cases}")
    unknown = [c for c in classes if c not in _DRAWERS]
    if unknown:
        raise ValueError(f"unknown drawn class {unknown[0]!r}; known: {', '.join(DRAWN_CLASSES)}")
    base = preset_params(preset)
    h = base.hydraulics
    stroke = _Stroke(math.degrees(h.theta_min) + EDGE_DEG, math.degrees(h.theta_max) - EDGE_DEG,
                     1.0 / base.sim.control_rate)
    out = []
    for cls in classes:
        number = DRAWN_CLASSES.index(cls)
        for k in range(cases):
            entropy = [int(seed), number, k]
            task_rng = np.random.default_rng([*entropy, 0])
            factors: dict[str, float | None] = {}
            params = base
            if mismatch:
                params, _, factors = draw_truth(base, np.random.default_rng([*entropy, 1]))
            params = params.replace(seed=int(task_rng.integers(0, 2**31 - 1)))
            flat = params.flat()
            truth = {name: flat[name] for name in MISMATCH}
            label, theta0, moves, events, duration = _DRAWERS[cls](
                task_rng, stroke, params.boom.payload)
            draw = {"seed": int(seed), "k": k, "entropy": entropy, "truth": truth,
                    "mismatch": factors, "noise_seed": params.sim.seed}
            case = _case(cls, label, params, preset, controller, theta0, moves, events,
                         duration, draw)
            if options:
                case = replace(case, spec=replace(case.spec, options=dict(options)))
            out.append(case)
    return out


def with_controller(cases: list[Case], controller: str) -> list[Case]:
    """The same cases for another controller, their options dropped.

    Parameters
    ----------
    cases : list of Case
        Cases of :func:`suite` or :func:`drawn_suite` (built for any controller).
    controller : str
        A name of :data:`~mjflex.registry.CONTROLLERS`.

    Returns
    -------
    list of Case
        The cases with ``controller`` and no options (the same truth, belief and draws).
    """
    return [replace(c, spec=replace(c.spec, controller=controller, options={})) for c in cases]
