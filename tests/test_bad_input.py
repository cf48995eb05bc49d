"""A second bad-input round (issue 19, item 5): one test per class of the probe, each over a few
values of its class. Every refusal is one ``mjflex:`` line naming the value, exit 2, before
anything runs; a write that fails while writing is one line, exit 1; SIGTERM is handled as
Ctrl-C is (exit 143), on every sweep engine.

Subprocesses only where the behaviour is the process's (signals, exit statuses of a fresh
interpreter, the time a refusal takes); the rest calls :func:`mjflex.cli.main` in-process.
"""

import json
import math
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest

from mjflex import outputs
from mjflex.cli import build_parser, main
from mjflex.params import MAX_PAYLOAD, ParamError, Params, accepted_range, check_value

FAST = ["--plant", "analytic", "--controller", "open-loop", "--duration", "0.2"]
KNUCKLE = str(Path(__file__).resolve().parents[1] / "models" / "knuckle_boom.xml")


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def refused(capsys, *argv, code=2):
    """The one line of a refused command (exit ``code``), traceback-free."""
    got, _, err = run(capsys, *argv)
    lines = err.strip().splitlines()
    assert got == code, err
    assert len(lines) == 1 and lines[0].startswith("mjflex: error: "), err
    assert "Traceback" not in err
    return lines[0]


def mjflex(*argv):
    """The console script in a fresh interpreter (what a user's shell runs)."""
    return [sys.executable, "-c", "import sys; from mjflex.cli import main; sys.exit(main())",
            *argv]


# --- numbers that overflowed into tracebacks ----------------------------------------------------

@pytest.mark.parametrize(("argv", "match"), [
    (["simulate", *FAST, "--set", "length=1e300"],
     "length must be <= 200 m, got 1e+300; accepted range [0.1, 200] m"),
    (["modes", "--set", "l0=1e308"], "l0 must be <= 100 m, got 1e+308"),
    (["modes", "--set", "links=" + "9" * 400],
     "links must be an integer <= 200, got 9.99999e+399; accepted range [2, 200]"),
    (["modes", "--set", "links=" + "9" * 5000], "links must be an integer, got '99999"),
    (["modes", "--set", "payload=" + "9" * 400], "payload must be finite, got '99999999999"),
    (["modes", "--set", "EI=1e400"], "EI must be finite, got '1e400' (beyond the largest double"),
    (["modes", "--set", "seed=" + "9" * 30], "seed must be an integer <= 9223372036854775807"),
    (["sweep", *FAST, "--set", "EI=1e8,1e300"], "EI must be <= 1e+20 N·m², got 1e+300"),
], ids=["length", "l0", "links-400", "links-5000", "payload-400", "EI-1e400", "seed",
        "sweep-EI"])
def test_huge_numbers_are_refused_not_overflowed(capsys, argv, match):
    line = refused(capsys, *argv)
    assert match in line and len(line) < 400, line


@pytest.mark.parametrize(("override", "match"), [
    ({"payload": 10**400}, r"^payload must be <= 100000 kg .*, got 1e\+400; accepted range"),
    ({"links": 10**400}, r"^links must be an integer <= 200, got 1e\+400"),
    ({"links": 10**5000}, r"^links must be an integer <= 200, got an integer of about 5000 digits"),
    ({"seed": -(10**400)}, r"^seed must be an integer >= 0, got -1e\+400"),
    ({"EI": -(10**400)}, r"^EI must be >= 0.01 N·m², got -1e\+400"),
], ids=["payload", "links", "links-5000", "seed", "EI"])
def test_params_replace_with_a_huge_integer(override, match):
    with pytest.raises(ParamError, match=match):
        Params().replace(**override)


# --- meaningless values accepted, then a garbage run --------------------------------------------

