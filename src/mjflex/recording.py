"""rerun recordings of rollouts: time series under ``plots/``, the bending boom under ``world/``.

Everything is sent columnar (``send_columns``): one call per entity for the whole run, so logging
costs a fraction of the rollout. The plots use the units of the figures and the summary (a
display edge, like the CLI): angles in degrees, torques in kN·m, pressures in MPa, the spool in
mm, the tip deflection in m.

    from mjflex.recording import save_recording
    save_recording(result.trajectory, "run.rrd")

Entities: ``plots/theta`` (θ, the active target and its settling band, deg), ``plots/payload``
(kg), ``events`` (moves and events as a text log), ``plots/tip_deflection`` (m),
``plots/spool`` (the valve's actual spool x_v and the command, mm), ``plots/torque`` (T_f and,
for the hybrid controller, T_v; kN·m), ``plots/pressure`` (P1, P2; MPa), ``plots/sliding/s``
and ``plots/backstepping/z`` (kN·m) when the controller has them; ``world/boom`` (centre line),
``world/cylinder``, ``world/payload`` (a sphere at the tip), ``world/pivot`` at the decimated
frame rate, and ``world/workspace``: a static box around everything the 3-D view draws over the
whole run. Timeline: ``sim_time``. The default blueprint (:func:`blueprint_for`) puts the 3-D
view, its eye framing that box, and the moves and events beside the plots.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from mjflex.metrics import segment_band
from mjflex.rollout import Trajectory

__all__ = ["blueprint", "blueprint_for", "log_trajectory", "log_runs", "save_recording",
           "has_display", "target_band", "workspace_bounds", "entity_name", "display_label",
           "PAYLOAD_RADIUS", "UNITS"]

_BLUE, _ORANGE, _GREY = [31, 119, 180], [255, 127, 14], [120, 120, 120]
_BAND = [170, 170, 170]
# one colour per run when several share a recording (matplotlib's tab10, as the figures)
_RUNS = [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189],
         [140, 86, 75], [227, 119, 194], [127, 127, 127], [188, 189, 34], [23, 190, 207]]
PAYLOAD_RADIUS = 0.3  # m: the payload's sphere in the 3-D view (a marker, not its size)
# display unit of each plot: scale from SI and the unit's name (the figures use the same)
UNITS = {"theta": (180.0 / math.pi, "deg"), "tip_deflection": (1.0, "m"),
         "torque": (1e-3, "kN·m"), "spool": (1e3, "mm"), "pressure": (1e-6, "MPa"),
         "payload": (1.0, "kg"), "z": (1e-3, "kN·m")}


def target_band(traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """The active target θ_d [rad] and its settling band's half-width [rad] at every sample.

    The band is :func:`mjflex.metrics.segment_band` of the segment the sample is in: 2 % of the
    step to its target, and for a hold (no step) :data:`mjflex.metrics.HOLD_BAND` (0.2 deg).
    """
    t = np.asarray(traj.t, dtype=float)
    moves = ([(m.at, m.theta) for m in traj.timeline.moves] if traj.timeline is not None
             else [(0.0, traj.theta_final)])
    target, half = np.empty_like(t), np.empty_like(t)
    prev = traj.theta0
    for i, (start, theta) in enumerate(moves):
        sel = t >= start - 1e-12
        if i + 1 < len(moves):
            sel &= t < moves[i + 1][0] - 1e-12
        target[sel], half[sel] = theta, segment_band(theta - prev)
        prev = theta
    return target, half


def entity_name(label: str) -> str:
    """``label`` as one entity-path part: every character but letters and digits -> ``_``."""
    return "".join(ch if ch.isalnum() else "_" for ch in label).strip("_")


def display_label(label: str) -> str:
    """A run's label in words: ``grid m_p 0 beta 1e+09 / mujoco`` -> ``grid payload 0 kg,
    β_e 1 GPa / mujoco`` (plots, legends and figures show no code names)."""
    words = label.split()
    out: list[str] = []
    i = 0
    while i < len(words):
        w = words[i]
        if w == "m_p" and i + 1 < len(words):
            out.append(f"payload {words[i + 1]} kg")
            i += 2
            continue
        if w in ("beta", "beta_e") and i + 1 < len(words):
            if out and not out[-1].endswith(","):
                out[-1] += ","
            try:
                out.append(f"β_e {float(words[i + 1]) / 1e9:g} GPa")
            except ValueError:
                out.append(f"β_e {words[i + 1]}")
            i += 2
            continue
        out.append(w)
        i += 1
    return " ".join(out)


def workspace_bounds(trajs: Sequence[Trajectory]) -> tuple[np.ndarray, np.ndarray] | None:
    """Corners (min, max) [m] of everything the 3-D view draws over the whole of ``trajs``:
    pivot, cylinder, every boom frame and the payload's sphere; ``None`` without frames."""
    pts = []
    for traj in trajs:
        frames = traj.meta.get("frames")
        if not frames or len(frames["t"]) == 0:
            continue
        pts += [np.asarray(frames["boom"], float).reshape(-1, 3),
                np.asarray(frames["pin"], float).reshape(-1, 3),
                np.asarray(frames["base"], float).reshape(-1, 3), np.zeros((1, 3))]
    if not pts:
        return None
    allp = np.concatenate(pts)
    allp = allp[np.all(np.isfinite(allp), axis=1)]
    if not allp.size:
        return None
    pad = PAYLOAD_RADIUS + 0.2
    return allp.min(axis=0) - pad, allp.max(axis=0) + pad


