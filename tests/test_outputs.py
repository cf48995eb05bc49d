"""Outputs that are true (issue 19 item 2): the ``spool`` column is the valve's actual spool,
the command is ``spool_cmd``, the ``*_meas`` columns are what the controller read, and the
metrics say which spool they measure."""

import csv
import math

import numpy as np
import pytest

from mjflex.controllers import OpenLoopStep
from mjflex.metrics import compute_metrics
from mjflex.plants import MujocoPlant
from mjflex.presets import preset_params
from mjflex.rollout import READINGS, SIGNALS, rollout
from mjflex.simulate import RunSpec, run, write_csv

DEG = math.radians


class Recorder(OpenLoopStep):
    """The open-loop step that keeps what it was given each tick (a controller's view)."""

    def __init__(self) -> None:
        super().__init__(spool=5e-4)
        self.seen: list[tuple[float, float, float, float]] = []

    def __call__(self, obs):
        self.seen.append((obs.theta, obs.tip_deflection, obs.p1, obs.p2))
        return super().__call__(obs)


@pytest.fixture(scope="module")
def realistic_run():
    """The realistic preset (a second-order valve at 30 Hz, sensor noise 3) on the Python tick
    path, with a plant observer: every tick's true spool and what the controller read."""
    params = preset_params("realistic")
    plant, controller, truth = MujocoPlant(params), Recorder(), []
    traj = rollout(plant, controller, theta0=DEG(30), theta_final=DEG(45), duration=0.3,
                   on_tick=lambda obs, spool, diag: truth.append(obs.spool))
    return traj, controller, np.array(truth)


def test_the_spool_column_is_the_valves_position(realistic_run):
    traj, _, truth = realistic_run
    np.testing.assert_array_equal(traj.spool, truth)  # the plant's spool at each tick
    # the valve lags its command: at 30 Hz it takes ~10 ms to follow a step
    assert np.max(np.abs(traj.spool - traj.spool_cmd)) > 1e-4
    late = traj.t > 0.2  # and follows it once settled (a steady command since t = 0)
    np.testing.assert_allclose(traj.spool[late], traj.spool_cmd[late], rtol=1e-3)


def test_the_meas_columns_are_what_the_controller_read(realistic_run):
    traj, controller, _ = realistic_run
    seen = np.array(controller.seen)
    for i, name in enumerate(READINGS[1:]):
        np.testing.assert_array_equal(traj.extra[name], seen[:, i], err_msg=name)
    # with sensor noise 3 they differ from the true state by the sensors' σ
    assert 1e-5 < np.std(traj.theta_meas - traj.theta) < 1e-3
    assert 1e4 < np.std(traj.p1_meas - traj.p1) < 1e6


def test_the_csv_has_the_contract_then_the_commands_and_readings(tmp_path):
    result = run(RunSpec(duration=0.05, params=preset_params("realistic"), controller="crane",
                         preset="realistic"))
    path = tmp_path / "run.csv"
    write_csv(result.trajectory, path)
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    head = rows[0]
    assert head[:len(SIGNALS)] == list(SIGNALS)
    assert head[len(SIGNALS):len(SIGNALS) + 3] == ["theta_target", "spool_cmd", "payload"]
    assert head[len(SIGNALS) + 3:len(SIGNALS) + 7] == list(READINGS[1:])
    data = np.array(rows[1:], dtype=float)
    spool, cmd = data[:, head.index("spool")], data[:, head.index("spool_cmd")]
    np.testing.assert_allclose(spool, result.trajectory.spool, rtol=1e-9)
    np.testing.assert_allclose(cmd, result.trajectory.spool_cmd, rtol=1e-9)


def test_metrics_name_the_spool_they_measure():
    """On a made-up run whose command chatters and whose valve does not: the command's metrics
    see the chatter, the valve's do not."""
    result = run(RunSpec(duration=0.1, controller="open-loop", plant="analytic"))
    traj = result.trajectory
    n = traj.t.size
    traj.signals["spool"] = np.full(n, 2e-4)  # the valve, steady
    traj.extra["spool_cmd"] = 2e-4 + 1e-4 * (-1.0) ** np.arange(n)  # the command, chattering
    m = compute_metrics(traj)
    assert m["peak_spool_m"] == pytest.approx(2e-4) and m["spool_reversals_per_s"] == 0.0
    assert m["peak_spool_cmd_m"] == pytest.approx(3e-4)
    span = traj.t[-1] - traj.t[0]
    assert m["spool_cmd_reversals_per_s"] == pytest.approx((n - 2) / span)
    assert m["significant_spool_cmd_reversals_per_s"] == pytest.approx((n - 2) / span)