@pytest.mark.parametrize(("argv", "match"), [
    (["simulate", "--preset", "realistic", "--set", "flow_gain=1e3"],
     "flow_gain must be <= 10 m²/(s·√Pa), got 1000"),
    (["simulate", "--preset", "realistic", "--set", "flow_gain=0.5"],  # in range, but 2.25 m³/s
     "flow_gain must be <= 0.222 m²/(s·√Pa) here: above it the fully open valve would pass"),
    (["simulate", *FAST, "--set", "dead_volume=1e3"], "dead_volume must be <= 0.1 m³, got 1000"),
    (["simulate", *FAST, "--set", "friction_coulomb=1e300"],
     "friction_coulomb must be <= 1e+07 N, got 1e+300"),
    (["simulate", *FAST, "--set", "friction_viscous=1e9"], "friction_viscous must be <= 1e+07"),
    (["simulate", "--set", "sensor_noise=1e300"], "sensor_noise must be <= 100, got 1e+300"),
    (["simulate", "--set", "sensor_resolution=1e3"], "sensor_resolution must be <= 100, got 1000"),
    (["simulate", *FAST, "--set", "timestep=1e-9"], "timestep must be >= 1e-07 s, got 1e-09"),
], ids=["flow_gain", "valve-flow", "dead_volume", "coulomb", "viscous", "noise", "resolution",
        "timestep"])
def test_values_outside_a_parameters_range_are_refused_up_front(capsys, argv, match):
    assert match in refused(capsys, *argv)


def test_every_preset_lies_inside_the_ranges_and_every_range_is_finite():
    from mjflex.presets import PRESETS, preset_params

    for preset in PRESETS:
        for name, value in preset_params(preset).flat().items():
            check_value(name, value)
    for name in Params.field_names():
        _, f = Params.field_info(name)
        if "range" in f.metadata:
            low, high = f.metadata["range"]
            assert math.isfinite(low) and math.isfinite(high) and low <= high, name
        else:
            assert isinstance(f.default, (bool, str)), f"{name} declares no range"


def test_params_shows_the_range_of_every_parameter(capsys):
    code, out, _ = run(capsys, "params", "--json", "-")
    rows = {r["name"]: r for r in json.loads(out)}
    assert code == 0 and set(rows) == set(Params.field_names())
    assert rows["length"]["range"] == [0.1, 200.0] and rows["length"]["range_text"] == "[0.1, 200]"
    assert rows["spool_max"]["range"] == [1e-6, 0.1]
    assert rows["relief_gain"]["range_text"] == "(0, 1e-06]"  # 0 itself is refused
    assert rows["mount"]["range"] == ["hub", "beam"] and rows["counterbalance"]["range"] == [
        False, True]
    assert rows["payload"]["range"] == [0.0, MAX_PAYLOAD]
    code, out, _ = run(capsys, "params")
    header = out.splitlines()[0].split()
    assert header == ["name", "group", "unit", "default", "range", "knowledge", "source"]
    line = next(row for row in out.splitlines() if row.startswith("dead_volume "))
    assert "[1e-06, 0.1]" in line and accepted_range("dead_volume") == "[1e-06, 0.1]"


@pytest.mark.parametrize(("event", "match"), [
    ("payload = 2e5", "events[0].payload must be <= 100000 kg, got 200000"),
    ("payload = 1e300", "events[0].payload must be <= 100000 kg, got 1e+300"),
    (f"payload = {'9' * 400}", "events[0].payload must be finite, got 9.99999e+399"),
    ("tip_force = [0.0, -1e300]", "events[0].tip_force[1] must be >= -1e+07 N, got -1e+300"),
], ids=["2e5", "1e300", "400-digit", "tip-force"])
def test_a_scenario_event_beyond_the_caps_is_refused_with_its_key(capsys, tmp_path, event,
                                                                   match):
    path = tmp_path / "s.toml"
    path.write_text(f"[[moves]]\nat = 0.0\ntheta = 60.0\n[[events]]\nat = 0.1\n{event}\n")
    line = refused(capsys, "simulate", *FAST, "--scenario", str(path))
    assert match in line and str(path) in line, line


@pytest.mark.parametrize(("option", "degrees", "start"), [
    ("--theta0", "200", "--theta0 200 deg is outside what the cylinders' strokes allow on "),
    ("--theta-final", "180", "--theta-final 180 deg is outside what the cylinders' strokes "),
    ("--theta0", "-10", "initial angle -10 deg puts cyl_boom at y = 1.363 m, outside its stroke"),
    ("--theta-final", "75", "target angle 75 deg puts cyl_boom at y = 2.612 m, outside its "),
], ids=["theta0-200", "final-180", "theta0--10", "final-75"])
def test_model_angles_beyond_the_cylinders_stroke_are_refused_with_the_range(capsys, option,
                                                                              degrees, start):
    # 200 and 180 deg put every cylinder inside its stroke (the length is periodic and mirrored
    # in the angle) at poses no move from the keyframe reaches: they ran before, and diverged
    line = refused(capsys, "simulate", "--model", KNUCKLE, option, degrees, "--duration", "0.1")
    assert line.startswith(f"mjflex: error: {start}"), line
    assert "its root joint moves within -4.71 .. 74.23 deg from the keyframe's 30 deg" in line


