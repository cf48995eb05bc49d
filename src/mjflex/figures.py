"""Static figures: the paper's (a) joint angle and tip deflection, (b) torque and spool, and the
chamber pressures, runs overlaid by colour, the MuJoCo chain solid, the analytic one-mode plant
(the paper's own model) dashed, with the target and its settling band on the angle; and the
robustness grid (payload × β_e) as a heat map of the settling time with the failures marked.

Units as in ``summary.md``: angles in deg, the tip deflection in m, torques in kN·m, the spool in
mm, pressures in MPa, β_e in GPa. Every text is in words or mathtext (no code names).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from mjflex.metrics import HOLD_BAND  # noqa: E402
from mjflex.recording import display_label, target_band  # noqa: E402
from mjflex.rollout import Trajectory  # noqa: E402

__all__ = ["paper_figure", "grid_figure", "make_paper_figure", "make_grid_figure", "mathtext",
           "BAND_GID", "FAILED_GID"]

_STYLE = {"mujoco": "-", "analytic": "--"}
_PLANT = {"mujoco": "MuJoCo chain", "analytic": "analytic one-mode plant"}
BAND_GID = "settling-band"  # gid of the band's artist on the angle panel
FAILED_GID = "failed-cell"  # gid of a grid cell's failure mark
# code names -> mathtext, longest first (a label carries no literal underscore)
_MATH = [("beta_e", r"$\beta_e$"), ("β_e", r"$\beta_e$"), ("m_p", r"$m_p$"), ("T_f", r"$T_f$"),
         ("T_v", r"$T_v$"), ("x_v", r"$x_v$"), ("P_s", r"$P_s$")]


def mathtext(text: str) -> str:
    """``text`` with the code names it holds (``m_p``, ``β_e``, ``T_f``, ...) as mathtext."""
    for name, math_ in _MATH:
        text = re.sub(rf"(?<![\w$]){re.escape(name)}(?![\w$])", lambda _m, s=math_: s, text)
    return text


def _band_text(half_deg: float) -> str:
    if math.isclose(half_deg, math.degrees(HOLD_BAND), rel_tol=1e-9):
        return f"settling band ±{half_deg:.2g} deg (a hold)"
    return f"settling band ±{half_deg:.2g} deg (2 % of the step)"


def paper_figure(title: str, runs: list[tuple[str, Trajectory]], path: str | Path) -> Path:
    """Write :func:`make_paper_figure` to a PNG at ``path``; returns the path."""
    return _save(make_paper_figure(title, runs), path)


def grid_figure(title: str, cells: Sequence[tuple[float, float, dict[str, Any]]],
                path: str | Path) -> Path:
    """Write :func:`make_grid_figure` to a PNG at ``path``; returns the path."""
    return _save(make_grid_figure(title, cells), path)


def _save(fig: Any, path: str | Path) -> Path:
    path = Path(path)
    try:
        fig.savefig(path, dpi=110)
    finally:
        plt.close(fig)
    return path


def make_paper_figure(title: str, runs: list[tuple[str, Trajectory]]) -> Any:
    """A 3 × 2 figure against time [s]: (a) θ [deg] with the target and its settling band (and
    an inset close around the target), and w(l) [m]; (b) T_f [kN·m] and x_v [mm]; (c) the
    chamber pressures P1 and P2 [MPa].

    ``runs`` are (label, trajectory); labels ending in ``/ mujoco`` or ``/ analytic`` pick the
    line style, the rest of the label the colour. One legend, below the panels, names them.
    """
    fig, axes = plt.subplots(3, 2, figsize=(11, 9.5), sharex=True)
    groups: dict[str, str] = {}
    plants: list[str] = []
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for label, traj in runs:
        group, _, plant = label.rpartition(" / ")
        if plant not in _STYLE:
            group, plant = label, ""
        color = groups.setdefault(group, colors[len(groups) % len(colors)])
        if plant and plant not in plants:
            plants.append(plant)
        ls = _STYLE.get(plant, "-")
        t = traj.t
        axes[0, 0].plot(t, np.degrees(traj.theta), ls, color=color, lw=1.3)
        axes[0, 1].plot(t, traj.tip_deflection, ls, color=color, lw=1.1)
        axes[1, 0].plot(t, traj.torque / 1e3, ls, color=color, lw=1.1)
        axes[1, 1].plot(t, traj.spool * 1e3, ls, color=color, lw=1.1)
        if "spool_cmd" in traj.extra:  # the command, thin, behind the valve's actual spool
            axes[1, 1].plot(t, traj.extra["spool_cmd"] * 1e3, ls, color=color, lw=0.5,
                            alpha=0.6, drawstyle="steps-post")
        axes[2, 0].plot(t, traj.p1 / 1e6, ls, color=color, lw=1.1)
        axes[2, 1].plot(t, traj.p2 / 1e6, ls, color=color, lw=1.1)
    handles = [Line2D([], [], color=c, lw=2, label=mathtext(display_label(g)))
               for g, c in groups.items()]
    handles += [Line2D([], [], color="k", ls=_STYLE[p], lw=1.2, label=_PLANT[p]) for p in plants]
    handles += _draw_reference(axes[0, 0], [traj for _, traj in runs])
    _zoom(axes[0, 0], runs, groups)
    axes[0, 0].set_ylabel(r"(a) joint angle $\theta$ [deg]")
    axes[0, 1].set_ylabel(r"(a) tip deflection $w(l)$ [m]")
    axes[1, 0].set_ylabel(r"(b) cylinder torque $T_f$ [kN·m]")
    axes[1, 1].set_ylabel(r"(b) spool $x_v$ (thin: command) [mm]")
    axes[2, 0].set_ylabel(r"(c) chamber 1 pressure $P_1$ [MPa]")
    axes[2, 1].set_ylabel(r"(c) chamber 2 pressure $P_2$ [MPa]")
    for ax in axes.flat:
        ax.set_xlabel("time [s]")
        ax.tick_params(labelbottom=True)
        ax.grid(True, lw=0.4, alpha=0.6)
    fig.suptitle(mathtext(title), fontsize=11)
    fig.legend(handles=handles, loc="lower center", ncol=min(4, max(1, len(handles))),
               fontsize=8.5, frameon=False)
    rows = math.ceil(len(handles) / min(4, max(1, len(handles))))
    fig.tight_layout(rect=(0, 0.025 * rows + 0.01, 1, 1))
    return fig


def _zoom(ax: Any, runs: list[tuple[str, Trajectory]], groups: dict[str, str]) -> None:
    """An inset on the angle panel, close around the last target: how each run enters and stays
    in its settling band."""
    if not runs:
        return
    target, half = target_band(runs[0][1])
    tgt, h = math.degrees(float(target[-1])), math.degrees(float(half[-1]))
    last_start = float(runs[0][1].timeline.moves[-1].at) if runs[0][1].timeline else 0.0
    inset = ax.inset_axes((0.42, 0.2, 0.55, 0.45))
    for label, traj in runs:
        group, _, plant = label.rpartition(" / ")
        if plant not in _STYLE:
            group, plant = label, ""
        inset.plot(traj.t, np.degrees(traj.theta), _STYLE.get(plant, "-"), color=groups[group],
                   lw=1.0)
    _draw_reference(inset, [traj for _, traj in runs])
    inset.set_ylim(tgt - 5 * h, tgt + 5 * h)
    t_end = max(float(traj.t[-1]) for _, traj in runs)
    inset.set_xlim(last_start + 0.1 * (t_end - last_start), t_end)
    inset.set_xlabel("time [s]", fontsize=7, labelpad=1)
    inset.set_ylabel(r"$\theta$ [deg]", fontsize=7, labelpad=1)
    inset.tick_params(labelsize=7)
    inset.set_title(f"near the target (±{5 * h:.2g} deg)", fontsize=7, pad=2)
    inset.grid(True, lw=0.3, alpha=0.6)


def _draw_reference(ax: Any, trajs: Sequence[Trajectory]) -> list[Any]:
    """Draw each distinct target (dotted) and its settling band (shaded) on ``ax``; return
    legend handles for them."""
    drawn: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    for traj in trajs:
        target, half = target_band(traj)
        ref = (np.asarray(traj.t, float), np.degrees(target), np.degrees(half))
        if any(r[0].shape == ref[0].shape and all(np.allclose(a, b) for a, b in zip(r, ref,
                                                                                 strict=True))
               for r in drawn):
            continue
        drawn.append(ref)
    handles: list[Any] = []
    for t, target, half in drawn:
        ax.fill_between(t, target - half, target + half, color="0.45", alpha=0.25, lw=0,
                        gid=BAND_GID, zorder=0)
        ax.plot(t, target, ":", color="0.25", lw=1.0, gid="target", zorder=1)
    if drawn:
        halves = sorted({round(float(h), 6) for _, _, half in drawn for h in np.unique(half)})
        handles.append(Line2D([], [], color="0.25", ls=":", lw=1.0, label=r"target $\theta_d$"))
        handles.append(Patch(color="0.45", alpha=0.25,
                             label=_band_text(halves[0]) if len(halves) == 1 else
                             "settling band (2 % of each step, 0.2 deg for a hold)"))
    return handles


def make_grid_figure(title: str, cells: Sequence[tuple[float, float, dict[str, Any]]]) -> Any:
    """A heat map of the settling time [s] over payload [kg] × β_e [GPa].

    ``cells`` are (payload [kg], β_e [Pa], metrics) with the metrics of :func:`mjflex.metrics.
    compute_metrics` or a failed run's record (``failed``, ``failure``). Each cell shows its
    settling time and overshoot; a run that failed (stopped early or raised) or never settled
    is hatched and named, with no colour.
    """
    payloads = sorted({float(p) for p, _, _ in cells})
    betas = sorted({float(b) for _, b, _ in cells})
    ts = np.full((len(payloads), len(betas)), np.nan)
    info: dict[tuple[int, int], dict[str, Any]] = {}
    for p, b, m in cells:
        i, j = payloads.index(float(p)), betas.index(float(b))
        info[i, j] = m
        v = m.get("settling_time_s")
        if not m.get("failed") and v is not None and math.isfinite(v):
            ts[i, j] = v
    fig, ax = plt.subplots(figsize=(7.5, 5.2))
    finite = ts[np.isfinite(ts)]
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    if vmax - vmin < 1e-6:
        vmin, vmax = vmin - 0.05, vmax + 0.05
    image = ax.imshow(np.ma.masked_invalid(ts), cmap="viridis", vmin=vmin, vmax=vmax,
                      origin="lower", aspect="auto")
    cmap = image.get_cmap()
    marks = set()
    for (i, j), m in info.items():
        if np.isfinite(ts[i, j]):
            level = (ts[i, j] - vmin) / (vmax - vmin)
            r, g, bl, _ = cmap(level)
            dark = 0.299 * r + 0.587 * g + 0.114 * bl < 0.5
            os_ = m.get("overshoot_pct")
            text = f"{ts[i, j]:.2f} s" + (f"\n{os_:.1f} %" if os_ is not None
                                           and math.isfinite(os_) else "")
            ax.text(j, i, text, ha="center", va="center", fontsize=9,
                    color="white" if dark else "black")
            continue
        what = "failed" if m.get("failed") else "did not settle"
        marks.add(what)
        ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, facecolor="0.92",
                                   edgecolor="tab:red", hatch="///", lw=1.5, gid=FAILED_GID))
        ax.text(j, i, what, ha="center", va="center", fontsize=9, color="tab:red",
                fontweight="bold", bbox={"facecolor": "white", "edgecolor": "none", "pad": 1})
    ax.set_xticks(range(len(betas)), [f"{b / 1e9:g}" for b in betas])
    ax.set_yticks(range(len(payloads)), [f"{p:g}" for p in payloads])
    ax.set_xlabel(r"effective bulk modulus $\beta_e$ [GPa]")
    ax.set_ylabel(r"payload $m_p$ [kg]")
    bar = fig.colorbar(image, ax=ax)
    bar.set_label("settling time [s] (into 2 % of the step)")
    handles = [Patch(facecolor="none", edgecolor="none",
                     label="cell: settling time [s], overshoot [% of the step]")]
    handles += [Patch(facecolor="0.92", edgecolor="tab:red", hatch="///",
                      label=f"{what}: no settling time") for what in sorted(marks)]
    if not marks:
        handles.append(Patch(facecolor="none", edgecolor="none", label="every run settled"))
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3,
              fontsize=8.5, frameon=False)
    ax.set_title(mathtext(title), fontsize=10.5)
    fig.tight_layout()
    return fig
