"""docs/extending.md runs as it stands: its files written, its Python blocks run in order, and the
registry's plug-in entry point refuses what it cannot honour."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

from mjflex import registry

DOC = Path(__file__).resolve().parents[1] / "docs" / "extending.md"
FILE_LINE = re.compile(r"# ([\w/]+\.py)\n")


def _blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S)


@pytest.fixture
def clean_registry():
    plants, controllers = dict(registry._PLANTS), dict(registry._CONTROLLERS)
    yield
    for table, saved in ((registry._PLANTS, plants), (registry._CONTROLLERS, controllers)):
        table.clear()
        table.update(saved)


def test_the_extension_guide_runs_as_written(tmp_path, monkeypatch, clean_registry):
    blocks = _blocks()
    files = [b for b in blocks if FILE_LINE.match(b)]
    assert [FILE_LINE.match(b).group(1) for b in files] == ["my_controllers.py", "my_plants.py"]
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    namespace: dict = {"__name__": "extending_md"}
    try:
        for block in blocks:
            match = FILE_LINE.match(block)
            if match:
                (tmp_path / match.group(1)).write_text(block, encoding="utf-8")
            else:
                exec(compile(block, str(DOC), "exec"), namespace)
    finally:
        for name in ("my_controllers", "my_plants"):
            sys.modules.pop(name, None)
    # what the guide's runs wrote is what it says they write
    import json

    for name in ("proportional.json", "flow_source.json"):
        rec = json.loads((tmp_path / name).read_text())
        assert rec["params"]["controller"] == "proportional" and rec["failed"] is False
    assert json.loads((tmp_path / "flow_source.json").read_text())["params"]["plant"] == (
        "flow-source")
    assert (tmp_path / "flow_source.csv").stat().st_size > 0


def test_the_guides_numbers_are_the_runs():
    # the prose quotes the proportional loop's run on the paper's arm: settled at 3.65 s,
    # 0.09 deg short, the tip still swinging 0.19 m (metrics of the analytic plant, which is
    # deterministic; the tolerances are the rounding of the quoted digits)
    import math

    from mjflex.metrics import compute_metrics
    from mjflex.params import Params
    from mjflex.plants import AnalyticPlant
    from mjflex.rollout import rollout

    text = DOC.read_text(encoding="utf-8")
    assert "settles 3.65 s into the run, 0.09° short" in text and "swinging 0.19 m" in text
    source = FILE_LINE.sub("", next(b for b in _blocks() if b.startswith("# my_controllers")))
    namespace: dict = {"__name__": "my_controllers_copy"}
    exec(compile(source, "my_controllers.py", "exec"), namespace)
    traj = rollout(AnalyticPlant(Params()), namespace["Proportional"](),
                   theta0=math.radians(30), theta_final=math.radians(60), duration=4.0)
    m = compute_metrics(traj)
    assert m["settling_time_s"] == pytest.approx(3.65, abs=0.005)
    assert m["final_error_deg"] == pytest.approx(-0.09, abs=0.005)
    assert m["residual_vibration_m"] == pytest.approx(0.19, abs=0.005)


@pytest.mark.parametrize("entry, message", [
    (registry.PlantEntry("mujoco", "a:B", "taken"), "plant 'mujoco' is already registered"),
    (registry.PlantEntry("mine", "a:B", "x", paper=True), "paper=True is for the paper's two"),
    (registry.PlantEntry("mine", "no_colon", "x"), "a factory is named 'module:attribute'"),
    (registry.PlantEntry(" ", "a:B", "x"), "a plant's name is a non-empty string"),
    (registry.ControllerEntry("crane", "a:B", "x"), "controller 'crane' is already registered"),
    (registry.ControllerEntry("mine", "a:B", "x", tick_loop=True), "tick_loop=True needs a law"),
    ("crane", "register takes a PlantEntry or a ControllerEntry, got str"),
])
def test_register_refuses_what_it_cannot_honour(entry, message, clean_registry):
    before = (dict(registry.PLANTS), dict(registry.CONTROLLERS))
    with pytest.raises(registry.ParameterError, match=re.escape(message)):
        registry.register(entry)
    assert (dict(registry.PLANTS), dict(registry.CONTROLLERS)) == before
