"""The mjflex command: output contract and error paths."""

import json
import subprocess
import sys

import pytest

from mjflex.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_modes_json_stdout(capsys):
    code, out, err = run(capsys, "modes", "--set", "payload=0", "--json", "-")
    assert code == 0 and err == ""
    data = json.loads(out)
    assert data["exact_rad_s"] == pytest.approx(51.40, rel=2e-4)
    assert data["one_mode_rad_s"] == pytest.approx(51.40, rel=2e-4)


def test_modes_json_file(capsys, tmp_path):
    path = tmp_path / "m.json"
    code, out, _ = run(capsys, "modes", "--set", "payload=600", "--json", str(path))
    assert code == 0 and "exact_rad_s" in out
    assert json.loads(path.read_text())["exact_rad_s"] == pytest.approx(20.54, rel=2e-4)


# Every CLI refusal (exit 2, one line): the one table in tests/test_hardening.py.


def test_console_script_help_runs():
    res = subprocess.run([sys.executable, "-m", "mjflex.cli", "--help"], capture_output=True,
                         text=True, check=False)
    assert res.returncode == 0 and "modes" in res.stdout


CONTRACT = ("settling_time_s", "overshoot_pct", "final_error_deg", "peak_tip_deflection_m",
            "residual_vibration_m", "peak_torque_nm", "peak_spool_m", "spool_reversals_per_s",
            "min_pressure_pa", "max_pressure_pa", "cavitation_time_s", "steps", "wall_time_s",
            "params")


@pytest.mark.parametrize("plant", ["mujoco", "analytic"])
def test_simulate_json_and_csv_contract(capsys, tmp_path, plant):
    csv_path = tmp_path / "run.csv"
    code, out, err = run(capsys, "simulate", "--controller", "open-loop", "--plant", plant,
                         "--duration", "0.3", "--set", "payload=200", "--json", "-",
                         "--csv", str(csv_path))
    assert code == 0, err
    rec = json.loads(out)
    for key in CONTRACT:
        assert key in rec, key
    assert rec["steps"] == 3000
    p = rec["params"]
    assert p["payload"] == 200.0 and p["controller"] == "open-loop" and p["plant"] == plant
    assert "open_loop_spool_m" in p and p["theta_final_deg"] == pytest.approx(60.0)
    lines = csv_path.read_text().splitlines()
    assert lines[0].startswith("t,theta,theta_dot,q1,q1_dot,tip_deflection,spool,torque,p1,p2")
    assert len(lines) == 1 + 301


def test_model_command_writes_loadable_mjcf(capsys, tmp_path):
    import mujoco

    path = tmp_path / "m.xml"
    code, out, _ = run(capsys, "model", "--out", str(path), "--set", "links=6",
                       "--set", "mount=beam")
    assert code == 0 and "stiffness scale" in out
    model = mujoco.MjModel.from_xml_path(str(path))
    assert model.njnt == 7 and "links=6" in path.read_text()


def test_modes_has_chain_keys(capsys):
    code, out, _ = run(capsys, "modes", "--json", "-")
    data = json.loads(out)
    assert code == 0
    assert data["chain_error_pct"] == pytest.approx(0.0, abs=0.3) and data["mac"] > 0.999


def test_simulate_backstepping_reports_lambda_and_gains(capsys):
    code, out, err = run(capsys, "simulate", "--plant", "analytic", "--duration", "0.2",
                         "--poles", "-8,-5+5j,-5-5j", "--json", "-")
    assert code == 0, err
    p = json.loads(out)["params"]
    assert p["controller"] == "backstepping" and p["poles"] == ["-8+0j", "-5+5j", "-5-5j"]
    assert len(p["lambda"]) == 4 and p["lambda"][1] == 1.0
    for key in ("k", "eps", "K1", "eta1", "eta2", "spool_limit"):
        assert key in p


@pytest.mark.parametrize(("poles", "match"), [("1,-3+5j,-3-5j", "open left half plane"),
                                              ("-1,-2+1j,-2+2j", "conjugate pairs"),
                                              ("-1,x", "not a list of complex numbers")])
def test_simulate_bad_poles(capsys, poles, match):
    code, _, err = run(capsys, "simulate", "--poles", poles)
    assert code == 2 and match in err and len(err.strip().splitlines()) == 1


def test_simulate_observer_flags(capsys):
    code, out, err = run(capsys, "simulate", "--duration", "0.1", "--observer", "off",
                         "--identify", "on", "--json", "-")
    assert code == 0, err
    p = json.loads(out)["params"]
    assert p["observer"] is False and p["identify"] is True
    assert p["payload_used_kg"] == pytest.approx(400.0, abs=0.5) and "EI_scale" in p
    code, _, err = run(capsys, "simulate", "--controller", "open-loop", "--observer", "on")
    assert code == 2 and "--observer applies to --controller backstepping" in err
    code, _, err = run(capsys, "simulate", "--controller", "crane", "--poles", "-5,-3+5j,-3-5j")
    assert code == 2 and "--poles applies to" in err and "crane" in err


def test_the_console_script_asks_for_one_blas_thread_unless_told(monkeypatch):
    from mjflex import cli

    for name in cli.BLAS_THREADS:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("MKL_NUM_THREADS", "3")  # the user's choice stays
    cli.single_threaded_blas()
    import os

    assert os.environ["OPENBLAS_NUM_THREADS"] == "1"
    assert os.environ["MKL_NUM_THREADS"] == "3"