def test_a_failed_min_move_time_side_run_is_null_with_a_note(monkeypatch):
    from mjflex import move_time
    from mjflex.interface import SimulationError

    class Diverging:
        """A plant whose fully open valve run diverges at its third tick."""

        end_stop_time = 0.0

        def __init__(self, *args):
            self.ticks = 0

        def reset(self, theta0):
            return type("Obs", (), {"t": 0.0, "theta": theta0})()

        def advance(self, spool):
            self.ticks += 1
            if self.ticks == 3:
                raise SimulationError("simulation diverged at t=0.0030 s: theta=1e+30")
            return type("Obs", (), {"t": 0.001 * self.ticks, "theta": 0.5})()

    monkeypatch.setattr(move_time, "make_plant", Diverging)
    move_time._fully_open_move_time.cache_clear()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        value = move_time.fully_open_move_time(Params(), "mujoco", 0.5, 1.0, 1.0)
    move_time._fully_open_move_time.cache_clear()
    assert value is None
    texts = [str(w.message) for w in caught]
    assert texts == ["min_move_time_s is null: the fully open valve's side run (28.65 -> 57.3 "
                     "deg) failed at t = 0.002 s: simulation diverged at t=0.0030 s: "
                     "theta=1e+30"], texts


def test_a_side_run_failure_reaches_the_runs_json_not_a_traceback(capsys, monkeypatch):
    from mjflex import move_time

    note = "min_move_time_s is null: the fully open valve's side run failed: diverged"
    monkeypatch.setattr(move_time, "_fully_open_move_time", lambda *args: (None, note))
    code, out, err = run(capsys, "simulate", "--preset", "realistic", *FAST, "--json", "-")
    rec = json.loads(out)
    assert code == 0 and rec["min_move_time_s"] is None, err
    assert any(note in w for w in rec["warnings"]), rec["warnings"]


@pytest.mark.parametrize(("scale", "match"), [
    (1e-300, "EI must be >= 0.01 N·m², got 1e-292"),  # the noise read as a sag of 1e297 m
    (ValueError("cannot calibrate EI from a tip deflection of 0 m (the model sags -0.0058 m)"),
     "cannot calibrate EI from a tip deflection of 0 m"),  # a quantum larger than the sag
], ids=["noise", "resolution"])
def test_a_calibration_the_sensors_defeat_blames_the_sensors_not_ei(capsys, monkeypatch, scale,
                                                                    match):
    # Why sensor_noise 1e300 once blamed EI: the controller calibrates its model's EI at rest by
    # the measured tip sag (EI x modelled / measured sag); a reading of 1e297 m made that EI
    # 1e-290, and the parameter check of the controller's model (not the user's) refused it.
    # Out-of-range sensors are refused up front now; what the sensors still defeat is told so.
    from mjflex.controllers import model_based

    def calibrate(arm, theta, tip):
        if isinstance(scale, Exception):
            raise scale
        return scale

    monkeypatch.setattr(model_based, "calibrate_stiffness", calibrate)
    line = refused(capsys, "simulate", "--duration", "0.1", "--set", "sensor_noise=50")
    assert line.startswith("mjflex: error: --controller backstepping cannot fit its model at rest "
                           "to the sensors' readings (--identify: payload identification and EI "
                           "calibration; sensor_noise 50, sensor_resolution 0): "), line
    assert match in line and line.endswith("lower sensor_noise or sensor_resolution, or use "
                                           "--identify off"), line


# --- runs with no end: capped up front, naming the option ---------------------------------------

