"""``mjflex reproduce``: every paper scenario and the grid -> summary, figures, recordings."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import rerun as rr

from mjflex import outputs
from mjflex.figures import grid_figure, paper_figure
from mjflex.recording import blueprint_for, log_runs
from mjflex.scenarios import Scenario, ScenarioRun, paper_scenarios
from mjflex.simulate import RunResult, RunSpec, jsonable, record
from mjflex.sweep.engines import run_many
from mjflex.sweep.points import failed_record, run_guarded

__all__ = ["reproduce", "PAPER_DURATION"]

PAPER_DURATION = 5.0  # s: the runs the paper's figures show, and its claims are about

_COLUMNS = [("settling_time_s", "ts [s]"), ("overshoot_pct", "OS [%]"),
            ("final_error_deg", "err [deg]"), ("peak_tip_deflection_m", "peak w [m]"),
            ("residual_vibration_m", "resid w [m]"), ("peak_torque_nm", "peak T [kN·m]"),
            ("peak_spool_m", "peak x_v [mm]"), ("spool_cmd_reversals_per_s", "cmd rev [1/s]"),
            ("min_pressure_pa", "min P [MPa]"), ("max_pressure_pa", "max P [MPa]")]


def _cell(key: str, m: dict[str, Any]) -> str:
    v = m.get(key)
    if key == "settling_time_s":
        return "failed" if m.get("failed") else ("never" if v is None else f"{v:.2f}")
    if v is None:
        return "-"
    scale = {"peak_torque_nm": 1e-3, "peak_spool_m": 1e3, "min_pressure_pa": 1e-6,
             "max_pressure_pa": 1e-6}.get(key, 1.0)
    v = v * scale
    return f"{v:.4f}" if key.endswith("deflection_m") or key == "residual_vibration_m" else (
        f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}")


def _write_rrd(scenario: Scenario, results: list[tuple[str, RunResult]], path: Path) -> None:
    """The scenario's recording, written to a temporary name and renamed when complete."""
    rec = rr.RecordingStream("mjflex", recording_id=scenario.key)
    with outputs.output_path(path) as tmp:
        rec.save(str(tmp), default_blueprint=blueprint_for([r.trajectory for _, r in results]))
        try:
            log_runs(rec, [(label, res.trajectory) for label, res in results])
            rec.flush()
        finally:
            rec.disconnect()


def scenario_file_scenario(name: str, spec: RunSpec) -> Scenario:
    """A user's or a bundled scenario file as one more reproduction scenario: one run (its spec,
    MuJoCo plant), judged by the run's own status (``settled`` or what went wrong)."""
    label = f"{name} / {spec.plant}"

    def verdict(metrics: dict[str, dict[str, Any]]) -> tuple[str, str]:
        from mjflex.simulate import summary_line

        m = metrics[label]
        if m.get("status") is None:
            return "failed", str(m.get("failure"))
        return m["status"], summary_line(m)

    return Scenario(key=f"scenario-{name}", title=f"Scenario {name} ({spec.controller})",
                    claim="(a scenario file: moves and events)",
                    runs=(ScenarioRun(label, spec),), verdict=verdict)


def reproduce(out: str | Path, *, workers: int = 2, duration: float = 5.0,
              progress: Callable[[str], None] = print, preset: str = "paper",
              scenario_files: tuple[tuple[str, RunSpec], ...] = ()) -> dict[str, Any]:
    """Run every scenario on ``preset``'s parameters, write ``summary.json``, ``summary.md``, one
    PNG per paper figure, ``grid.png`` (the robustness grid) and one ``.rrd`` per scenario into
    ``out``; return the summary. ``scenario_files`` adds (name, spec) runs of scenario files
    (:func:`scenario_file_scenario`).

    Every file is written to a temporary name and renamed when complete, and the summary last:
    an interrupted or failed reproduction leaves only complete files. ``out`` has one writer at
    a time (:func:`mjflex.outputs.lock_folder`: a second gets OutputError). A duration beyond
    the cap, or runs that would not fit the memory budget together, raise ValueError before
    anything runs (:func:`mjflex.simulate.check_size`)."""
    from mjflex.presets import preset_params
    from mjflex.simulate import check_size

    out = Path(out)
    scenarios = paper_scenarios(preset_params(preset), duration=duration)
    scenarios += [scenario_file_scenario(name, spec) for name, spec in scenario_files]
    jobs = [(si, r) for si, sc in enumerate(scenarios) for r in sc.runs]
    check_size(max((r.spec.params for _, r in jobs), key=lambda p: p.sim.control_rate),
               duration, runs=len(jobs), option="--duration")
    out.mkdir(parents=True, exist_ok=True)
    with outputs.lock_folder(out):
        outputs.remove_stale_temporaries(out)
        return _reproduce(out, scenarios, jobs, workers, duration, progress, preset)


