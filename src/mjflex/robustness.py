"""The stress suite (``mjflex robustness``): every class of case a crane controller must survive.

Classes (:func:`suite` builds them on one preset; ``mjflex robustness`` runs both, ``paper``
and ``realistic``, by default):

- ``grid``: payload 0-600 kg x β_e 1e9-2e9 (Table 1's ranges), 30 -> 60 deg;
- ``stroke``: starts anywhere in the stroke, up and down, short and long moves;
- ``pickup-hold`` / ``drop-hold``: the payload changes while the boom holds still;
- ``pickup-move`` / ``drop-move``: it changes in the middle of a move;
- ``force-step``: a held tip force (up, down, sideways); ``force-impulse``: a short hard push;
- ``sequence``: three moves up and down, each given at its time;
- ``noise``: sensor noise and quantisation levels;
- ``ei``: the controller believes an EI off by ±5 %;
- ``beam-mount``: the cylinder pinned on the flexible boom;
- ``links``: chains of 5, 20 and 40 links (each at a stable physics step);
- ``supply``: supply pressures 6-35 MPa.

Every case starts at rest on the MuJoCo plant (``RunSpec``'s default) and runs 6 s (``stroke``
and ``supply``: 8 s; ``sequence``: 12 s). :func:`suite` gives 46 cases per preset for the crane
controller (28 with ``quick``), 44 (26) for a controller without ``ei_scale``.

The pass criteria: a case passes (:func:`judge`) when the run never touches a stroke end, its
status is ``settled``, its final error is at most 0.1 deg, every move segment settles within
its limit (1.3 x ``min_move_time_s`` + 0.5 s on ``realistic``; the same but at least 1.5 s on
``paper``, whose grid target is 1.5 s), the boom is back inside its band within 1.5 s of every
payload change or force event, and, with sensor noise on, the spool makes at most 3
significant reversals per second (increments of at least 10 % of the peak spool). These are
issue 13's targets; the numbers are in :data:`LIMITS`. In detail, all of:

1. ``end_stop_time_s`` == 0 (no time on an end stop);
2. ``status`` is ``settled`` (not diverged, no end stop, every segment settled:
   :func:`mjflex.metrics.run_status`);
3. |``final_error_deg``| <= ``LIMITS["final_error_deg"]`` (0.1 deg, against the last target);
4. every segment with a step (a hold, 0 deg, is judged by 5. only) settles within
   ``settle_factor`` x t_open + ``settle_offset_s`` (1.3 x t_open + 0.5 s), on ``paper`` at
   least ``paper_settle_floor_s`` (1.5 s); t_open is the time the fully open valve takes
   over the segment's move from rest (:func:`mjflex.simulate.fully_open_move_time`: the run's
   ``min_move_time_s`` for the first segment, a side run from the previous target for the
   others); a segment with no such time fails;
5. after each payload change and tip force (its start and, for a pulse, its end) the boom is
   back in its segment's band for good within ``recovery_s`` (1.5 s); an event that comes
   before its segment first entered the band (during a move) is covered by 4. instead;
6. only where ``params.sim.sensor_noise`` > 0: ``significant_spool_cmd_reversals_per_s`` <=
   ``significant_reversals_per_s`` (3 per second; reversals of the spool command counted over
   increments of at least 10 % of its peak).

A run that could not be set up or run fails with its error as the reason.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from mjflex.params import Params
from mjflex.presets import preset_params
from mjflex.registry import controller_entry
from mjflex.simulate import RunResult, RunSpec
from mjflex.timeline import Move, PayloadChange, Timeline, TipForce

__all__ = ["Case", "LIMITS", "CLASSES", "suite", "judge", "run_suite", "summarize", "table",
           "with_controller"]

LIMITS = {
    "final_error_deg": 0.1,
    "settle_factor": 1.3,  # x min_move_time_s
    "settle_offset_s": 0.5,
    "paper_settle_floor_s": 1.5,
    "recovery_s": 1.5,
    "significant_reversals_per_s": 3.0,
}


@dataclass(frozen=True)
class Case:
    """One stress case: its class, a label and the run.

    Attributes
    ----------
    cls : str
        Its class, one of :data:`CLASSES`.
    label : str
        What the case is, with its numbers (units in the text), e.g.
        ``"m_p 0 kg, beta_e 1e+09 Pa"``.
    spec : RunSpec
        The run (angles [rad], duration [s], its timeline of moves and events).
    """

    cls: str
    label: str
    spec: RunSpec


def _deg(x: float) -> float:
    return math.radians(x)


def _case(cls: str, label: str, params: Params, preset: str, controller: str, theta0: float,
          moves: list[tuple[float, float]], events: tuple = (), duration: float = 6.0,
          options: dict[str, Any] | None = None) -> Case:
    timeline = Timeline(tuple(Move(at, _deg(th)) for at, th in moves), events)
    spec = RunSpec(params=params, controller=controller, theta0=_deg(theta0),
                   theta_final=_deg(moves[0][1]), duration=duration, timeline=timeline,
                   preset=preset, options=dict(options or {}))
    return Case(cls, label, spec)


def suite(preset: str, controller: str = "crane", quick: bool = False,
          options: dict[str, Any] | None = None) -> list[Case]:
    """Every case of the suite on ``preset`` for ``controller`` (``quick``: a few per class;
    ``options`` go to every case's controller).

    Parameters
    ----------
    preset : str
        A preset name (:func:`mjflex.presets.preset_params`), e.g. ``"paper"``,
        ``"realistic"``; each case's parameters are the preset's with the case's changes.
    controller : str
        A name of :data:`~mjflex.registry.CONTROLLERS` (default ``"crane"``); the ``ei``
        class only for a controller that takes ``ei_scale``.
    quick : bool
        A subset of every class (28 cases for the crane instead of 46).
    options : dict, optional
        Controller options for every case; a case's own options (the ``ei`` class's
        ``ei_scale``) win.

    Returns
    -------
    list of Case
        Class by class as listed in the module docstring (the pick-up and drop cases
        interleaved).

    Examples
    --------
    >>> from collections import Counter
    >>> from mjflex.robustness import suite
    >>> cases = suite("paper")
    >>> len(cases), len(suite("paper", quick=True)), len(suite("paper", "backstepping"))
    (46, 28, 44)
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
    if controller_entry(controller).ei_scale:
        for scale in (0.95, 1.05):
            add(_case("ei", f"controller believes EI x {scale:g}", base, preset, c, 30,
                      [(0.0, 60)], options={"ei_scale": scale}))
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