@pytest.mark.parametrize(("argv", "match"), [
    (["simulate", *FAST[:4], "--duration", "1000", "--set", "timestep=1e-7"],
     "--duration 1000 s at timestep 1e-07 s is 1e+10 physics steps, beyond the cap of 1e+09 per "
     "run"),
    (["sweep", *FAST[:4], "--duration", "200", "--set", "timestep=1e-7,1e-4"],
     "at most 100 s at this timestep, or set timestep >= 2e-07 s"),
    (["bench", "--duration", "0.1", "--repeats", "1000000000"],
     "argument --repeats: must be <= 100 (each is a whole run), got 1000000000"),
    (["bench", "--duration", "100", "--repeats", "50"], "--repeats 50 x --duration 100 s would "
                                                        "simulate 5200 s"),
    (["sweep", *FAST, "--set", "payload=0,1", "--workers", "100000"],
     "argument --workers: must be <= 1024 (processes on one machine), got 100000"),
], ids=["steps", "sweep-steps", "repeats", "bench-total", "workers"])
def test_runs_with_no_end_are_refused_naming_the_option(capsys, argv, match):
    assert match in refused(capsys, *argv)


@pytest.mark.parametrize(("moves", "events", "match"), [
    (1001, 0, "moves must be at most 1000 entries"),
    (1, 1001, "events must be at most 1000 entries"),
    (30000, 0, "is larger than 1 MiB (a scenario is a few kB of moves and events)"),
], ids=["moves", "events", "bytes"])
def test_a_scenario_is_capped_in_moves_events_and_size(capsys, tmp_path, moves, events, match):
    path = tmp_path / "many.toml"
    text = "duration = 3600.0\n" + "".join(f"[[moves]]\nat = {i}.0\ntheta = 40.0\n"
                                           for i in range(moves))
    text += "".join(f"[[events]]\nat = 1.0\npayload = {i % 600}.0\n" for i in range(events))
    path.write_text(text)
    start = time.monotonic()
    assert match in refused(capsys, "simulate", *FAST[:4], "--scenario", str(path))
    assert time.monotonic() - start < 5.0


# --- hostile files -------------------------------------------------------------------------------

@pytest.mark.parametrize(("content", "match"), [
    ("a = " + "[" * 5000 + "]" * 5000 + "\n", "nests arrays or tables deeper than the TOML parser"),
    ("a = " + "{b = " * 3000 + "1" + "}" * 3000 + "\n", "nests arrays or tables deeper"),
    (b"\xde\xad\xbe\xef" * 700, "is not UTF-8 text"),
    ("[[moves]]\nat = 0.0\ntheta = " + "9" * 5000 + "\n", "holds an integer of more than 4300 "
                                                       "digits"),
    ("[set]\npayload = [" + "1, " * 50000 + "1]\n[[moves]]\nat = 0.0\ntheta = 60.0\n",
     "scenario [set]: payload must be a number, a string or a boolean, got [1, 1, 1"),
], ids=["arrays", "tables", "bytes", "5000-digit", "huge-array"])
def test_hostile_scenario_files_are_one_line(capsys, tmp_path, content, match):
    path = tmp_path / "s.toml"
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    line = refused(capsys, "simulate", *FAST, "--scenario", str(path))
    assert match in line and len(line) < 400, line


@pytest.mark.parametrize(("source", "match"), [
    ("/dev/zero", "scenario '/dev/zero' is larger than 1 MiB"),
    ("DIR", "cannot read scenario"),
    ("LONG", "file name too long"),
], ids=["dev-zero", "directory", "long-name"])
def test_a_scenario_that_is_not_a_file_is_one_line(capsys, tmp_path, source, match):
    path = {"DIR": str(tmp_path), "LONG": str(tmp_path / ("s" * 300))}.get(source, source)
    start = time.monotonic()
    assert match in refused(capsys, "simulate", *FAST, "--scenario", path)
    assert time.monotonic() - start < 5.0


RESUME = ["sweep", *FAST, "--set", "payload=0,1", "--json", "g.json", "--resume"]


@pytest.mark.parametrize(("content", "match"), [
    ("[1, 2]\n", 'line 1 is not a finished sweep point (not an object {"key": text, "record": '
                 'object})'),
    ('{"key": 5, "record": {"params": {}}}\n', "line 1 is not a finished sweep point"),
    ('{"key": "k", "record": 3}\n', "line 1 is not a finished sweep point"),
    ('{"key": "k", "record": {"params": {}, "settling_time_s": "soon"}}\n',
     "settling_time_s must be a number or null, got 'soon'"),
    ('{"key": "k", "record": {"params": {}}}\n{"key": "k", "record": {"params": {}, "failure": 5}}'
     '\n', "line 2 is not a finished sweep point (failure must be text or null, got 5)"),
    (b"\x8f\x00\xff" * 1000 + b"\n", "line 1 is not a finished sweep point"),
    ("DIR", "cannot write 'g.json.partial.jsonl': is a directory (give a file name)"),
    ("ZERO", "'g.json.partial.jsonl' is not a file (a sweep keeps its finished points in a "
             "regular file"),
], ids=["list", "key-type", "record-type", "settling-type", "failure-type", "bytes", "directory",
        "dev-zero"])
