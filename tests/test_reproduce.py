"""mjflex reproduce, recordings, figures, sweep: files, contents, order, failures."""

import json

import pytest
from rerun.chunk import RrdReader

from mjflex.cli import main
from mjflex.params import Params
from mjflex.simulate import RunSpec
from mjflex.sweep import grid, parse_grid, run_many, specs_for

PNG = b"\x89PNG\r\n\x1a\n"


def _entities(path):
    return {c.entity_path for c in RrdReader(str(path)).stream().to_chunks()}


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro")
    code = main(["reproduce", "--out", str(out), "--duration", "0.3", "--workers", "2"])
    assert code == 0
    return out


def test_reproduce_writes_every_file(reproduced):
    for name in ("summary.json", "summary.md", "fig4.png", "fig5.png", "fig6.png", "fig8.png",
                 "fig4.rrd", "fig5.rrd", "fig6.rrd", "fig8.rrd", "grid.rrd", "grid.png"):
        assert (reproduced / name).is_file(), name
    for fig in ("fig4", "fig5", "fig6", "fig8", "grid"):
        data = (reproduced / f"{fig}.png").read_bytes()
        assert data.startswith(PNG) and len(data) > 20_000


def test_summary_has_every_scenario_with_a_verdict(reproduced):
    summary = json.loads((reproduced / "summary.json").read_text())
    keys = [sc["key"] for sc in summary["scenarios"]]
    assert keys == ["fig4", "fig5", "fig6", "fig8", "grid"]
    for sc in summary["scenarios"]:
        # 0.3 s runs cannot show the paper's 5 s claims: not judged, with the reason
        assert sc["verdict"] == "not judged" and "shorter than the paper's 5 s" in sc["reason"]
        assert sc["claim"] and sc["runs"]
    assert len(summary["scenarios"][-1]["runs"]) == 12
    md = (reproduced / "summary.md").read_text()
    assert md.count("| Fig.") >= 4 and "Robustness grid" in md
    assert "NaN" not in (reproduced / "summary.json").read_text()


def test_recordings_load_back_with_the_named_entities(reproduced):
    ents = _entities(reproduced / "fig5.rrd")
    for base in ("plots/theta", "plots/tip_deflection", "plots/spool", "plots/torque",
                 "plots/pressure", "plots/sliding/s", "plots/backstepping/z"):
        assert any(e.startswith(f"/{base}/case_A___mujoco") for e in ents), base
    assert "/world/case_B___analytic/boom" in ents
    assert "/world/case_B___analytic/payload" in ents and "/plots/theta/reference" in ents
    reader = RrdReader(str(reproduced / "fig4.rrd"))
    assert len(reader.blueprints()) == 1  # the default blueprint is stored


def test_simulate_rrd_has_the_contract_entities(tmp_path, capsys):
    path = tmp_path / "run.rrd"
    assert main(["simulate", "--plant", "analytic", "--duration", "0.3", "--rrd", str(path),
                 "--quiet"]) == 0
    ents = _entities(path)
    for name in ("/plots/theta", "/plots/tip_deflection", "/plots/spool", "/plots/torque",
                 "/plots/pressure", "/plots/sliding/s", "/plots/backstepping/z", "/world/boom",
                 "/world/cylinder", "/world/payload"):
        assert name in ents, name
    rows = {c.entity_path: c.num_rows for c in RrdReader(str(path)).stream().to_chunks()
            if not c.is_static}
    assert rows["/plots/theta"] == 301 and rows["/world/boom"] == 16  # 1 kHz and 50 Hz


def test_grid_parsing_and_order():
    axes = parse_grid(["payload=0,600", "beta_e=1e9,2e9"])
    points = grid(axes)
    assert points == [{"payload": 0.0, "beta_e": 1e9}, {"payload": 0.0, "beta_e": 2e9},
                      {"payload": 600.0, "beta_e": 1e9}, {"payload": 600.0, "beta_e": 2e9}]


def test_sweep_keeps_input_order_and_survives_a_failing_point():
    # the middle point diverges (a 5 ms step is far beyond the chain's stable step)
    base = RunSpec(plant="mujoco", controller="open-loop", duration=0.2)
    points = [{"payload": 600.0}, {"timestep": 0.005, "control_rate": 200.0}, {"payload": 0.0}]
    specs = specs_for(base, points)
    records = run_many(specs, workers=2)
    assert [r["params"]["payload"] for r in records] == [600.0, 400.0, 0.0]
    assert records[1]["failed"] and "diverged" in records[1]["failure"]
    assert not records[0]["failed"] and not records[2]["failed"]


def test_sweep_point_that_raises_is_reported():
    # an exception inside the run itself is captured in the record, not raised
    from mjflex import sweep

    rec = sweep.run_one_record(RunSpec(params=Params(), plant="lego"))
    assert rec["failed"] and "plant must be one of" in rec["failure"]


def test_sweep_cli_json(tmp_path, capsys):
    path = tmp_path / "sweep.json"
    code = main(["sweep", "--plant", "analytic", "--controller", "open-loop", "--duration",
                 "0.2", "--set", "payload=0,600", "--workers", "2", "--json", str(path),
                 "--quiet"])
    assert code == 0
    data = json.loads(path.read_text())
    assert [r["params"]["payload"] for r in data] == [0.0, 600.0]
    assert all("settling_time_s" in r for r in data)


# The CLI's refusals (exit 2, one line) are one table: tests/test_hardening.py.


