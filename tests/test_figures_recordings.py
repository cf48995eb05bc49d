"""Figures and recordings as a user sees them: legends, units, the settling band, the grid's
failures; the recording's payload sphere, its framing of the workspace, its plot units, and
``rerun rrd verify``."""

import math
import os
import re
import subprocess
import sys

import numpy as np
import pytest
import rerun as rr
from matplotlib.text import Text
from rerun.chunk import RrdReader

from mjflex.figures import (
    BAND_GID,
    FAILED_GID,
    grid_figure,
    make_grid_figure,
    make_paper_figure,
    mathtext,
)
from mjflex.params import Params
from mjflex.recording import (
    PAYLOAD_RADIUS,
    blueprint_for,
    display_label,
    log_runs,
    save_recording,
    target_band,
    workspace_bounds,
)
from mjflex.simulate import RunSpec, run

UNIT = re.compile(r"\[[^\]]+\]")


@pytest.fixture(scope="module")
def runs():
    """Two short runs on the analytic plant: (label, trajectory)."""
    out = []
    for label, payload in (("hybrid m_p 0 / analytic", 0.0), ("hybrid m_p 600 / analytic", 600.0)):
        spec = RunSpec(params=Params().replace(payload=payload), plant="analytic", duration=0.3)
        out.append((label, run(spec).trajectory))
    return out


def _texts(fig):
    return [t.get_text() for t in fig.findobj(Text) if t.get_text()]


def _no_code_names(text):
    plain = re.sub(r"\$[^$]*\$", "", text)  # mathtext renders its own subscripts
    return "_" not in plain


# ---------------------------------------------------------------- figures


def test_paper_figure_has_a_legend_units_and_no_underscores(runs):
    fig = make_paper_figure("Fig. 6: hybrid controller, case A, m_p = 0 and 600 kg", runs)
    main = [ax for ax in fig.axes if ax.get_label() != "<colorbar>" and ax.get_ylabel()
            and not ax.get_title().startswith("near")]
    assert len(main) == 6
    assert fig.legends or all(ax.get_legend() for ax in main)
    for ax in fig.axes:  # the inset too
        assert UNIT.search(ax.get_xlabel()) and UNIT.search(ax.get_ylabel()), ax
    ylabels = " ".join(ax.get_ylabel() for ax in main)
    for unit in ("[deg]", "[m]", "[kN·m]", "[mm]", "[MPa]"):
        assert unit in ylabels, unit
    texts = _texts(fig)
    assert all(_no_code_names(t) for t in texts), [t for t in texts if not _no_code_names(t)]
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "hybrid payload 0 kg" in legend and "hybrid payload 600 kg" in legend
    assert any("settling band" in t for t in legend) and any("target" in t for t in legend)


def test_paper_figure_draws_the_target_and_the_settling_band(runs):
    fig = make_paper_figure("case", runs)
    angle = fig.axes[0]
    band = [c for c in angle.collections if c.get_gid() == BAND_GID]
    assert len(band) == 1  # the runs share one target
    ys = np.concatenate([p.vertices[:, 1] for p in band[0].get_paths()])
    traj = runs[0][1]
    target = math.degrees(traj.theta_final)
    half = 0.02 * math.degrees(traj.theta_final - traj.theta0)  # 2 % of the step
    assert ys.min() == pytest.approx(target - half, abs=1e-9)
    assert ys.max() == pytest.approx(target + half, abs=1e-9)
    target_lines = [ln for ln in angle.lines if ln.get_gid() == "target"]
    assert target_lines and np.allclose(target_lines[0].get_ydata(), target)
    # the hold band of DESIGN: 0.2 deg when the target does not move
    _, hold = target_band(_with(traj, theta_final=traj.theta0))
    assert np.allclose(np.degrees(hold), 0.2)


def _with(traj, **changes):
    import dataclasses

    return dataclasses.replace(traj, timeline=None, **changes)


def _cells():
    ok = {"settling_time_s": 1.2, "overshoot_pct": 5.0, "failed": False, "status": "settled"}
    cells = [(mp, beta, dict(ok, settling_time_s=1.0 + mp / 1000 + beta / 1e10))
             for mp in (0.0, 600.0) for beta in (1e9, 2e9)]
    cells[1] = (0.0, 2e9, {"failed": True, "failure": "diverged", "settling_time_s": None})
    cells[2] = (600.0, 1e9, dict(ok, settling_time_s=None, status="not_settled"))
    return cells