# --- the registries (mjflex.registry): what each entry says is what its class does ----------


@pytest.mark.parametrize("name", ["backstepping", "sliding-mode", "open-loop", "crane"])
def test_each_controller_entry_says_what_its_controller_takes(name):
    import dataclasses

    from mjflex.registry import CONTROLLERS
    from mjflex.simulate import RunSpec, make_controller

    entry = CONTROLLERS[name]
    controller = make_controller(RunSpec(controller=name))
    assert type(controller) is entry.factory_callable()
    assert hasattr(controller, "compiled_law") == entry.tick_loop
    fields = {f.name for f in dataclasses.fields(controller.config)}
    assert {"poles", "observer", "identify"} <= fields if entry.surface else not (
        {"poles", "observer", "identify"} & fields)
    for option, value, takes in (("ei_scale", 0.95, False),  # a belief, not an option
                                 ("spool", 1e-4, entry.spool)):
        spec = RunSpec(controller=name, options={option: value})
        if takes:
            make_controller(spec)
        else:
            with pytest.raises(ValueError, match=f"unknown {name} option '{option}'"):
                make_controller(spec)


def test_each_plant_entry_makes_its_plant_and_only_the_papers_join_its_verdicts():
    from mjflex import Params, registry
    from mjflex.plants import make_plant
    from mjflex.scenarios import paper_scenarios
    from mjflex.simulate import RunSpec

    for name, entry in registry.PLANTS.items():
        plant = make_plant(name, Params())
        assert type(plant) is registry.load_factory(entry.factory)
        assert RunSpec(plant=name).estimation() == (entry.estimates, entry.estimates)
    assert registry.PAPER_PLANTS == ("mujoco", "analytic")
    assert {run.spec.plant for sc in paper_scenarios() for run in sc.runs} == {"mujoco",
                                                                             "analytic"}
    with pytest.raises(ValueError, match="plant must be one of mujoco, analytic, got 'lego'"):
        make_plant("lego", Params())
    assert registry.default_controller("paper") == "backstepping"
    assert registry.default_controller("realistic") == "crane"


def test_a_new_controller_and_plant_are_one_registry_entry_each(capsys, monkeypatch):
    # the parser's choices, simulate and make_plant read the registry; reproduce's paper
    # scenarios stay on the paper's two plants
    from mjflex import registry
    from mjflex.scenarios import paper_scenarios

    monkeypatch.setitem(registry._CONTROLLERS, "step", registry.ControllerEntry(
        "step", "mjflex.controllers.open_loop:OpenLoopStep", "a test entry", spool=True))
    monkeypatch.setitem(registry._PLANTS, "one-mode", registry.PlantEntry(
        "one-mode", "mjflex.plants.analytic_plant:AnalyticPlant", "a test entry"))
    code, out, err = run(capsys, "simulate", "--controller", "step", "--plant", "one-mode",
                         "--spool", "2e-5", "--duration", "0.05", "--json", "-")
    assert code == 0, err
    rec = json.loads(out)
    assert rec["params"]["plant"] == "analytic" and rec["params"]["open_loop_spool_m"] == 2e-5
    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    assert "{backstepping,sliding-mode,open-loop,crane,pid,step}" in capsys.readouterr().out
    assert {run.spec.plant for sc in paper_scenarios() for run in sc.runs} == {"mujoco",
                                                                             "analytic"}


def test_the_fully_open_move_time_on_a_model_is_the_single_booms_on_its_mjcf():
    # one definition (mjflex.simulate.fully_open_move_time) for the single boom and any model:
    # on the single boom's own MJCF it is the single boom's, to the tick (issue 21's realistic:
    # 1.479 s at 400 kg measured, the 1.48 s its flow_gain source states; 1.57 s before)
    import math
    from pathlib import Path

    from mjflex.presets import preset_params
    from mjflex.simulate import fully_open_move_time

    p = preset_params("realistic")
    model = Path(__file__).resolve().parents[1] / "models" / "flexarm.xml"
    a, b = math.radians(30.0), math.radians(60.0)
    single = fully_open_move_time(p, "mujoco", a, b, 4.0)
    assert single == pytest.approx(1.48, abs=0.005)
    assert fully_open_move_time(p, "mujoco", a, b, 4.0, model=model) == single
    with pytest.warns(RuntimeWarning, match="a model runs on the mujoco plant"):
        assert fully_open_move_time(p, "analytic", a, b, 4.0, model=model) is None


@pytest.mark.parametrize("command", ["simulate", "sweep"])
def test_a_scenario_file_is_read_once(capsys, monkeypatch, tmp_path, command):
    import mjflex.timeline as timeline

    path = tmp_path / "two.toml"
    path.write_text("duration = 0.1\n[[moves]]\nat = 0.0\ntheta = 40.0\n[[moves]]\nat = 0.05\n"
                    "theta = 35.0\n")
    reads = []
    read = timeline.load_scenario
    monkeypatch.setattr(timeline, "load_scenario", lambda p: reads.append(p) or read(p))
    code, _, err = run(capsys, command, "--plant", "analytic", "--scenario", str(path),
                       "--quiet")
    assert code == 0, err
    assert reads == [str(path)]