# `mjflex reproduce` at the paper's 5 s, measured: (settling [s] or None, overshoot [%], spool
# reversals [1/s]) of every run -- the numbers of README's "What reproduces" table.
PAPER_RUNS = {
    "valve step / mujoco": (None, 10.98, 0.0), "valve step / analytic": (None, 10.86, 0.0),
    "case A / mujoco": (1.151, 6.23, 0.8), "case A / analytic": (1.168, 5.43, 0.4),
    "case B / mujoco": (0.699, 1.81, 0.8), "case B / analytic": (0.685, 1.93, 0.4),
    "hybrid m_p 0 / mujoco": (1.755, 9.81, 0.4), "hybrid m_p 0 / analytic": (1.465, 2.07, 1.2),
    "hybrid m_p 600 / mujoco": (1.149, 5.93, 1.2),
    "hybrid m_p 600 / analytic": (1.752, 11.96, 0.4),
    "direct m_p 0 / mujoco": (1.778, 11.22, 1.6), "direct m_p 0 / analytic": (1.371, 2.85, 1.2),
    "direct m_p 600 / mujoco": (1.144, 6.15, 1.6),
    "direct m_p 600 / analytic": (1.728, 10.23, 0.8),
}
GRID_SETTLING = {(0, 1e9): 1.839, (0, 1.5e9): 1.755, (0, 2e9): 1.688, (200, 1e9): 1.703,
                 (200, 1.5e9): 1.570, (200, 2e9): 1.157, (400, 1e9): 1.647,
                 (400, 1.5e9): 1.151, (400, 2e9): 1.148, (600, 1e9): 1.622,
                 (600, 1.5e9): 1.149, (600, 2e9): 1.146}


@pytest.mark.slow
def test_reproduce_at_the_papers_5_s_gives_the_readmes_verdicts_and_numbers(tmp_path):
    """Every scenario at its full 5 s (26 runs), judged: Figs. 4, 5, 6 and the grid reproduce,
    Fig. 8 partly (a fair direct law is as good as the hybrid one but for m_p 0 on the chain).

    The numbers are README's, measured. Their spread: payload, β_e, EI and θ0 moved by 1e-9
    relative changed no settling time, no reversal count and no verdict, an overshoot by
    <= 3e-6 points; moved by 1 %, the verdicts stayed the same (all 8 variants), the settling
    times moved by <= 18 ms (except the grid's m_p 0 / β_e 1e9 corner, which grazes its band
    at 2.21 s: 1.84 -> 2.22-2.25 s; tests/test_closed_loop_mujoco.py), the overshoots by
    <= 0.6 points, the reversals by <= 0.4/s (direct m_p 600 on the chain, else 0), the 5th
    second's tip swing by <= 1.8 %, the peak torques of cases A and B by <= 0.9 %. Margins:
    ±0.05 s, ±1 point, ±0.41/s (two reversals in 5 s), 5 % and 3 %."""
    from mjflex.reproduce import reproduce

    summary = reproduce(tmp_path, workers=2, duration=5.0, progress=lambda _: None)
    assert summary["duration_s"] == 5.0
    scenarios = {sc["key"]: sc for sc in summary["scenarios"]}
    assert {k: sc["verdict"] for k, sc in scenarios.items()} == {
        "fig4": "reproduces", "fig5": "reproduces", "fig6": "reproduces", "fig8": "partly",
        "grid": "reproduces"}
    # Fig. 8: only the chain at m_p 0 shows the direct law worse (slower and more overshoot)
    reason = scenarios["fig8"]["reason"]
    assert reason.startswith("fails:") and "mujoco, m_p 0:" not in reason
    for failed in ("mujoco, m_p 600:", "analytic, m_p 0:", "analytic, m_p 600:"):
        assert failed in reason
    runs = {r["label"]: r for sc in summary["scenarios"] for r in sc["runs"]}
    for label, (ts, overshoot, reversals) in PAPER_RUNS.items():
        m = runs[label]
        assert not m["failed"], label
        if ts is None:
            assert m["settling_time_s"] is None, label
        else:
            assert m["settling_time_s"] == pytest.approx(ts, abs=0.05), label
        assert m["overshoot_pct"] == pytest.approx(overshoot, abs=1.0), label
        assert m["spool_reversals_per_s"] == pytest.approx(reversals, abs=0.41), label
    # Fig. 4: the tip still swings 198 / 197 mm peak to peak in the 5th second
    for plant, swing in (("mujoco", 0.1978), ("analytic", 0.1973)):
        assert runs[f"valve step / {plant}"]["residual_vibration_m"] == pytest.approx(
            swing, rel=0.05)
    # Fig. 5: case B's torque above case A's (kN·m: chain 429 vs 320, one mode 474 vs 332)
    for label, torque in (("case A / mujoco", 319.9e3), ("case B / mujoco", 429.0e3),
                          ("case A / analytic", 332.5e3), ("case B / analytic", 474.2e3)):
        assert runs[label]["peak_torque_nm"] == pytest.approx(torque, rel=0.03), label
    # the grid: 12/12 settle, worst m_p 0 / β_e 1e9 1.84 s and 13.4 %, errors < 0.01°
    grid = scenarios["grid"]["runs"]
    assert len(grid) == 12
    for r in grid:
        key = (round(r["params"]["payload"]), r["params"]["beta_e"])
        assert r["settling_time_s"] == pytest.approx(GRID_SETTLING[key], abs=0.05), key
        assert abs(r["final_error_deg"]) < 0.01 and r["overshoot_pct"] < 13.4 + 1.0

