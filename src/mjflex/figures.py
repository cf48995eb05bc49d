"""Static figures laid out like the paper's: (a) joint angle and tip deflection, (b) torque and
spool displacement; runs overlaid by colour, the MuJoCo chain solid, the analytic one-mode
plant (the paper's own model) dashed."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mjflex.rollout import Trajectory  # noqa: E402

__all__ = ["paper_figure"]

_STYLE = {"mujoco": "-", "analytic": "--"}


def paper_figure(title: str, runs: list[tuple[str, Trajectory]], path: str | Path) -> Path:
    """Write a 2 × 2 PNG: (a) θ [deg] and w(l) [m], (b) T_f [kN·m] and x_v [mm] against time.

    ``runs`` are (label, trajectory); labels ending in ``/ mujoco`` or ``/ analytic`` pick the
    line style, the rest of the label the colour.
    """
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    groups: dict[str, str] = {}
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for label, traj in runs:
        group, _, plant = label.rpartition(" / ")
        color = groups.setdefault(group or label, colors[len(groups) % len(colors)])
        ls = _STYLE.get(plant, "-")
        name = f"{group or label} ({plant})" if plant else label
        t = traj.t
        axes[0, 0].plot(t, np.degrees(traj.theta), ls, color=color, lw=1.3, label=name)
        axes[0, 1].plot(t, traj.tip_deflection, ls, color=color, lw=1.1)
        axes[1, 0].plot(t, traj.torque / 1e3, ls, color=color, lw=1.1)
        axes[1, 1].plot(t, traj.spool * 1e3, ls, color=color, lw=1.1)
    if runs:
        theta_f = math.degrees(runs[0][1].theta_final)
        axes[0, 0].axhline(theta_f, color="0.5", lw=0.8, ls=":")
    axes[0, 0].set_ylabel("(a) joint angle θ [deg]")
    axes[0, 1].set_ylabel("(a) tip deflection w(l) [m]")
    axes[1, 0].set_ylabel("(b) torque T_f [kN·m]")
    axes[1, 1].set_ylabel("(b) spool x_v [mm]")
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    for ax in axes.flat:
        ax.grid(True, lw=0.4, alpha=0.6)
    axes[0, 0].legend(fontsize=8, loc="lower right")
    fig.suptitle(f"{title}  (solid: MuJoCo chain, dashed: analytic one-mode plant)", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