def test_grid_figure_marks_the_failures(tmp_path):
    fig = make_grid_figure("Robustness grid", _cells())
    ax = fig.axes[0]
    marks = [p for p in ax.patches if p.get_gid() == FAILED_GID]
    assert len(marks) == 2
    assert {(round(p.get_x() + 0.5), round(p.get_y() + 0.5)) for p in marks} == {(1, 0), (0, 1)}
    cell_texts = [t.get_text() for t in ax.texts]
    assert "failed" in cell_texts and "did not settle" in cell_texts
    assert sum(t.endswith(" s") or " s\n" in t for t in cell_texts) == 2  # the settled two
    assert ax.get_legend() is not None
    assert "[kg]" in ax.get_ylabel() and "[GPa]" in ax.get_xlabel()
    colorbar = [a for a in fig.axes if a is not ax][0]
    assert "[s]" in colorbar.get_ylabel()
    assert all(_no_code_names(t) for t in _texts(fig))
    path = grid_figure("Robustness grid", _cells(), tmp_path / "grid.png")
    assert path.read_bytes().startswith(b"\x89PNG")


def test_labels_in_words():
    assert display_label("grid m_p 0 beta 1e+09 / mujoco") == \
        "grid payload 0 kg, β_e 1 GPa / mujoco"
    assert mathtext("m_p = 400 kg, β_e and T_f") == r"$m_p$ = 400 kg, $\beta_e$ and $T_f$"
    assert mathtext(r"$m_p$ stays") == r"$m_p$ stays"


# ---------------------------------------------------------------- recordings


def _columns(path, entity, component, store=None):
    """Every row of ``component`` on ``entity`` (temporal and static), as Python lists."""
    reader = RrdReader(str(path))
    rows = []
    for chunk in reader.stream(store=store).to_chunks():
        if chunk.entity_path != entity:
            continue
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if name.endswith(component):
                rows += batch.column(name).to_pylist()
    return rows