CLASSES = ("grid", "stroke", "pickup-hold", "drop-hold", "pickup-move", "drop-move",
           "force-step", "force-impulse", "sequence", "noise", "ei", "beam-mount", "links",
           "supply")


def _recovery(result: RunResult) -> float | None:
    """Longest time [s] from a payload change or force event (its start and, for a pulse, its
    end) to being back inside the band for good, within the event's segment; None if never.
    An event during a move (before its segment first entered its band) is judged by the
    segment's settling limit instead: the boom was not in a band to come back to."""
    from mjflex.metrics import _first_settled

    m, timeline, traj = result.metrics, result.spec.moves(), result.trajectory
    worst = 0.0
    segs = m["segments"]
    for event in timeline.events:
        times = [event.at] + ([event.end] if isinstance(event, TipForce)
                              and math.isfinite(event.end) else [])
        for t_event in times:
            i, seg = max(((k, s) for k, s in enumerate(segs) if s["start_s"] <= t_event + 1e-12),
                         key=lambda ks: ks[1]["start_s"])
            end = segs[i + 1]["start_s"] if i + 1 < len(segs) else math.inf
            sel = (traj.t >= seg["start_s"]) & (traj.t < end)
            inside = abs(traj.theta[sel] - timeline.moves[i].theta) <= math.radians(
                seg["band_deg"])
            first = _first_settled(traj.t[sel], inside, 0.0)
            if first is None or traj.t[sel][first] > t_event:
                continue  # during the move
            if seg["settling_time_s"] is None:
                return None
            worst = max(worst, seg["start_s"] + seg["settling_time_s"] - t_event)
    return worst