def test_a_corrupt_resume_file_is_one_line_naming_it(capsys, tmp_path, monkeypatch, content,
                                                      match):
    monkeypatch.chdir(tmp_path)
    part = tmp_path / "g.json.partial.jsonl"
    if content == "DIR":
        part.mkdir()
    elif content == "ZERO":
        part.symlink_to("/dev/zero")
    else:
        part.write_bytes(content if isinstance(content, bytes) else content.encode())
    line = refused(capsys, *RESUME)
    assert line.startswith("mjflex: error: --json 'g.json': 'g.json.partial.jsonl'") or \
        content == "DIR", line
    assert match in line, line
    assert not (tmp_path / "g.json").exists()
    # the same file without --resume: refused the same way, not run over
    assert match in refused(capsys, *RESUME[:-1])


def test_a_torn_last_line_of_a_resume_file_runs_again(capsys, tmp_path, monkeypatch):
    """What a killed writer leaves (its last line cut short) is not corruption: that point runs
    again, the finished ones are kept."""
    monkeypatch.chdir(tmp_path)
    assert main(["sweep", *FAST, "--set", "payload=0", "--json", "first.json", "--quiet"]) == 0
    rec = json.loads((tmp_path / "first.json").read_text())[0]
    from mjflex.simulate import RunSpec
    from mjflex.sweep import point_key, specs_for

    base = RunSpec(controller="open-loop", plant="analytic", duration=0.2)
    key = point_key(specs_for(base, [{"payload": 0.0}])[0])
    line = json.dumps({"key": key, "record": {**rec, "marker": 1}})
    (tmp_path / "g.json.partial.jsonl").write_text(line + "\n" + line[:40])
    code, _, err = run(capsys, *RESUME)
    assert code == 0 and "resuming: 1 of 2 points already done" in err, err
    got = json.loads((tmp_path / "g.json").read_text())
    assert got[0]["marker"] == 1 and "marker" not in got[1]


# --- paths ------------------------------------------------------------------------------------

LONG_NAME = "n" * 300
LONG_PATH = "/tmp/" + "d/" * 2500 + "x.json"


@pytest.mark.parametrize(("argv", "match"), [
    (["simulate", *FAST, "--json", LONG_NAME + ".json"],
     "cannot write 'nnnn"),
    (["simulate", *FAST, "--csv", LONG_NAME + ".csv"], "(304 characters): file name too long "
                                                       "(304 bytes in one name; at most 255)"),
    (["simulate", *FAST, "--rrd", LONG_NAME + ".rrd"], "file name too long"),
    (["simulate", *FAST, "--json", LONG_PATH], "path too long (5011 bytes; at most 4095)"),
    (["model", "--out", LONG_PATH], "path too long"),
    (["sweep", *FAST, "--set", "payload=0,1", "--json", "j" * 245 + ".json"],
     ".json.partial.jsonl' (264 characters): file name too long (264 bytes in one name; at "
     "most 255)"),
    (["reproduce", "--out", LONG_NAME], "cannot write --out 'nnnn"),
    (["simulate", "--model", LONG_NAME + ".xml"], "cannot read --model 'nnnn"),
    (["simulate", *FAST, "--scenario", LONG_PATH], "cannot read scenario '/tmp/d/d/d"),
], ids=["json", "csv", "rrd", "path", "model-out", "sweep-partial", "reproduce-out", "model",
        "scenario"])
def test_over_long_names_and_paths_are_refused_up_front(capsys, tmp_path, monkeypatch, argv,
                                                         match):
    monkeypatch.chdir(tmp_path)
    line = refused(capsys, *argv)
    assert match in line and len(line) < 300, line
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("option", ["--json", "--csv", "--rrd"])
def test_a_full_device_is_one_line_exit_1(capsys, option):
    line = refused(capsys, "simulate", *FAST, option, "/dev/full", "--quiet", code=1)
    assert line == "mjflex: error: cannot write '/dev/full': no space left on device"