def _eye(bounds: tuple[np.ndarray, np.ndarray]) -> rrb.EyeControls3D:
    """An orbit eye in front of the boom's plane (x-z, z up), slightly above and to the side,
    far enough back that the whole box fits a landscape view with some margin."""
    lo, hi = (np.asarray(b, float) for b in bounds)
    centre, size = (lo + hi) / 2, hi - lo
    direction = np.array([0.35, -1.0, 0.3])
    direction /= np.linalg.norm(direction)
    tan_half = math.tan(math.radians(55.0) / 2)  # the viewer's vertical field of view
    # the view is about as wide as tall in the default layout: fit both extents vertically
    extent = max(size[0], size[2], size[1]) / 2
    distance = 1.25 * extent / tan_half + size[1] / 2
    return rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, position=centre + distance * direction,
                             look_target=centre, eye_up=(0.0, 0.0, 1.0))


def blueprint(has_s: bool = True, has_z: bool = True,
              bounds: tuple[np.ndarray, np.ndarray] | None = None,
              runs: int = 1) -> rrb.Blueprint:
    """The 3-D view of the boom over the moves and events on the left; on the right the joint
    angle, then the other time series in two columns. With ``bounds`` (:func:`workspace_bounds`)
    the 3-D view's eye is set to frame them. With several ``runs`` overlaid only the joint
    angle's plot has a legend (the runs' colours are the same in every plot; a second series of
    a run, T_v or P2, is drawn lighter)."""
    many = runs > 1
    legend = rrb.PlotLegend(visible=not many)
    two = " (T_f dark, T_v light)" if many else ""
    plots = [rrb.TimeSeriesView(origin="/plots/tip_deflection", name="tip deflection w(l) [m]",
                                plot_legend=legend),
             rrb.TimeSeriesView(origin="/plots/torque", name=f"torque [kN·m]{two}",
                                plot_legend=legend),
             rrb.TimeSeriesView(origin="/plots/spool", name="spool x_v [mm]", plot_legend=legend),
             rrb.TimeSeriesView(origin="/plots/pressure",
                                name="chamber pressures [MPa]"
                                + (" (P1 dark, P2 light)" if many else ""),
                                plot_legend=legend),
             rrb.TimeSeriesView(origin="/plots/payload", name="payload [kg]", plot_legend=legend)]
    if has_s:
        plots.append(rrb.TimeSeriesView(origin="/plots/sliding", name="sliding variable s",
                                        plot_legend=legend))
    if has_z:
        plots.append(rrb.TimeSeriesView(origin="/plots/backstepping",
                                        name="z = T_f − T_v [kN·m]", plot_legend=legend))
    theta = rrb.TimeSeriesView(origin="/plots/theta", name="joint angle θ [deg]",
                               plot_legend=rrb.Corner2D.RightBottom)
    view = rrb.Spatial3DView(origin="/world", name="boom, cylinder and payload",
                             eye_controls=None if bounds is None else _eye(bounds))
    left = rrb.Vertical(view, rrb.TextLogView(origin="/events", name="moves and events"),
                        row_shares=[4, 1])
    rows = math.ceil(len(plots) / 2)
    right = rrb.Vertical(theta, rrb.Grid(*plots, grid_columns=2), row_shares=[2, rows])
    return rrb.Blueprint(rrb.Horizontal(left, right, column_shares=[1, 1]),
                         collapse_panels=True)