def judge(case: Case, result: RunResult | str) -> dict[str, Any]:
    """The case's verdict and the numbers behind it (see the module docstring).

    Parameters
    ----------
    case : Case
        The case (its spec sets the preset's settling floor, the moves and events judged and
        whether sensor noise is on).
    result : RunResult or str
        Its run, or the text of the error that stopped it (the case then fails with it).

    Returns
    -------
    dict
        ``class``, ``label``, ``pass`` (bool) and ``why`` (every failed criterion, ``"; "``
        separated, empty on a pass); for a run also ``settling_time_s`` (the longest segment
        settling [s], None if no segment with a step settled), ``settle_ratio`` (the worst
        settling over its limit, inf if a segment never settles), ``final_error_deg`` [deg],
        ``max_deviation_deg`` (the largest deviation after first settling over the segments
        that settled [deg]; None if none did),
        ``recovery_s`` (the longest time back into the band after an event [s], inf if never),
        ``significant_reversals_per_s`` and ``spool_cmd_reversals_per_s`` [1/s],
        ``min_move_time_s`` [s] (the fully open valve's time the first moving segment was
        judged against: the run's, or a side run's where the run reports none; None for a
        run of holds only) and ``status``.

    Examples
    --------
    The first grid case (0 kg, β_e 1e9 Pa, 30 -> 60 deg) on the analytic arm for 2 s:

    >>> from dataclasses import replace
    >>> from mjflex.robustness import judge, suite
    >>> from mjflex.simulate import run
    >>> case = suite("paper")[0]
    >>> case = replace(case, spec=replace(case.spec, plant="analytic", duration=2.0))
    >>> verdict = judge(case, run(case.spec))
    >>> verdict["pass"], verdict["status"], round(verdict["settle_ratio"], 1)
    (True, 'settled', 0.4)
    >>> judge(case, "SimulationError: diverged")["why"]
    'SimulationError: diverged'
    """
    if isinstance(result, str):
        return {"class": case.cls, "label": case.label, "pass": False, "why": result}
    m = result.metrics
    spec = case.spec
    why = []
    if m["end_stop_time_s"] > 0.0:
        why.append(f"on an end stop {m['end_stop_time_s']:.2f} s")
    if m["status"] != "settled":
        why.append(f"status {m['status']}")
    if abs(m["final_error_deg"]) > LIMITS["final_error_deg"]:
        why.append(f"final error {m['final_error_deg']:+.3f} deg")
    mmt = m.get("min_move_time_s")
    judged_mmt = None  # the first moving segment's reference, as judged
    worst_ratio = 0.0
    settle_worst = None
    for i, seg in enumerate(m["segments"]):
        if seg["step_deg"] == 0.0:
            continue  # a hold: judged by its recovery after the events
        target = spec.moves().moves[i].theta
        prev = spec.theta0 if i == 0 else spec.moves().moves[i - 1].theta
        seg_mmt = mmt if i == 0 else None
        if seg_mmt is None:
            from mjflex.move_time import fully_open_move_time

            seg_mmt = fully_open_move_time(spec.params, spec.plant, prev, target, spec.duration)
        if seg_mmt is None:
            why.append(f"segment {i}: no fully open reference (fully_open_move_time)")
            continue
        if judged_mmt is None:
            judged_mmt = seg_mmt
        limit = LIMITS["settle_factor"] * seg_mmt + LIMITS["settle_offset_s"]
        if spec.preset == "paper":
            limit = max(limit, LIMITS["paper_settle_floor_s"])
        ts = seg["settling_time_s"]
        if ts is None:
            why.append(f"segment {i} never settles (limit {limit:.2f} s)")
            worst_ratio = math.inf
        elif ts > limit:
            why.append(f"segment {i} settles in {ts:.2f} s > {limit:.2f} s")
        if ts is not None:
            settle_worst = max(settle_worst or 0.0, ts)
            worst_ratio = max(worst_ratio, ts / limit)
    recovery = _recovery(result) if spec.moves().events else 0.0
    if recovery is None:
        why.append("never back in the band after an event")
    elif recovery > LIMITS["recovery_s"]:
        why.append(f"back in the band {recovery:.2f} s after an event > {LIMITS['recovery_s']} s")
    noisy = spec.params.sim.sensor_noise > 0.0
    sig = m["significant_spool_cmd_reversals_per_s"]
    if noisy and sig > LIMITS["significant_reversals_per_s"]:
        why.append(f"{sig:.1f} significant spool command reversals/s")
    # after first settling; a segment that never settled has none (its failure is in ``why``)
    deviations = [s["max_deviation_deg"] for s in m["segments"]
                  if s["max_deviation_deg"] is not None]
    deviation = max(deviations) if deviations else None
    return {"class": case.cls, "label": case.label, "pass": not why, "why": "; ".join(why),
            "settling_time_s": settle_worst, "settle_ratio": worst_ratio,
            "final_error_deg": m["final_error_deg"], "max_deviation_deg": deviation,
            "recovery_s": math.inf if recovery is None else recovery,
            "significant_reversals_per_s": sig,
            "spool_cmd_reversals_per_s": m["spool_cmd_reversals_per_s"],
            "min_move_time_s": judged_mmt, "status": m["status"]}


def run_suite(cases: list[Case], workers: int = 1,
              progress: Callable[[int, Any], None] | None = None) -> list[dict[str, Any]]:
    """Run and judge every case (in lockstep batches on ``workers`` cores).

    Parameters
    ----------
    cases : list of Case
        The cases (:func:`suite`, :func:`with_controller`).
    workers : int
        Cores for the runs (:func:`mjflex.sweep.engines.run_many`; default 1: one after
        another in this thread).
    progress : callable, optional
        ``progress(index, result)`` as each run finishes (``result`` a
        :class:`~mjflex.simulate.RunResult` or the text of its error).

    Returns
    -------
    list of dict
        :func:`judge`'s verdict of each case, in the order of ``cases``; a case whose run
        raised fails with the error's text, the others still run.
    """
    from mjflex.sweep.engines import run_many
    from mjflex.sweep.points import run_guarded

    results = run_many([c.spec for c in cases], workers=workers, fn=run_guarded,
                       on_result=progress)
    return [judge(c, r) for c, r in zip(cases, results, strict=True)]