def _reproduce(out: Path, scenarios: list[Scenario], jobs: list[tuple[int, Any]], workers: int,
               duration: float, progress: Callable[[str], None], preset: str) -> dict[str, Any]:
    start = time.perf_counter()
    remaining = [len(sc.runs) for sc in scenarios]
    results: list[Any] = [None] * len(jobs)
    done_lines = []

    def on_result(i: int, res: Any) -> None:
        si = jobs[i][0]
        remaining[si] -= 1
        results[i] = res
        if remaining[si] == 0:
            sc = scenarios[si]
            done_lines.append(sc.key)
            progress(f"[{len(done_lines)}/{len(scenarios)}] {sc.key}: {len(sc.runs)} runs done "
                     f"({time.perf_counter() - start:.1f} s)")

    run_many([r.spec for _, r in jobs], workers=workers, fn=run_guarded, on_result=on_result)

    metrics: dict[str, dict[str, Any]] = {}
    by_scenario: list[list[tuple[str, RunResult]]] = [[] for _ in scenarios]
    for (si, srun), res in zip(jobs, results, strict=True):
        if isinstance(res, str):
            # the verdicts compare these: a failed run has none of them
            metrics[srun.label] = {**failed_record(srun.spec, res), "overshoot_pct": math.nan,
                                   "spool_cmd_reversals_per_s": math.nan,
                                   "peak_torque_nm": math.nan, "residual_vibration_m": math.nan}
        else:
            metrics[srun.label] = res.metrics
            by_scenario[si].append((srun.label, res))

    summary: dict[str, Any] = {"duration_s": duration, "preset": preset, "scenarios": []}
    for si, sc in enumerate(scenarios):
        try:
            verdict, reason = sc.verdict(metrics)
        except Exception as exc:  # noqa: BLE001 - a missing run makes the verdict unknowable
            verdict, reason = "not measured", f"{type(exc).__name__}: {exc}"
        if duration < PAPER_DURATION and not sc.key.startswith("scenario-"):
            # the paper's claims are about 5 s runs (Fig. 4's 5th second, settling < 3 s)
            verdict, reason = "not judged", (f"runs of {duration:g} s are shorter than the "
                                             f"paper's {PAPER_DURATION:g} s; " + reason)
        if sc.figure and by_scenario[si]:
            with outputs.output_path(out / f"{sc.key}.png") as tmp:
                paper_figure(sc.title, [(lab, r.trajectory) for lab, r in by_scenario[si]], tmp)
        if sc.key == "grid":
            cells = [(r.spec.params.boom.payload, r.spec.params.hydraulics.beta_e,
                      metrics[r.label]) for r in sc.runs]
            with outputs.output_path(out / "grid.png") as tmp:
                grid_figure(sc.title, cells, tmp)
        if by_scenario[si]:
            _write_rrd(sc, by_scenario[si], out / f"{sc.key}.rrd")
        summary["scenarios"].append({
            "key": sc.key, "title": sc.title, "claim": sc.claim, "verdict": verdict,
            "reason": reason,
            "runs": [{"label": r.label, **(record(res) if not isinstance(res, str) else
                                          failed_record(r.spec, res))}
                     for (rsi, r), res in zip(jobs, results, strict=True) if rsi == si]})
    summary["wall_time_s"] = time.perf_counter() - start
    outputs.write_text(out / "summary.json", json.dumps(jsonable(summary), indent=2) + "\n")
    outputs.write_text(out / "summary.md", _markdown(summary, metrics))
    return summary


def _markdown(summary: dict[str, Any], metrics: dict[str, dict[str, Any]]) -> str:
    lines = ["# mjflex reproduction of Li & Khajepour (2005)", "",
             f"θ: 30° → 60°, {summary['duration_s']:g} s per run, "
             + ("paper preset (Table 1, P_s = 6e8 Pa)" if summary.get("preset", "paper") == "paper"
                else f"{summary['preset']} preset") + ". Measured by `mjflex reproduce` in "
             f"{summary['wall_time_s']:.0f} s.", "",
             "| scenario | paper's claim | measured | verdict |", "|---|---|---|---|"]
    for sc in summary["scenarios"]:
        lines.append(f"| {sc['title']} | {sc['claim']} | {sc['reason']} | **{sc['verdict']}** |")
    lines += ["", "## Runs", "",
              "| run | " + " | ".join(h for _, h in _COLUMNS) + " |",
              "|" + "---|" * (len(_COLUMNS) + 1)]
    for sc in summary["scenarios"]:
        if sc["key"] == "grid":
            continue
        for r in sc["runs"]:
            m = metrics[r["label"]]
            lines.append(f"| {r['label']} | " + " | ".join(_cell(k, m) for k, _ in _COLUMNS)
                         + " |")
    grid = next((sc for sc in summary["scenarios"] if sc["key"] == "grid"), None)
    if grid:
        lines += ["", "## Robustness grid (MuJoCo plant, observer and payload identification)",
                  "", "| run | m̂_p [kg] | " + " | ".join(h for _, h in _COLUMNS) + " |",
                  "|" + "---|" * (len(_COLUMNS) + 2)]
        for r in grid["runs"]:
            m = metrics[r["label"]]
            mhat = r.get("params", {}).get("payload_used_kg")
            lines.append(f"| {r['label']} | {'-' if mhat is None else f'{mhat:.1f}'} | "
                         + " | ".join(_cell(k, m) for k, _ in _COLUMNS) + " |")
    return "\n".join(lines) + "\n"
