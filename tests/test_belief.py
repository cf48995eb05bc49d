"""Belief and truth (issue 22, DESIGN "Belief and truth"): the plant runs on the truth, the
controller designs from its belief and its sensors, and nothing it holds reaches the plant."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from mjflex.belief import believe, default_belief, read_belief_file
from mjflex.cli import main
from mjflex.controllers.base import Setup
from mjflex.controllers.crane import CraneController
from mjflex.errors import ParameterError
from mjflex.params import UNCERTAIN, ParamError, Params
from mjflex.plants import MujocoPlant
from mjflex.presets import preset_params
from mjflex.rollout import rollout
from mjflex.simulate import RunSpec, record, run


def test_the_default_belief_is_the_truth_of_known_names_and_the_presets_of_uncertain_ones():
    nominal = preset_params("realistic")
    truth = nominal.replace(beta_e=0.8e9, flow_gain=nominal.hydraulics.flow_gain * 1.1,
                            payload=0.0, supply_pressure=2.2e7, friction_coulomb=5000.0,
                            friction_static=7000.0)
    b = default_belief(truth, "realistic")
    told, nom, real = b.params.flat(), nominal.flat(), truth.flat()
    for name in Params.field_names():
        assert told[name] == (nom[name] if name in UNCERTAIN else real[name]), name
        assert b.source[name] == ("preset" if name in UNCERTAIN else "known")
    assert told["payload"] == nom["payload"]  # only the nominal: the controller measures it


def test_later_sources_win_and_each_value_keeps_where_it_came_from():
    b = default_belief(preset_params("realistic"), "realistic")
    b = believe(b, {"beta_e": 1.0e9, "EI": 9e7}, "file")
    b = believe(b, {"beta_e": 1.2e9}, "--belief")
    assert b.params.hydraulics.beta_e == 1.2e9 and b.source["beta_e"] == "--belief"
    assert b.params.boom.EI == 9e7 and b.source["EI"] == "file"
    with pytest.raises(ParamError, match="beta_e"):
        believe(b, {"beta_e": -1.0}, "--belief")


def _commands(belief: Params | None) -> np.ndarray:
    truth = preset_params("realistic")
    traj = rollout(MujocoPlant(truth), CraneController(), theta0=math.radians(30),
                   theta_final=math.radians(40), duration=0.3, belief=belief)
    return traj.spool_cmd


def test_the_same_truth_with_two_beliefs_gives_different_commands():
    nominal = default_belief(preset_params("realistic"), "realistic").params
    low = nominal.replace(flow_gain=nominal.hydraulics.flow_gain * 0.8)
    a, b = _commands(nominal), _commands(low)
    assert np.all(np.isfinite(a)) and np.all(np.isfinite(b))
    # the believed gain sets both the planned speed (the fully open valve's rate) and the
    # opening asked for it: the commands differ by far more than the sensors' noise moves them
    assert np.max(np.abs(b - a)) > 0.05 * np.max(np.abs(a))
    assert np.array_equal(_commands(nominal), a)  # and the same belief gives the same ones


def _reaches(root, targets) -> bool:
    """Whether any of ``targets`` is reachable from ``root`` through instance attributes and
    containers (functions, modules and classes are not followed: they reach everything)."""
    seen, todo = set(), [root]
    ids = {id(t) for t in targets}
    while todo:
        obj = todo.pop()
        if id(obj) in seen:
            continue
        seen.add(id(obj))
        if id(obj) in ids:
            return True
        if isinstance(obj, (str, bytes, int, float, bool, type(None), np.ndarray, type)):
            continue
        if isinstance(obj, dict):
            todo.extend(obj.keys())
            todo.extend(obj.values())
        elif isinstance(obj, (list, tuple, set, frozenset)):
            todo.extend(obj)
        elif dataclasses.is_dataclass(obj) or hasattr(obj, "__dict__") or hasattr(obj,
                                                                                "__slots__"):
            if callable(obj) and not hasattr(obj, "__dict__"):
                continue
            todo.extend(getattr(obj, "__dict__", {}).values())
            for slot in getattr(type(obj), "__slots__", ()):
                if hasattr(obj, slot):
                    todo.append(getattr(obj, slot))
    return False


@pytest.mark.parametrize("name", ["crane", "backstepping", "open-loop"])
def test_a_controller_runs_with_no_way_to_reach_the_plant(name):
    from mjflex.registry import controller_entry

    spec = RunSpec(params=preset_params("realistic"), controller=name, duration=0.2,
                   theta_final=math.radians(40), preset="realistic")
    plant = MujocoPlant(spec.params)
    controller = controller_entry(name).factory_callable()()
    seen: list[Setup] = []
    reset = controller.reset

    def spy(setup: Setup) -> None:
        seen.append(setup)
        reset(setup)

    controller.reset = spy
    rollout(plant, controller, theta0=spec.theta0, theta_final=spec.theta_final,
            duration=spec.duration, belief=spec.controller_belief().params)
    assert {f.name for f in dataclasses.fields(Setup)} == {
        "params", "theta0", "theta_final", "initial", "plant", "at_rest"}
    assert seen[0].params is not plant.params
    assert seen[0].params.hydraulics.beta_e == preset_params("realistic").hydraulics.beta_e
    del controller.reset
    assert not _reaches(controller, [plant, plant.params, plant.model, plant.data,
                                     plant.stepper])


def test_a_run_reports_its_belief_and_where_each_value_came_from(tmp_path):
    truth = preset_params("realistic").replace(beta_e=0.9e9)
    spec = RunSpec(params=truth, controller="open-loop", plant="analytic", duration=0.05,
                   preset="realistic", belief={"EI": 9.5e7}, belief_source={"EI": "scenario"})
    rec = record(run(spec))
    assert rec["belief"]["beta_e"] == preset_params("realistic").hydraulics.beta_e
    assert rec["params"]["beta_e"] == 0.9e9  # the plant ran on the truth
    assert rec["belief"]["EI"] == 9.5e7 and rec["belief_source"]["EI"] == "scenario"
    assert rec["belief_source"]["area_bore"] == "known"
    path = tmp_path / "run.json"
    path.write_text(json.dumps(rec))
    assert read_belief_file(path)["EI"] == 9.5e7  # a run's JSON is a belief file


def test_the_cli_tells_the_belief_in_its_order_file_scenario_then_flag(tmp_path, capsys):
    (tmp_path / "told.json").write_text(json.dumps(
        {"belief": {"beta_e": 1.1e9, "EI": 9e7, "leakage": 0.0}}))
    (tmp_path / "s.toml").write_text(
        "preset = 'realistic'\nduration = 0.05\n[belief]\nEI = 9.2e7\nleakage = 1e-15\n"
        "[[moves]]\nat = 0.0\ntheta = 35.0\n")
    out = tmp_path / "out.json"
    assert main(["simulate", "--plant", "analytic", "--controller", "open-loop",
                 "--scenario", str(tmp_path / "s.toml"), "--belief-file",
                 str(tmp_path / "told.json"), "--belief", "leakage=2e-15", "--json", str(out),
                 "--quiet"]) == 0
    rec = json.loads(out.read_text())
    assert (rec["belief"]["beta_e"], rec["belief_source"]["beta_e"]) == (1.1e9, "file")
    assert (rec["belief"]["EI"], rec["belief_source"]["EI"]) == (9.2e7, "scenario")
    assert (rec["belief"]["leakage"], rec["belief_source"]["leakage"]) == (2e-15, "--belief")


@pytest.mark.parametrize("argv, words", [
    (["--belief", "beta_e"], "NAME=VALUE"),
    (["--belief", "bet_e=1e9"], "did you mean 'beta_e'"),
    (["--belief", "beta_e=-1"], "beta_e must be >="),
    (["--belief-file", "/nonexistent/b.json"], "no such file"),
])
def test_a_bad_belief_is_refused_with_exit_2_naming_it(argv, words, capsys):
    assert main(["simulate", "--plant", "analytic", "--duration", "0.05", *argv]) == 2
    assert words in capsys.readouterr().err


@pytest.mark.parametrize("text, words", [
    ("not json", "not a JSON file"),
    ('{"params": {}}', "no 'belief' object"),
    ('{"belief": {"beta_e": "x"}}', "beta_e must be a number"),
    ('{"belief": {"beta_e": true}}', "beta_e must be a number"),
    ('{"belief": {"nope": 1}}', "unknown parameter"),
])
def test_a_bad_belief_file_names_the_file_and_the_entry(tmp_path, text, words):
    path = tmp_path / "b.json"
    path.write_text(text)
    with pytest.raises(ParameterError, match=words):
        read_belief_file(path)


def test_a_belief_file_tells_the_uncertain_values_only(tmp_path):
    # a run's JSON holds every parameter: the known ones are the crane as built (the truth's)
    # and the run's own settings (its control rate, its step), which no file overrides
    path = tmp_path / "b.json"
    path.write_text(json.dumps({"belief": {"beta_e": 1.1e9, "control_rate": 500.0,
                                           "area_bore": 1e-3}}))
    assert read_belief_file(path) == {"beta_e": 1.1e9}


@pytest.mark.parametrize("name", ["control_rate", "timestep", "seed", "sensor_noise"])
def test_a_run_setting_is_no_belief(name, capsys):
    assert main(["simulate", "--plant", "analytic", "--duration", "0.05",
                 "--belief", f"{name}=1"]) == 2
    assert "is a setting of the run" in capsys.readouterr().err


@pytest.mark.parametrize("path", ["/dev/zero", "/"])
def test_a_belief_file_that_is_not_a_regular_file_is_refused_at_once(path):
    with pytest.raises(ParameterError, match="not a regular file"):
        read_belief_file(path)


@pytest.mark.parametrize("table", ["belief = 5", "set = 5", "belief = true"])
def test_a_scenario_table_that_is_not_a_table_is_refused(tmp_path, table, capsys):
    (tmp_path / "s.toml").write_text(f"{table}\n[[moves]]\nat = 0.0\ntheta = 35.0\n")
    assert main(["simulate", "--plant", "analytic", "--duration", "0.05", "--scenario",
                 str(tmp_path / "s.toml")]) == 2
    assert "must be a table" in capsys.readouterr().err
