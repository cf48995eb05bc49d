"""The paper's scenarios (Figs. 4-8) and the robustness grid, as data, with their verdicts.

Each :class:`Scenario` names its runs (a label and a :class:`~mjflex.simulate.RunSpec`, each on
the paper's two plants, :data:`mjflex.registry.PAPER_PLANTS`, unless stated), the paper's claim
in a few words, and a verdict computed from the measured metrics. ``mjflex reproduce`` runs them
all (:mod:`mjflex.reproduce`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from mjflex.controllers import CASE_A, CASE_B
from mjflex.params import Params
from mjflex.registry import PAPER_PLANTS
from mjflex.simulate import RunSpec

__all__ = ["ScenarioRun", "Scenario", "paper_scenarios", "GRID_PAYLOADS", "GRID_BETAS"]

GRID_PAYLOADS = (0.0, 200.0, 400.0, 600.0)
GRID_BETAS = (1.0e9, 1.5e9, 2.0e9)

Metrics = dict[str, Any]
Verdict = Callable[[dict[str, Metrics]], tuple[str, str]]


@dataclass(frozen=True)
class ScenarioRun:
    label: str  # e.g. "case A / mujoco"
    spec: RunSpec


@dataclass(frozen=True)
class Scenario:
    key: str  # file stem: fig4, fig5, fig6, fig8, grid
    title: str
    claim: str
    runs: tuple[ScenarioRun, ...]
    verdict: Verdict  # metrics by run label (this scenario's and every earlier one's) -> verdict
    figure: bool = True


def _both(label: str, spec: RunSpec) -> list[ScenarioRun]:
    return [ScenarioRun(f"{label} / {plant}", replace(spec, plant=plant))
            for plant in PAPER_PLANTS]


def _ts(m: Metrics) -> float:
    v = m.get("settling_time_s")
    return math.inf if v is None or m.get("failed") else float(v)


def _fmt_ts(m: Metrics) -> str:
    return "failed" if m.get("failed") else (
        "never" if m.get("settling_time_s") is None else f"{m['settling_time_s']:.2f} s")


def _verdict(checks: list[tuple[bool, str]]) -> tuple[str, str]:
    failed = [why for ok, why in checks if not ok]
    if not failed:
        return "reproduces", "; ".join(why for _, why in checks)
    if len(failed) == len(checks):
        return "does not reproduce", "; ".join(failed)
    return "partly", "fails: " + "; ".join(failed)


def _fig4(m: dict[str, Metrics]) -> tuple[str, str]:
    checks = []
    for plant in PAPER_PLANTS:
        r = m[f"valve step / {plant}"]["residual_vibration_m"]
        checks.append((r > 0.05, f"{plant}: tip still swings {r * 1e3:.0f} mm p-p in the 5th s"))
    return _verdict(checks)


def _fig5(m: dict[str, Metrics]) -> tuple[str, str]:
    checks = []
    for plant in PAPER_PLANTS:
        a, b = m[f"case A / {plant}"], m[f"case B / {plant}"]
        checks.append((_ts(a) < 1.5 and _ts(b) < 1.5,
                       f"{plant}: A {_fmt_ts(a)}, B {_fmt_ts(b)} (< 1.5 s)"))
        checks.append((_ts(b) < _ts(a) and b["peak_torque_nm"] > a["peak_torque_nm"],
                       f"{plant}: B faster with {b['peak_torque_nm'] / 1e3:.0f} vs "
                       f"{a['peak_torque_nm'] / 1e3:.0f} kN·m"))
        rev = max(a["spool_cmd_reversals_per_s"], b["spool_cmd_reversals_per_s"])
        checks.append((rev <= 5.0,
                       f"{plant}: spool command reversals {rev:.1f}/s (no chatter: <= 5)"))
    return _verdict(checks)


def _robust(m: dict[str, Metrics], prefix: str) -> list[tuple[bool, str]]:
    checks = []
    for plant in PAPER_PLANTS:
        lo, hi = m[f"{prefix} m_p 0 / {plant}"], m[f"{prefix} m_p 600 / {plant}"]
        checks.append((_ts(lo) < 3.0 and _ts(hi) < 3.0,
                       f"{plant}: m_p 0 {_fmt_ts(lo)}, 600 {_fmt_ts(hi)} (< 3 s)"))
        rev = max(lo["spool_cmd_reversals_per_s"], hi["spool_cmd_reversals_per_s"])
        checks.append((rev <= 5.0, f"{plant}: spool command reversals {rev:.1f}/s (<= 5)"))
    return checks


def _fig6(m: dict[str, Metrics]) -> tuple[str, str]:
    return _verdict(_robust(m, "hybrid"))


def _fig8(m: dict[str, Metrics]) -> tuple[str, str]:
    # The claim is comparative: the hybrid controller (Fig. 6) beats direct sliding mode.
    checks = []
    for plant in PAPER_PLANTS:
        for mp in ("0", "600"):
            h, d = m[f"hybrid m_p {mp} / {plant}"], m[f"direct m_p {mp} / {plant}"]
            worse = _ts(d) > _ts(h) and d["overshoot_pct"] > h["overshoot_pct"]
            checks.append((worse, f"{plant}, m_p {mp}: direct {_fmt_ts(d)} / "
                                  f"{d['overshoot_pct']:.1f} % vs hybrid {_fmt_ts(h)} / "
                                  f"{h['overshoot_pct']:.1f} %"))
    return _verdict(checks)


def _grid(m: dict[str, Metrics]) -> tuple[str, str]:
    runs = [v for k, v in m.items() if k.startswith("grid ")]
    worst = max(runs, key=_ts)
    ok = all(_ts(r) < 2.5 and r["overshoot_pct"] < 15.0 for r in runs)
    worst_label = next(k for k, v in m.items() if v is worst)
    return ("reproduces" if ok else "partly",
            f"{sum(_ts(r) < 2.5 for r in runs)}/{len(runs)} settle < 2.5 s with < 15 % "
            f"overshoot; worst {worst_label}: {_fmt_ts(worst)}, {worst['overshoot_pct']:.1f} %")


def paper_scenarios(params: Params | None = None, duration: float = 5.0) -> list[Scenario]:
    """Figs. 4, 5, 6, 8 on both plants and the MuJoCo robustness grid (30° -> 60°)."""
    p = params or Params()
    base = RunSpec(params=p, duration=duration)

    def at(**over) -> Params:
        return p.replace(**over)

    fig4 = _both("valve step", replace(base, controller="open-loop"))
    fig5 = (_both("case A", replace(base, poles=CASE_A))
            + _both("case B", replace(base, poles=CASE_B)))
    fig6 = (_both("hybrid m_p 0", replace(base, params=at(payload=0.0)))
            + _both("hybrid m_p 600", replace(base, params=at(payload=600.0))))
    fig8 = (_both("direct m_p 0", replace(base, controller="sliding-mode",
                                          params=at(payload=0.0)))
            + _both("direct m_p 600", replace(base, controller="sliding-mode",
                                              params=at(payload=600.0))))
    grid = [ScenarioRun(f"grid m_p {mp:g} beta {beta:.2g} / mujoco",
                        replace(base, plant="mujoco", params=at(payload=mp, beta_e=beta)))
            for mp in GRID_PAYLOADS for beta in GRID_BETAS]
    return [
        Scenario("fig4", "Fig. 4: open-loop valve step",
                 "large oscillations that take more than 5 s to die out", tuple(fig4), _fig4),
        Scenario("fig5", "Fig. 5: hybrid controller, case A vs case B (m_p = 400 kg)",
                 "both settle in < 1.5 s; B faster at higher torque; no spool chatter",
                 tuple(fig5), _fig5),
        Scenario("fig6", "Fig. 6: hybrid controller, case A, m_p = 0 and 600 kg",
                 "robust to the payload, minimum oscillation, no chatter", tuple(fig6), _fig6),
        Scenario("fig8", "Fig. 8: direct sliding mode, m_p = 0 and 600 kg",
                 "also robust, but more overshoot and longer settling than the hybrid",
                 tuple(fig8), _fig8),
        Scenario("grid", "Robustness grid on the MuJoCo plant (case A)",
                 "(beyond the paper) every payload 0-600 kg x β_e 1e9-2e9 settles",
                 tuple(grid), _grid, figure=False),
    ]