@pytest.fixture(scope="module")
def recording(runs, tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "run.rrd"
    save_recording(runs[1][1], path)
    return path, runs[1][1]


def test_recording_plots_are_in_the_documented_units(recording):
    path, traj = recording
    theta = np.array(_columns(path, "/plots/theta", "Scalars:scalars"))
    assert theta.shape == (len(traj.t), 4)  # θ, target, band −, band +
    assert np.allclose(theta[:, 0], np.degrees(traj.theta))
    assert np.allclose(theta[:, 3] - theta[:, 1], 0.6)  # 2 % of the 30 deg step
    pressure = np.array(_columns(path, "/plots/pressure", "Scalars:scalars"))
    assert np.allclose(pressure, np.column_stack([traj.p1, traj.p2]) / 1e6)  # MPa
    assert 50 < pressure.max() < 600
    torque = np.array(_columns(path, "/plots/torque", "Scalars:scalars"))
    assert np.allclose(torque[:, 0], traj.torque / 1e3)  # kN·m
    spool = np.array(_columns(path, "/plots/spool", "Scalars:scalars"))
    # the valve's actual spool and the controller's command, mm
    assert np.allclose(spool, np.column_stack([traj.spool, traj.spool_cmd]) * 1e3)
    assert _columns(path, "/plots/spool", "SeriesLines:names") == [["x_v", "x_v command"]]
    z = np.array(_columns(path, "/plots/backstepping/z", "Scalars:scalars")).ravel()
    assert np.allclose(z, traj.extra["z"] / 1e3)
    names = _columns(path, "/plots/pressure", "SeriesLines:names")
    assert names == [["P1", "P2"]]


def test_recording_has_the_payload_sphere_and_the_workspace(recording):
    path, traj = recording
    centres = np.array(_columns(path, "/world/payload", "Ellipsoids3D:centers"))[:, 0, :]
    boom = traj.meta["frames"]["boom"]
    assert np.allclose(centres, boom[:, -1, :], atol=1e-5)  # at the tip in every frame
    half_sizes = np.array(_columns(path, "/world/payload", "Ellipsoids3D:half_sizes"))
    assert half_sizes.shape == (1, 1, 3) and np.allclose(half_sizes, PAYLOAD_RADIUS)  # float32
    mins = np.array(_columns(path, "/world/workspace", "Boxes3D:centers"))[0, 0]
    half = np.array(_columns(path, "/world/workspace", "Boxes3D:half_sizes"))[0, 0]
    lo, hi = mins - half, mins + half
    pts = np.concatenate([boom.reshape(-1, 3), traj.meta["frames"]["pin"], [[0.0, 0, 0]]])
    assert np.all(pts - PAYLOAD_RADIUS >= lo - 1e-6) and np.all(pts + PAYLOAD_RADIUS <= hi + 1e-6)
    for entity, component in (("/world/boom", "LineStrips3D:strips"),
                              ("/world/cylinder", "LineStrips3D:strips"),
                              ("/events", "TextLog:text"), ("/plots/payload", "Scalars:scalars")):
        assert _columns(path, entity, component), entity
    assert _columns(path, "/events", "TextLog:text")[0] == ["move 0: target 60 deg"]


def test_the_default_eye_frames_the_whole_workspace(recording):
    """Every corner of the swept workspace projects inside the eye's picture: rerun's vertical
    field of view is 55 deg (re_view_spatial, ``Eye::DEFAULT_FOV_Y``), and the picture is taken
    as square (the default layout's 3-D view is wider than tall); the eye looks at the
    workspace's centre from in front of the plane the boom moves in, +z up."""
    path, traj = recording
    store = RrdReader(str(path)).blueprints()[0]
    entity = next(iter(_eye_entities(path, store)))
    eye = np.array(_columns(path, entity, "EyeControls3D:position", store)[-1][0])
    look = np.array(_columns(path, entity, "EyeControls3D:look_target", store)[-1][0])
    lo, hi = workspace_bounds([traj])
    assert np.allclose(look, (lo + hi) / 2, atol=1e-5)
    fwd = (look - eye) / np.linalg.norm(look - eye)
    assert fwd[1] > 0.8  # from in front of the x-z plane the boom moves in
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    limit = math.tan(math.radians(55.0) / 2)
    for corner in np.array(np.meshgrid(*zip(lo, hi, strict=True))).T.reshape(-1, 3):
        ray = corner - eye
        depth = ray @ fwd
        x, y = ray @ right / depth, ray @ up / depth
        assert depth > 0 and abs(x) < limit and abs(y) < limit, (corner, x, y, limit)


def _eye_entities(path, store):
    return {c.entity_path for c in RrdReader(str(path)).stream(store=store).to_chunks()
            if any("EyeControls3D:position" in n for n in c.to_record_batch().schema.names)}


def test_several_runs_share_the_reference_and_keep_their_entities(runs, tmp_path):
    path = tmp_path / "two.rrd"
    rec = rr.RecordingStream("mjflex", recording_id="two")
    rec.save(str(path), default_blueprint=blueprint_for([t for _, t in runs]))
    log_runs(rec, runs)
    rec.flush()
    rec.disconnect()
    ref = np.array(_columns(path, "/plots/theta/reference", "Scalars:scalars"))
    assert ref.shape[1] == 3 and np.allclose(ref[:, 0], 60.0)
    for part, name in (("hybrid_m_p_0___analytic", "payload 0 kg"),
                       ("hybrid_m_p_600___analytic", "payload 600 kg")):
        # named by what tells the runs apart (the shared "hybrid" and "/ analytic" left out)
        assert _columns(path, f"/plots/theta/{part}", "SeriesLines:names") == [[name]]
        assert _columns(path, f"/plots/pressure/{part}", "SeriesLines:names") == \
            [[f"{name}: P1", f"{name}: P2"]]
        assert _columns(path, f"/world/{part}/payload", "Ellipsoids3D:centers")
        assert not _columns(path, f"/world/{part}/workspace", "Boxes3D:half_sizes")
    # one box around both runs
    centre = np.array(_columns(path, "/world/workspace", "Boxes3D:centers"))[0, 0]
    lo, hi = workspace_bounds([t for _, t in runs])
    assert np.allclose(centre, (lo + hi) / 2, atol=1e-5)
    colours = {tuple(_columns(path, f"/world/{p}/boom", "LineStrips3D:colors")[0])
               for p in ("hybrid_m_p_0___analytic", "hybrid_m_p_600___analytic")}
    assert len(colours) == 2  # one colour per run


def _rerun_env():
    """rerun's CLI sends no usage data when ``CI`` is set (re_analytics); never forced on."""
    env = {k: v for k, v in os.environ.items() if k != "FORCE_RERUN_ANALYTICS"}
    env["CI"] = "1"
    return env


def test_rrd_verify_passes(recording, tmp_path):
    path, _ = recording
    res = subprocess.run([sys.executable, "-m", "rerun_cli", "rrd", "verify", str(path)],
                         capture_output=True, text=True, env=_rerun_env(), timeout=120)
    assert res.returncode == 0, res.stderr
    assert "without error" in res.stdout + res.stderr