def blueprint_for(trajs: Sequence[Trajectory]) -> rrb.Blueprint:
    """:func:`blueprint` for a recording of ``trajs``: their plots, their workspace framed."""
    return blueprint(any("s" in t.extra for t in trajs), any("z" in t.extra for t in trajs),
                     workspace_bounds(trajs), runs=len(trajs))


def _series(rec: rr.RecordingStream, path: str, t: np.ndarray, values: np.ndarray,
            names: list[str], colors: list[list[int]], widths: list[float] | None = None) -> None:
    """Send one or several series sharing an entity, styled with names and colours."""
    values = np.asarray(values, dtype=float)
    if values.ndim == 1:
        values = values[:, None]
    keep = np.all(np.isfinite(values), axis=1)
    t, values = t[keep], values[keep]
    rec.log(path, rr.SeriesLines(names=names, colors=colors[: len(names)],
                                 widths=widths or [1.5] * len(names)), static=True)
    cols = rr.Scalars.columns(scalars=values.ravel())
    if values.shape[1] > 1:
        cols = cols.partition([values.shape[1]] * len(t))
    rec.send_columns(path, indexes=[rr.TimeColumn("sim_time", duration=t)], columns=cols)


def _lighter(color: list[int], f: float = 0.5) -> list[int]:
    return [int(c + (255 - c) * f) for c in color]


def log_trajectory(rec: rr.RecordingStream, traj: Trajectory, label: str | None = None,
                   index: int = 0, reference: bool = True, name: str | None = None,
                   workspace: bool = True) -> None:
    """Log every series and the 3-D frames of ``traj`` to ``rec``.

    With ``label`` (several runs in one recording) each entity gets :func:`entity_name` of the
    label as a child: ``plots/theta/<label>``, ``world/<label>/boom``, ...; the views then
    overlay the runs, each in its own colour (``index``: the run's number) and its series named
    after the label (:func:`display_label`, or ``name``). ``reference=False`` leaves out the
    target and its band, ``workspace=False`` the workspace box (:func:`log_runs` logs them once
    for all runs).
    """
    part = entity_name(label) if label else None

    def at(path: str) -> str:
        return f"{path}/{part}" if part else path

    if label:
        run = _RUNS[index % len(_RUNS)]
        first, second = run, _lighter(run)
        shown = name or display_label(label)
        name = shown + ": "
    else:
        first, second, name, shown = _BLUE, _ORANGE, "", "θ"
    t = traj.t
    deg, _ = UNITS["theta"]
    if reference:
        target, half = _reference(traj)
        _series(rec, at("plots/theta"), t,
                np.column_stack([traj.theta, target, target - half, target + half]) * deg,
                [f"{name}θ", f"{name}target", f"{name}band −", f"{name}band +"],
                [first, _GREY, _BAND, _BAND], [1.5, 1.0, 0.7, 0.7])
    else:
        _series(rec, at("plots/theta"), t, traj.theta * deg, [shown], [first])
    if "payload" in traj.extra:
        _series(rec, at("plots/payload"), t, traj.extra["payload"], [f"{name}payload"],
                [first if label else _GREY])
    _log_events(rec, traj, at("events"))
    _series(rec, at("plots/tip_deflection"), t, traj.tip_deflection * UNITS["tip_deflection"][0],
            [f"{name}w(l)"], [first])
    if "spool_cmd" in traj.extra:  # the valve's actual spool and the controller's command
        _series(rec, at("plots/spool"), t,
                np.column_stack([traj.spool, traj.extra["spool_cmd"]]) * UNITS["spool"][0],
                [f"{name}x_v", f"{name}x_v command"], [first, second], [1.5, 0.7])
    else:
        _series(rec, at("plots/spool"), t, traj.spool * UNITS["spool"][0], [f"{name}x_v"],
                [first])
    kn = UNITS["torque"][0]
    if "T_v" in traj.extra:
        _series(rec, at("plots/torque"), t,
                np.column_stack([traj.torque, traj.extra["T_v"]]) * kn,
                [f"{name}T_f", f"{name}T_v"], [first, second])
    else:
        _series(rec, at("plots/torque"), t, traj.torque * kn, [f"{name}T_f"], [first])
    _series(rec, at("plots/pressure"), t,
            np.column_stack([traj.p1, traj.p2]) * UNITS["pressure"][0],
            [f"{name}P1", f"{name}P2"], [first, second])
    if "s" in traj.extra:
        _series(rec, at("plots/sliding/s"), t, traj.extra["s"], [f"{name}s"], [first])
    if "z" in traj.extra:
        _series(rec, at("plots/backstepping/z"), t, traj.extra["z"] * UNITS["z"][0],
                [f"{name}z"], [first])
    _log_world(rec, traj, f"world/{part}" if part else "world",
               boom_color=run if label else [230, 150, 30], workspace=workspace)