def summarize(verdicts: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per class: cases, passed, worst settling ratio (settling / its limit), worst |final
    error|, worst deviation after first settling, worst recovery, worst significant reversals.

    Parameters
    ----------
    verdicts : list of dict
        :func:`judge`'s verdicts (:func:`run_suite`).

    Returns
    -------
    list of dict
        One row per class present, in the order of :data:`CLASSES`: ``class``, ``cases``,
        ``passed``, and the largest magnitude over the class's cases of each number (None if
        no case has it): ``worst_settle_ratio`` [-], ``worst_settling_s`` [s],
        ``worst_final_error_deg`` [deg], ``worst_deviation_deg`` [deg], ``worst_recovery_s``
        [s] and ``worst_significant_reversals`` [1/s].
    """
    rows = []
    for cls in CLASSES:
        vs = [v for v in verdicts if v["class"] == cls]
        if not vs:
            continue
        def worst(key: str, vs: list = vs) -> float | None:
            vals = [abs(v[key]) for v in vs if v.get(key) is not None]
            return max(vals) if vals else None
        rows.append({"class": cls, "cases": len(vs), "passed": sum(v["pass"] for v in vs),
                     "worst_settle_ratio": worst("settle_ratio"),
                     "worst_settling_s": worst("settling_time_s"),
                     "worst_final_error_deg": worst("final_error_deg"),
                     "worst_deviation_deg": worst("max_deviation_deg"),
                     "worst_recovery_s": worst("recovery_s"),
                     "worst_significant_reversals": worst("significant_reversals_per_s")})
    return rows


def table(rows: list[dict[str, Any]], title: str) -> str:
    """A Markdown table of :func:`summarize`'s rows.

    Parameters
    ----------
    rows : list of dict
        :func:`summarize`'s rows.
    title : str
        The heading (``### title``).

    Returns
    -------
    str
        The heading, one line per class (settling [s] with its ratio to the limit, final
        error and deviation [deg], recovery [s], significant reversals [1/s]; ``-`` for a
        missing number, ``never`` for an infinite one) and a last line of the cases passed.

    Examples
    --------
    >>> from mjflex.robustness import judge, suite, summarize, table
    >>> cases = suite("paper", quick=True)
    >>> rows = summarize([judge(c, "not run") for c in cases])
    >>> rows[0]["class"], rows[0]["cases"], rows[0]["passed"]
    ('grid', 4, 0)
    >>> print(table(rows, "not run").splitlines()[-1])
    0/28 cases pass (0 %).
    """
    def f(v: float | None, fmt: str) -> str:
        return "-" if v is None else ("never" if v == math.inf else format(v, fmt))
    out = [f"### {title}", "",
           "| class | pass | worst settling [s] (x limit) | worst final error [deg] | "
           "worst deviation [deg] | worst recovery [s] | worst sig. reversals [1/s] |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['class']} | {r['passed']}/{r['cases']} | "
                   f"{f(r['worst_settling_s'], '.2f')} ({f(r['worst_settle_ratio'], '.2f')}) | "
                   f"{f(r['worst_final_error_deg'], '.3f')} | "
                   f"{f(r['worst_deviation_deg'], '.2f')} | {f(r['worst_recovery_s'], '.2f')} | "
                   f"{f(r['worst_significant_reversals'], '.1f')} |")
    total = sum(r["cases"] for r in rows)
    passed = sum(r["passed"] for r in rows)
    out += ["", f"{passed}/{total} cases pass ({100 * passed / max(total, 1):.0f} %)."]
    return "\n".join(out)


def with_controller(cases: list[Case], controller: str) -> list[Case]:
    """The same cases for another controller, their options dropped (the ``ei`` class only
    for a controller that takes ``ei_scale``, with it: :data:`mjflex.registry.CONTROLLERS`).

    Parameters
    ----------
    cases : list of Case
        Cases of :func:`suite` (built for any controller).
    controller : str
        A name of :data:`~mjflex.registry.CONTROLLERS`.

    Returns
    -------
    list of Case
        The cases with ``controller`` and no options, but the ``ei`` cases, which keep their
        ``ei_scale`` and are left out for a controller that does not take it (46 crane cases
        give 44 for ``backstepping``).
    """
    takes_ei = controller_entry(controller).ei_scale
    return [replace(c, spec=replace(c.spec, controller=controller,
                                    options=dict(c.spec.options) if c.cls == "ei" else {}))
            for c in cases if takes_ei or c.cls != "ei"]