# --- signals -----------------------------------------------------------------------------------

def _session_processes(sid):
    """Pids of the processes still in session ``sid`` (a command started in its own)."""
    out = subprocess.run(["ps", "-eo", "pid=,sid="], capture_output=True, text=True,
                         check=True).stdout
    return [int(p) for p, s in (line.split() for line in out.splitlines()) if int(s) == sid]


def _stop_a_sweep(tmp_path, engine, signum, to_group):
    partial = tmp_path / "g.json.partial.jsonl"
    argv = ["sweep", "--controller", "open-loop", "--duration", "1", "--engine", engine,
            "--workers", "2", "--set", "payload=" + ",".join(str(i) for i in range(120)),
            "--json", str(tmp_path / "g.json"), "--quiet"]
    proc = subprocess.Popen(mjflex(*argv), stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not (partial.exists() and partial.read_text().count("\n") >= 1):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no point finished"
            time.sleep(0.05)
        start = time.monotonic()
        if to_group:
            os.killpg(proc.pid, signum)  # what Ctrl-C at a terminal does
        else:
            proc.send_signal(signum)  # what `kill PID` does
        _, err = proc.communicate(timeout=60)
        took = time.monotonic() - start
        deadline = time.monotonic() + 10
        while _session_processes(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        left = _session_processes(proc.pid)
    finally:
        for pid in _session_processes(proc.pid):  # never leave one behind, even on failure
            os.kill(pid, signal.SIGKILL)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, err, took, left


@pytest.mark.parametrize(("engine", "signum", "to_group", "status", "word"), [
    ("local", signal.SIGTERM, False, 143, "terminated"),
    ("process", signal.SIGTERM, False, 143, "terminated"),
    ("dask", signal.SIGTERM, False, 143, "terminated"),
    ("dask", signal.SIGINT, True, 130, "interrupted"),
], ids=["local-sigterm", "process-sigterm", "dask-sigterm", "dask-ctrl-c"])
def test_a_signal_ends_a_sweep_with_one_line_keeping_its_points(tmp_path, engine, signum,
                                                                 to_group, status, word):
    if engine == "dask":
        pytest.importorskip("distributed")
    code, err, took, left = _stop_a_sweep(tmp_path, engine, signum, to_group)
    lines = err.strip().splitlines()
    assert code == status, err
    assert len(lines) == 1 and lines[0].startswith(f"mjflex: {word}: "), err  # no tracebacks
    assert "points done, kept in" in lines[0] and took < 30, (lines, took)
    kept = int(lines[0].split(": ")[2].split(" of ")[0])
    partial = tmp_path / "g.json.partial.jsonl"
    assert 1 <= kept < 120 and partial.read_text().count("\n") == kept
    assert not left, f"processes left behind: {left}"
    assert not (tmp_path / outputs.LOCK_NAME).exists() and not (tmp_path / "g.json").exists()
    assert not [p for p in tmp_path.iterdir() if outputs.is_temporary(p)]


def test_sigterm_ends_a_run_as_ctrl_c_does(tmp_path):
    proc = subprocess.Popen(mjflex("simulate", "--controller", "open-loop", "--duration", "600",
                                   "--json", str(tmp_path / "r.json")),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(1.5)  # the handler is installed first thing (mjflex._interrupt.install)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143 and err.strip() == "mjflex: terminated", err
    assert not list(tmp_path.iterdir())


def test_sigterm_still_ends_a_process_stuck_in_native_code():
    # the handler cannot run while native code holds the GIL (here a mutex locked twice through
    # ctypes.PyDLL, which keeps the GIL; seen: rerun's stdout sink deadlocking); the watchdog
    # of mjflex._interrupt ends the process GRACE_S after the SIGTERM it was not taken
    from mjflex._interrupt import GRACE_S

    code = ("import ctypes; from mjflex import _interrupt; _interrupt.install(); "
            "m = ctypes.create_string_buffer(64); libc = ctypes.PyDLL(None); "
            "libc.pthread_mutex_init(m, None); libc.pthread_mutex_lock(m); "
            "print('stuck', flush=True); libc.pthread_mutex_lock(m)")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        assert proc.stdout.readline() == "stuck\n"
        # the line is printed just before the second lock: a SIGTERM sent at once can arrive
        # while the child still runs Python (its handler then takes it: exit 1, seen once in
        # CI); 0.5 s later it is in the lock
        time.sleep(0.5)
        start = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=GRACE_S + 30) == -signal.SIGKILL
        assert GRACE_S - 0.5 < time.monotonic() - start < GRACE_S + 15
        deadline = time.monotonic() + 5
        while _session_processes(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _session_processes(proc.pid), "the watchdog left behind"
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def test_temporaries_of_a_killed_writer_are_removed_by_the_next_write(capsys, tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    dead_pid = int(dead.stdout)  # a process that has ended: its temporaries are stale
    stale = [tmp_path / f".r{outputs.TEMP_MARK}{dead_pid}-0123abcd.json",
             tmp_path / f".fig{outputs.TEMP_MARK}deadbeef.png"]  # an older mjflex's, no pid
    live = tmp_path / f".other{outputs.TEMP_MARK}{os.getppid()}-89abcdef.csv"  # a live writer
    for p in [*stale, live]:
        p.write_text("half")
    code, _, err = run(capsys, "simulate", *FAST, "--json", str(tmp_path / "r.json"), "--quiet")
    assert code == 0, err
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([live.name, "r.json"])
    # a folder another mjflex holds is left to it: the write goes ahead, nothing removed
    stale[0].write_text("half")
    with outputs.lock_folder(tmp_path):
        outputs.write_text(tmp_path / "x.txt", "x")  # this process holds it: cleaned
    assert not stale[0].exists() and (tmp_path / "x.txt").read_text() == "x"
    assert not (tmp_path / outputs.LOCK_NAME).exists()


def test_a_temporary_of_a_long_name_fits_the_folder(tmp_path):
    name = "t" * 250 + ".json"  # 255 bytes: a legal name, its temporary cut to fit
    outputs.write_text(tmp_path / name, "{}")
    assert (tmp_path / name).read_text() == "{}" and len(list(tmp_path.iterdir())) == 1


# --- sweep --samples over an infinite range ---------------------------------------------------

@pytest.mark.parametrize(("item", "match"), [
    ("payload=0:inf", "--set payload=0:inf: HI inf is refused: payload must be finite, got inf"),
    ("beta_e=1e9:1e308", "HI 1e+308 is refused: beta_e must be <= 1e+11 Pa"),
    ("payload=-1e308:1e308", "LO -1e+308 is refused: payload must be >= 0 kg"),
    ("EI=-inf:1e8", "LO -inf is refused: EI must be finite, got -inf"),
], ids=["inf", "huge", "both", "minus-inf"])
def test_sweep_samples_over_a_range_beyond_the_parameters_is_refused(capsys, item, match):
    assert match in refused(capsys, "sweep", *FAST, "--samples", "3", "--set", item)


# --- item 2 (CLI): the degree round trip, the diverged line, progress bars ---------------------

STROKE = [d / 10 for d in range(155, 896)]  # every 0.1 deg of the 15-90 deg stroke, 0.5 inside


def test_every_tenth_of_a_degree_is_a_scenarios_first_target(tmp_path):
    from mjflex.cli.common import load_scenario, params_from_args, spec_from_args
    from mjflex.cli.study import _scenario_file_specs

    # the old degree -> radian -> degree -> radian trip changes 38 of them (40.7, 45.2, ...)
    trips = [d for d in STROKE
             if math.radians(math.degrees(math.radians(d))) != math.radians(d)]
    assert len(trips) == 38 and 40.7 in trips and 45.2 in trips
    parser = build_parser()
    for d in STROKE:
        path = tmp_path / f"{d:.1f}.toml"
        path.write_text(f"duration = 1.0\n[[moves]]\nat = 0.0\ntheta = {d:.1f}\n")
        for command in ("simulate", "sweep"):
            args = parser.parse_args([command, "--plant", "analytic", "--scenario", str(path)])
            spec = spec_from_args(args, params_from_args(args), load_scenario(args))  # validates
            assert spec.theta_final == spec.timeline.moves[0].theta == math.radians(d)
        args = parser.parse_args(["reproduce", "--out", str(tmp_path), "--scenario", str(path)])
        args.explicit_duration, args.duration = False, 5.0
        ((_, spec),) = _scenario_file_specs(args)
        assert spec.theta_final == math.radians(d)


def test_the_diverged_line_goes_to_stderr(capsys):
    code, out, err = run(capsys, "simulate", "--controller", "open-loop", "--duration", "0.05",
                         "--set", "EI=1e10")
    assert code == 1
    assert err.strip().startswith("mjflex: diverged:") and len(err.strip().splitlines()) == 1
    assert "diverged" not in out and out.startswith("open-loop on the mujoco plant")


@pytest.mark.parametrize("argv", [
    ["modes", "--set", "length=1e300"],
    ["simulate", "--set", "dead_volume=1e3"],
    ["sweep", "--samples", "3", "--set", "payload=0:inf"],
])
def test_a_refusal_takes_under_5_s_in_a_fresh_interpreter(argv):
    start = time.monotonic()
    res = subprocess.run(mjflex(*argv), capture_output=True, text=True, timeout=60, check=False)
    took = time.monotonic() - start
    assert res.returncode == 2 and res.stderr.startswith("mjflex: error: "), res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert took < 5.0, f"{took:.1f} s"


# --- a run spec that would be silently bent or ignored is refused (library and CLI) ----------


def test_a_duration_off_the_control_ticks_is_refused_naming_the_two_nearest(capsys):
    from mjflex.simulate import RunSpec

    with pytest.raises(ValueError, match=r"whole number of control ticks \(0.001 s at "
                                         r"control_rate 1000 Hz\), got 0.0105; 0.01 or 0.011"):
        RunSpec(plant="analytic", duration=0.0105).validate()
    RunSpec(plant="analytic", duration=0.3).validate()  # 0.3 x 1000 is 300.00000000000006
    line = refused(capsys, "simulate", *FAST, "--duration", "0.0105")
    assert "whole number of control ticks" in line, line


@pytest.mark.parametrize("field, value", [("observer", True), ("identify", False),
                                          ("poles", (-8.0, -5 + 5j, -5 - 5j))])
def test_a_surface_controllers_setting_on_another_controller_is_refused(field, value):
    from mjflex.errors import ParameterError
    from mjflex.simulate import RunSpec

    spec = RunSpec(controller="crane", plant="analytic", duration=0.1, **{field: value})
    with pytest.raises(ParameterError, match=f"{field} apply to the sliding-surface controllers "
                                             r"\(backstepping, sliding-mode\) only, not crane"):
        spec.validate()


def test_poles_as_an_option_is_refused_not_a_type_error():
    from mjflex.errors import ParameterError
    from mjflex.simulate import RunSpec, make_controller

    with pytest.raises(ParameterError, match=r"poles are RunSpec.poles \(--poles\)"):
        make_controller(RunSpec(options={"poles": (-5.0, -3 + 5j, -3 - 5j)}))


def test_a_run_whose_metrics_fail_is_reported_in_its_place(monkeypatch):
    # the lockstep batch (the analytic plant): one run's metrics raising leaves the others
    from mjflex import simulate

    specs = [simulate.RunSpec(controller="open-loop", plant="analytic", duration=d)
             for d in (0.1, 0.2)]
    metrics = simulate._metrics

    def failing(spec, traj):
        if spec.duration == 0.2:
            raise ArithmeticError("metrics failed")
        return metrics(spec, traj)

    monkeypatch.setattr(simulate, "_metrics", failing)
    out = simulate.run_batch(specs)
    assert isinstance(out[0], simulate.RunResult) and out[1] == "ArithmeticError: metrics failed"


def test_a_finalizer_that_fails_after_an_interrupt_prints_no_traceback():
    # seen in CI: a Ctrl-C during numba's compile cut llvmlite's ObjectRef.close in half, and
    # its __del__ raised AttributeError at shutdown, after the command's one line; without an
    # interrupt the same finalizer's failure is still reported
    body = ("import gc, os, signal; from mjflex import _interrupt; _interrupt.install()\n"
            "class Half:\n"
            "    def __del__(self): raise AttributeError('half closed')\n"
            "h = Half()\n"
            "{interrupt}"
            "del h; gc.collect(); print('done', flush=True)\n")
    interrupted = body.format(interrupt="try:\n    os.kill(os.getpid(), signal.SIGINT)\n"
                                        "except KeyboardInterrupt:\n    pass\n")
    for code, reported in ((body.format(interrupt=""), True), (interrupted, False)):
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              timeout=60)
        assert proc.returncode == 0 and proc.stdout == "done\n", proc.stderr
        assert ("half closed" in proc.stderr) is reported, proc.stderr