def _reference(traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """The target the controller was told (``theta_target``) and its band, [rad]."""
    target, half = target_band(traj)
    if "theta_target" in traj.extra:
        target = np.asarray(traj.extra["theta_target"], float)
    return target, half


def log_runs(rec: rr.RecordingStream, runs: Sequence[tuple[str, Trajectory]]) -> None:
    """Log several labelled runs into one recording (:func:`log_trajectory` with each label and
    its own colour, named by what tells it from the others: the words every label shares at
    its start or end are left out). One box, ``world/workspace``, spans all of them; runs that
    share their timing, target and band show them once, under ``plots/theta/reference`` (the
    recording's default blueprint: :func:`blueprint_for`)."""
    refs = [(traj.t, *_reference(traj)) for _, traj in runs]
    shared = len(runs) > 1 and all(
        r[0].shape == refs[0][0].shape
        and all(np.allclose(a, b, rtol=1e-9, atol=1e-12) for a, b in zip(r, refs[0], strict=True))
        for r in refs[1:])
    if shared:
        t, target, half = refs[0]
        _series(rec, "plots/theta/reference", t,
                np.degrees(np.column_stack([target, target - half, target + half])),
                ["target", "band −", "band +"], [_GREY, _BAND, _BAND], [1.0, 0.7, 0.7])
    names = _distinct([label for label, _ in runs])
    for i, ((label, traj), name) in enumerate(zip(runs, names, strict=True)):
        log_trajectory(rec, traj, label=label, index=i, reference=not shared, name=name,
                       workspace=False)
    _log_workspace(rec, "world/workspace", [traj for _, traj in runs])


def _distinct(labels: list[str]) -> list[str]:
    """Display names of several runs' ``labels`` without what all of them share: a plant
    suffix (``/ mujoco``) and a scenario word before the payload (``grid m_p ...``)."""
    original = list(labels)
    if len(labels) < 2:
        return [display_label(label) for label in labels]
    parts = [label.rpartition(" / ") for label in labels]
    if all(sep for _, sep, _ in parts) and len({plant for _, _, plant in parts}) == 1:
        labels = [head for head, _, _ in parts]
    words = [label.split() for label in labels]
    if (all(len(w) > 2 and w[1] == "m_p" for w in words)
            and len({w[0] for w in words}) == 1):
        labels = [" ".join(w[1:]) for w in words]
    names = [display_label(label) for label in labels]
    return names if len(set(names)) == len(names) else [display_label(lb) for lb in original]


def _log_events(rec: rr.RecordingStream, traj: Trajectory, path: str) -> None:
    """Moves and events as a text log on the timeline (the controller is told the moves)."""
    timeline = traj.timeline
    if timeline is None:
        return
    for i, move in enumerate(timeline.moves):
        rec.set_time("sim_time", duration=move.at)
        rec.log(path, rr.TextLog(f"move {i}: target {math.degrees(move.theta):g} deg",
                                 level="INFO"))
    for event in timeline.events:
        rec.set_time("sim_time", duration=event.at)
        if hasattr(event, "payload"):
            text = f"event: payload -> {event.payload:g} kg"
        else:
            lasting = "held" if event.duration is None else f"for {event.duration:g} s"
            text = f"event: tip force ({event.fx:g}, {event.fz:g}) N {lasting}"
        rec.log(path, rr.TextLog(text, level="WARN"))
    if traj.failure:
        rec.set_time("sim_time", duration=float(traj.t[-1]))
        rec.log(path, rr.TextLog(f"run stopped: {traj.failure}", level="ERROR"))
    rec.reset_time()


def _log_workspace(rec: rr.RecordingStream, path: str, trajs: Sequence[Trajectory]) -> None:
    """The static box around everything drawn over the run(s): the viewer's own framing
    (double-click, reset) covers the whole run too."""
    bounds = workspace_bounds(trajs)
    if bounds is not None:
        lo, hi = bounds
        rec.log(path, rr.Boxes3D(mins=[lo], sizes=[hi - lo], colors=[[150, 150, 150]], radii=0.01,
                                 fill_mode="majorwireframe"), static=True)


def _log_world(rec: rr.RecordingStream, traj: Trajectory, root: str,
               boom_color: list[int], workspace: bool = True) -> None:
    frames = traj.meta.get("frames")
    if not frames or len(frames["t"]) == 0:
        return
    ft = frames["t"]
    boom, pin, base = frames["boom"], frames["pin"], frames["base"]
    n = len(ft)
    index = [rr.TimeColumn("sim_time", duration=ft)]
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    if workspace:
        _log_workspace(rec, f"{root}/workspace", [traj])
    rec.log(f"{root}/pivot", rr.Points3D([[0.0, 0.0, 0.0]], radii=0.15, colors=[_GREY]),
            static=True)
    rec.log(f"{root}/boom", rr.LineStrips3D.from_fields(colors=[boom_color], radii=0.08),
            static=True)
    rec.send_columns(f"{root}/boom", indexes=index,
                     columns=rr.LineStrips3D.columns(strips=[b for b in boom]))
    cyl = np.stack([np.broadcast_to(base, pin.shape), pin], axis=1)  # (F, 2, 3)
    rec.log(f"{root}/cylinder", rr.LineStrips3D.from_fields(colors=[[60, 120, 220]], radii=0.06),
            static=True)
    rec.send_columns(f"{root}/cylinder", indexes=index,
                     columns=rr.LineStrips3D.columns(strips=[c for c in cyl]))
    rec.log(f"{root}/payload",
            rr.Ellipsoids3D.from_fields(half_sizes=[[PAYLOAD_RADIUS] * 3], colors=[[90, 90, 100]],
                                        fill_mode="solid"), static=True)
    rec.send_columns(f"{root}/payload", indexes=index,
                     columns=rr.Ellipsoids3D.columns(centers=boom[:, -1, :]).partition([1] * n))


def has_display() -> bool:
    """Whether a window can open here (X11 or Wayland on Linux; assumed elsewhere)."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def save_recording(traj: Trajectory, path: str | Path, *, application_id: str = "mjflex",
                   recording_id: str | None = None) -> Path:
    """Write ``traj`` to an ``.rrd`` file with the default blueprint; returns the path.

    The file is written to a temporary name beside it and renamed when complete (a device such
    as ``/dev/null`` is written in place); ``-`` streams the recording to stdout (``| rerun -``).
    """
    from mjflex import outputs

    if str(path) == outputs.STDOUT:
        rec = rr.RecordingStream(application_id, recording_id=recording_id or "stdout")
        sys.stdout.flush()
        rec.stdout(default_blueprint=blueprint_for([traj]))
        try:
            log_trajectory(rec, traj)
            rec.flush()
        finally:
            rec.disconnect()
        return Path(outputs.STDOUT)
    path = Path(path)
    rec = rr.RecordingStream(application_id, recording_id=recording_id or path.stem)
    with outputs.output_path(path) as tmp:
        rec.save(str(tmp), default_blueprint=blueprint_for([traj]))
        try:
            log_trajectory(rec, traj)
            rec.flush()
        finally:
            rec.disconnect()
    return path
