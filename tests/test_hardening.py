"""Nothing lost, nothing hidden (issue 15): every bad input refused with one line and its exit
status, outputs written whole or not at all, one writer per output folder, interrupts that keep
what finished, sizes and numbers bounded with the reason, warnings captured.

Exit statuses: 0 done, 1 a run diverged or an output failed while being written (disk full, a
closed pipe), 2 refused before running, 130 interrupted. Every failure is one line on stderr
starting ``mjflex:``, never a traceback.
"""

import json
import os
import signal
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from mjflex import outputs
from mjflex.cli import main

FAST = ["--plant", "analytic", "--controller", "open-loop", "--duration", "0.2"]


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def one_line(err, start="mjflex: error: "):
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(start), err
    assert "Traceback" not in err
    return lines[0]


def mjflex(*argv, **kwargs):
    """The console script in a fresh interpreter (what a user's shell runs)."""
    return [sys.executable, "-c", "import sys; from mjflex.cli import main; sys.exit(main())",
            *argv]


# --- the one table of CLI refusals: exit 2, one line naming the value ------------------------

REFUSALS = [
    # parameters (--set) on every command that takes them
    (["modes", "--set", "paylod=3"], "unknown parameter 'paylod'; did you mean 'payload'?"),
    (["modes", "--set", "payload=abc"], "payload must be a number, got 'abc'"),
    (["modes", "--set", "payload=-5"], "payload must be >= 0 kg, got -5"),
    (["modes", "--set", "EI=nan"], "EI must be finite, got nan"),
    (["modes", "--set", "payload"], "--set expects NAME=VALUE, got 'payload'"),
    (["modes", "--json", "/nonexistent/dir/x.json"],
     "cannot write '/nonexistent/dir/x.json': no such directory '/nonexistent/dir'"),
    (["modes", "--bogus"], "unrecognized arguments: --bogus"),
    (["nosuchcommand"], "invalid choice: 'nosuchcommand'"),
    (["simulate", "--set", "payload=-5"], "payload must be >= 0 kg, got -5"),
    (["simulate", "--set", "nosuch=1"], "unknown parameter 'nosuch'"),
    (["sweep", "--set", "payload=0,-5"], "payload must be >= 0 kg, got -5"),
    (["sweep", "--set", "nosuch=1,2"], "unknown parameter 'nosuch'"),
    (["sweep", "--set", "payload=0,100", "--set", "payload=200"], "--set payload given twice"),
    (["bench", "--set", "payload=-5"], "payload must be >= 0 kg, got -5"),
    (["model", "--out", "m.xml", "--set", "links=1"], "links must be an integer >= 2, got 1"),
    # the run's own options
    (["simulate", *FAST[:4], "--theta-final", "100"],
     "target angle 100 deg is outside the cylinder stroke"),
    (["simulate", *FAST[:4], "--theta0", "5"], "initial angle 5 deg is outside the cylinder "
                                              "stroke"),
    (["simulate", "--duration", "0"], "duration must be > 0 s, got 0"),
    (["simulate", "--duration", "nan"], "argument --duration: must be finite, got 'nan'"),
    (["simulate", "--plant", "lego"], "invalid choice: 'lego'"),
    (["simulate", "--poles", "1,-3+5j,-3-5j"], "open left half plane"),
    (["simulate", "--theta-final", "95"], "outside the cylinder stroke"),
    (["simulate", "--duration", "0.0005"], "at least one control tick"),
    (["simulate", "--theta0", "15"], "0.5 deg inside the end stops"),
    (["sweep", "--poles", "1,-3+5j,-3-5j"], "open left half plane"),
    (["sweep", "--theta-final", "95"], "outside the cylinder stroke"),
    (["sweep", "--duration", "0"], "duration must be > 0 s"),
    (["sweep", "--workers", "0"], "argument --workers: must be >= 1, got 0"),
    (["bench", "--duration", "0"], "duration must be > 0 s"),
    (["reproduce", "--out", "/proc/nope"], "cannot write to '/proc/nope'"),
    (["reproduce", "--out", "x", "--duration", "0"], "duration must be > 0 s"),
    # outputs
    (["simulate", "--json", "/nonexistent/x.json"], "cannot write '/nonexistent/x.json'"),
    (["simulate", "--csv", "/nonexistent/dir/x.csv"], "cannot write '/nonexistent/dir/x.csv'"),
    (["sweep", "--json", "/nonexistent/x.json"], "cannot write '/nonexistent/x.json'"),
    (["bench", "--json", "/nonexistent/x.json"], "cannot write '/nonexistent/x.json'"),
    (["model", "--out", "/nonexistent/m.xml"], "cannot write '/nonexistent/m.xml'"),
    (["simulate", *FAST, "--json", "same.json", "--csv", "same.json"],
     "--json and --csv both write to 'same.json': give each output its own path"),
    (["simulate", *FAST, "--json", "-", "--csv", "-"], "--json and --csv both write to stdout"),
    (["simulate", *FAST, "--json", ""], "--json needs a file name (or - for stdout), got ''"),
    (["simulate", *FAST, "--json", "/tmp"], "cannot write '/tmp': is a directory"),
    (["reproduce", "--out", ""], "--out needs a folder name, got ''"),
    (["sweep", *FAST, "--resume"], "--resume needs --json PATH"),
    (["sweep", *FAST, "--resume", "--json", "-"], "--resume needs --json PATH"),
    # sizes
    (["simulate", *FAST[:4], "--duration", "1e9"],
     "--duration must be <= 3600 s of simulated time (the cap per run), got 1e+09"),
    (["simulate", *FAST[:4], "--duration", "2000", "--set", "control_rate=5000"],
     "--duration 2000 s: the run at control_rate 5000 Hz would record 3.64 GiB, beyond the 2 "
     "GiB memory budget; at most 1100 s here"),
    (["reproduce", "--out", "never", "--duration", "1e9"], "--duration must be <= 3600 s"),
    (["reproduce", "--out", "never", "--duration", "300"],
     "--duration 300 s: the 26 runs at control_rate 1000 Hz would record"),
    (["sweep", *FAST, "--duration", "1e9"], "--duration must be <= 3600 s"),
    (["sweep", *FAST, "--samples", "100001"],
     "--samples must give at most 100000 points (the cap of one sweep"),
    (["sweep", *FAST, "--set", "payload=" + ",".join(map(str, range(400))),
      "--set", "beta_e=" + ",".join(f"{1e9 + i * 1e6:g}" for i in range(300))],
     "the --set grid must give at most 100000 points (the cap of one sweep: its records are "
     "held in memory and written together), got 120000"),
    (["bench", "--duration", "1e9"], "--duration must be <= 3600 s"),
    # numbers: physically meaningless values, with the reason, blaming what was typed
    (["simulate", "--set", "beta_e=1"], "beta_e must be >= 1e+07 Pa (below it the oil is not a "
                                        "liquid"),
    (["simulate", "--set", "leakage=1e-9"], "leakage must be <= 3.33e-10 m⁵/(N·s) here: above it "
                                            "the chamber's leakage time constant"),
    (["modes", "--set", "EI=1e5"], "EI must be >= 1.88e+06 N·m² for this boom"),
    (["modes", "--set", "payload=1e30"], "payload must be <= 100000 kg (100 t"),
    (["modes", "--set", "mass=1e-3"], "mass must be >= 0.0494 kg at EI 1e+08 N·m²"),
    (["modes", "--set", "EI=1e12"], "EI must be <= 9.46e+11 N·m²"),
    (["simulate", "--set", "timestep=0.01"],
     "timestep must be <= the control tick 1/control_rate (0.001 s at control_rate 1000 Hz), "
     "got 0.01"),
    (["simulate", "--set", "oil_density=800"], "oil_density is informational"),
    (["simulate", "--set", "payload=200", "--set", "payload=300"],
     "--set payload given twice (200.0 and 300.0): give it once"),
    (["simulate", "--set", "gravity=0", "--identify", "off"],
     "--controller backstepping needs gravity > 0: its gain η1 is scaled by the static holding "
     "torque"),
    (["simulate", "--plant", "analytic", "--set", "gravity=0"],
     "--controller backstepping needs gravity > 0"),
    (["sweep", "--plant", "analytic", "--set", "gravity=9.81,0"],
     "point 1: --controller backstepping needs gravity > 0"),
    (["simulate", "--set", "gravity=0"], "without gravity"),
    (["simulate", "--controller", "open-loop", "--spool", "0.5"],
     "--spool must be within 0 < |x_v| <= spool_max (0.001 m; the valve clips anything beyond "
     "it"),
    (["simulate", "--controller", "open-loop", "--spool", "0"], "--spool must be within"),
    (["simulate", "--set", "control_rate=100"],
     "control_rate 100 Hz is too low for --controller backstepping: z-loop too fast for 100 Hz"),
    (["simulate", "--poles", "-50,-30+50j,-30-50j"],
     "z_rate 700/s is too slow for Eq. 44 (needs β̂ η2 = 738/s) with --poles -50,-30+50j,-30-50j: "
     "choose slower poles (z_rate is the controller's fixed z-loop rate, not a parameter)"),
    (["simulate", "--set", "supply_pressure=1e5"], "cannot hold force"),
]


@pytest.mark.parametrize(("argv", "match"), REFUSALS, ids=[" ".join(a)[:60] for a, _ in REFUSALS])
def test_every_refusal_is_one_line_and_exit_2(capsys, tmp_path, monkeypatch, argv, match):
    monkeypatch.chdir(tmp_path)
    code, _, err = run(capsys, *argv)
    line = one_line(err)
    assert code == 2, err
    assert match in line, line
    assert not list(tmp_path.iterdir()), "a refused command leaves nothing behind"


# --- outputs ---------------------------------------------------------------------------------

def test_dash_is_stdout_for_csv_json_and_model(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = run(capsys, "simulate", *FAST, "--csv", "-")
    assert code == 0 and out.startswith("t,theta,theta_dot,") and len(out.splitlines()) == 202
    assert err.strip().startswith("mjflex: not_settled")  # the summary does not mix in
    code, out, _ = run(capsys, "simulate", *FAST, "--json", "-", "--quiet")
    assert code == 0 and json.loads(out)["steps"] == 2000
    code, out, err = run(capsys, "model", "--out", "-")
    assert code == 0 and out.startswith("<mujoco model=") and out.rstrip().endswith("</mujoco>")
    assert err.startswith("wrote the MJCF to stdout")
    assert not list(tmp_path.iterdir()), "no file named '-'"


def test_devices_are_written_in_place_without_side_files(capsys, tmp_path):
    code, _, err = run(capsys, "simulate", *FAST, "--json", "/dev/null", "--csv", "/dev/null",
                       "--quiet")
    assert code == 0, err
    assert not [p for p in Path("/dev").iterdir() if outputs.is_temporary(p)]


def test_a_fifo_is_written_in_place(capsys, tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_text()))
    reader.start()
    code, _, err = run(capsys, "modes", "--json", str(fifo))
    reader.join(timeout=30)
    assert code == 0, err
    assert json.loads(got[0])["exact_rad_s"] > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe"]
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_disk_full_is_one_line_exit_1_and_leaves_no_file(capsys):
    code, _, err = run(capsys, "simulate", *FAST, "--json", "/dev/full", "--quiet")
    assert code == 1
    assert one_line(err) == "mjflex: error: cannot write '/dev/full': no space left on device"


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "out.json"
    path.write_text("old")
    path.chmod(0o640)
    with pytest.raises(outputs.OutputError) as info:
        with outputs.open_output(path) as fh:
            fh.write("new, half")
            raise OSError(28, "No space left on device")
    assert info.value.code == 1 and str(info.value) == \
        f"cannot write {str(path)!r}: no space left on device"
    assert path.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]
    with pytest.raises(KeyboardInterrupt), outputs.open_output(path) as fh:
        fh.write("interrupted")
        raise KeyboardInterrupt
    assert path.read_text() == "old" and len(list(tmp_path.iterdir())) == 1
    outputs.write_text(path, "new")  # a complete write replaces it, permissions kept
    assert path.read_text() == "new" and stat.S_IMODE(path.stat().st_mode) == 0o640


def test_a_symlink_keeps_pointing_at_its_file(tmp_path):
    real, link = tmp_path / "real.json", tmp_path / "link.json"
    real.write_text("old")
    link.symlink_to(real)
    outputs.write_text(link, "new")
    assert link.is_symlink() and real.read_text() == "new"


def test_a_new_file_gets_the_umask_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        outputs.write_text(tmp_path / "f", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "f").stat().st_mode) == 0o644


def test_a_closed_pipe_is_one_line_exit_1():
    proc = subprocess.Popen(mjflex("simulate", *FAST, "--csv", "-"), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    proc.stdout.close()  # the reader is gone before the first byte (| head -c 0)
    err = proc.stderr.read()
    assert proc.wait(timeout=120) == 1
    assert err.strip().splitlines()[-1] == \
        "mjflex: error: cannot write stdout: the reader closed the pipe"
    assert "Traceback" not in err and "Exception ignored" not in err


def test_stdout_on_a_full_disk_is_one_line_exit_1():
    with open("/dev/full", "w") as full:
        res = subprocess.run(mjflex("modes"), stdout=full, stderr=subprocess.PIPE, text=True,
                             timeout=120, check=False)
    assert res.returncode == 1
    assert res.stderr.strip() == "mjflex: error: cannot write stdout: no space left on device"


# --- one writer per output folder ------------------------------------------------------------

def test_a_second_writer_of_an_output_folder_is_refused(capsys, tmp_path):
    with outputs.lock_folder(tmp_path):
        code, _, err = run(capsys, "reproduce", "--out", str(tmp_path), "--duration", "0.05")
    assert code == 2
    assert one_line(err) == (f"mjflex: error: --out {str(tmp_path)!r} is being written by "
                             f"another mjflex (pid {os.getpid()}): wait for it to finish or "
                             "choose another folder")
    assert not (tmp_path / outputs.LOCK_NAME).exists()  # released and removed


def test_a_stale_lock_file_does_not_block(tmp_path):
    (tmp_path / outputs.LOCK_NAME).write_text("99999999\n")  # a writer that died
    with outputs.lock_folder(tmp_path) as lock:
        assert lock.read_text() == f"{os.getpid()}\n"
    assert not lock.exists()


def test_a_second_sweep_on_the_same_json_is_refused(tmp_path):
    from mjflex.sweep import PartialLog

    first = PartialLog(tmp_path / "g.json")
    first.open({})
    try:
        with pytest.raises(outputs.OutputError, match="is being written by another sweep"):
            PartialLog(tmp_path / "g.json").open({})
    finally:
        first.remove()


# --- interrupts ------------------------------------------------------------------------------

SLOW_SWEEP = ["sweep", "--controller", "open-loop", "--duration", "3", "--workers", "1",
              "--set", "payload=" + ",".join(str(20 * i) for i in range(16))]


def _interrupt_when(proc, ready, limit=120.0, signum=signal.SIGINT):
    """``signum`` (SIGINT) to ``proc`` once ``ready()``; its (exit status, stderr)."""
    deadline = time.monotonic() + limit
    while not ready():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "never got ready"
        time.sleep(0.05)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    return proc.returncode, err


def test_an_interrupted_sweep_keeps_its_points_and_resume_runs_the_rest(tmp_path):
    path = tmp_path / "grid.json"
    partial = tmp_path / "grid.json.partial.jsonl"

    def lines():
        return partial.read_text().splitlines() if partial.exists() else []

    proc = subprocess.Popen(mjflex(*SLOW_SWEEP, "--json", str(path), "--quiet"),
                            stderr=subprocess.PIPE, text=True)
    code, err = _interrupt_when(proc, lambda: len(lines()) >= 2)
    assert code == 130, err
    line = one_line(err, "mjflex: interrupted: ")
    kept = len(lines())
    assert 2 <= kept < 16 and not path.exists()
    assert line == (f"mjflex: interrupted: {kept} of 16 points done, kept in {partial} (the "
                    "same command with --resume runs the rest)")
    # without --resume the kept points are not thrown away
    res = subprocess.run(mjflex(*SLOW_SWEEP, "--json", str(path), "--quiet"), text=True,
                         capture_output=True, timeout=120, check=False)
    assert res.returncode == 2 and "add --resume to keep them" in one_line(res.stderr)
    res = subprocess.run(mjflex(*SLOW_SWEEP, "--json", str(path), "--resume"), text=True,
                         capture_output=True, timeout=300, check=False)
    assert res.returncode == 0, res.stderr
    assert f"mjflex: resuming: {kept} of 16 points already done" in res.stderr
    records = json.loads(path.read_text())
    assert [r["params"]["payload"] for r in records] == [20.0 * i for i in range(16)]
    assert not partial.exists()


def test_ctrl_c_at_a_terminal_stops_a_process_pool_at_once(tmp_path):
    # Ctrl-C reaches the whole foreground process group: the workers leave it to the parent,
    # which drops the queued points, ends the workers and exits 130 with one line
    partial = tmp_path / "g.json.partial.jsonl"
    proc = subprocess.Popen(
        mjflex("sweep", "--controller", "open-loop", "--duration", "40", "--engine", "process",
               "--workers", "2", "--set", "payload=" + ",".join(str(20 * i) for i in range(12)),
               "--json", str(tmp_path / "g.json"), "--quiet"),
        stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 120
    while not (partial.exists() and partial.read_text().count("\n") >= 1):
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    start = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert time.monotonic() - start < 10
    assert proc.returncode == 130
    assert "points done, kept in" in one_line(err, "mjflex: interrupted: ")


def test_rrd_to_a_terminal_is_refused():
    import pty

    main_fd, child_fd = pty.openpty()
    try:
        res = subprocess.run(mjflex("simulate", *FAST, "--rrd", "-"), stdout=child_fd,
                             stderr=subprocess.PIPE, text=True, timeout=120, check=False)
    finally:
        os.close(child_fd)
        os.close(main_fd)
    assert res.returncode == 2
    assert one_line(res.stderr) == ("mjflex: error: --rrd -: stdout is a terminal; redirect it "
                                    "(> run.rrd) or pipe it (| rerun -)")


def test_resume_matches_points_by_their_parameters(tmp_path, capsys):
    path = tmp_path / "g.json"
    argv = ["sweep", *FAST, "--set", "payload=0,300", "--json", str(path), "--quiet"]
    assert main(argv) == 0
    first = json.loads(path.read_text())
    from mjflex.simulate import RunSpec
    from mjflex.sweep import PartialLog, point_key, specs_for

    # an interrupted sweep of 0, 100, 300 that finished 300 only
    base = RunSpec(controller="open-loop", plant="analytic", duration=0.2)
    specs = specs_for(base, [{"payload": 0.0}, {"payload": 100.0}, {"payload": 300.0}])
    log = PartialLog(path)
    marked = {**first[1], "marker": "from the log"}
    log.open({point_key(specs[2]): marked})
    log.close()
    assert main(["sweep", *FAST, "--set", "payload=0,100,300", "--json", str(path),
                 "--resume"]) == 0
    err = capsys.readouterr().err
    assert "resuming: 1 of 3 points already done" in err
    got = json.loads(path.read_text())
    assert [r["params"]["payload"] for r in got] == [0.0, 100.0, 300.0]
    assert got[2].get("marker") == "from the log" and "marker" not in got[0]


def test_reproduce_interrupted_while_writing_leaves_only_complete_files(capsys, tmp_path,
                                                                        monkeypatch):
    from mjflex import reproduce as repro

    real, calls = repro.paper_figure, []

    def figure_then_ctrl_c(title, runs, path):
        calls.append(path)
        if len(calls) == 2:
            Path(path).write_bytes(b"\x89PNG half")  # a half-written PNG at the temporary name
            raise KeyboardInterrupt
        return real(title, runs, path)

    monkeypatch.setattr(repro, "paper_figure", figure_then_ctrl_c)
    code, _, err = run(capsys, "reproduce", "--out", str(tmp_path), "--duration", "0.05",
                       "--workers", "1")
    assert code == 130
    assert one_line(err, "mjflex: interrupted: ") == (
        f"mjflex: interrupted: {tmp_path} holds only complete files (the summary is written "
        "last, so it is missing); run the command again to finish")
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["fig4.png", "fig4.rrd"], names
    assert (tmp_path / "fig4.png").read_bytes().startswith(b"\x89PNG\r\n\x1a\n")


@pytest.mark.parametrize(("signum", "status", "word"), [(signal.SIGINT, 130, "interrupted"),
                                                        (signal.SIGTERM, 143, "terminated")])
def test_reproduce_sigint_exits_130_with_one_line(tmp_path, signum, status, word):
    proc = subprocess.Popen(mjflex("reproduce", "--out", str(tmp_path), "--duration", "2",
                                   "--workers", "1"), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    code, err = _interrupt_when(proc, lambda: (tmp_path / outputs.LOCK_NAME).exists(),
                                signum=signum)
    assert code == status, err
    one_line(err, f"mjflex: {word}: ")
    assert not [p for p in tmp_path.iterdir() if outputs.is_temporary(p)]
    assert not (tmp_path / outputs.LOCK_NAME).exists()


def test_rrd_to_stdout_streams_a_recording(tmp_path):
    from rerun.chunk import RrdReader

    path = tmp_path / "run.rrd"
    with open(path, "wb") as fh:
        res = subprocess.run(mjflex("simulate", *FAST, "--rrd", "-"), stdout=fh,
                             stderr=subprocess.PIPE, text=True, timeout=120, check=False)
    assert res.returncode == 0, res.stderr
    ents = {c.entity_path for c in RrdReader(str(path)).stream().to_chunks()}
    assert "/plots/theta" in ents


# --- warnings: captured and reported, never on the terminal or in MUJOCO_LOG.TXT --------------

def test_mujoco_warnings_go_to_the_json_not_the_terminal_or_a_log(tmp_path):
    res = subprocess.run(mjflex("simulate", "--controller", "open-loop", "--duration", "0.05",
                                "--set", "EI=1e10", "--json", "-"), cwd=tmp_path, text=True,
                         capture_output=True, timeout=120, check=False)
    assert res.returncode == 1  # the chain diverges this stiff: a run failure, reported
    rec = json.loads(res.stdout)
    assert rec["status"] == "diverged"
    assert any(w.startswith("MuJoCo: ") for w in rec["warnings"]), rec["warnings"]
    assert res.stderr.strip().startswith("mjflex: diverged:") and \
        len(res.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists() and not list(tmp_path.iterdir())


def test_a_clean_run_reports_no_warnings(capsys):
    code, out, err = run(capsys, "simulate", *FAST, "--json", "-", "--quiet")
    assert code == 0 and json.loads(out)["warnings"] == []


# --- dask: a scheduler that cannot be used ----------------------------------------------------

@pytest.mark.parametrize(("address", "match"), [
    ("tcp://127.0.0.1:1", "--scheduler 'tcp://127.0.0.1:1': no dask scheduler answered within "
                          "5 s"),
    ("nonsense", "--scheduler 'nonsense' is not a scheduler address"),
    ("http://x:1", "--scheduler 'http://x:1' is not a scheduler address"),
])
def test_a_bad_scheduler_is_one_line_within_a_bounded_time(capsys, address, match):
    pytest.importorskip("distributed")
    start = time.monotonic()
    code, _, err = run(capsys, "sweep", *FAST, "--engine", "dask", "--scheduler", address,
                       "--quiet")
    assert time.monotonic() - start < 30
    assert code == 2 and match in one_line(err)


# --- progress and the summary line -------------------------------------------------------------

def test_sweep_progress_only_on_a_terminal_and_round_numbers(capsys):
    code, out, err = run(capsys, "sweep", "--plant", "analytic", "--duration", "2",
                         "--samples", "3", "--seed", "2")
    assert code == 0
    assert err == ""  # stderr is not a terminal here: no bar, no control characters
    line = out.strip().splitlines()[-1]
    assert line.startswith("3 points in ") and "worst: point " in line
    worst = line.partition("worst: ")[2]
    import re

    assert re.search(r"payload \d+(\.\d)? kg, beta_e \d(\.\d+)?e9 Pa\): ts \d\.\d\d? s$",
                     worst), worst
    code, out, err = run(capsys, "sweep", "--plant", "analytic", "--duration", "0.2",
                         "--samples", "2", "--quiet")
    assert code == 0 and out == "" and err == ""


def test_the_sweep_progress_bar_is_drawn_on_a_terminal():
    import io

    from mjflex.sweep import Progress

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    for stream, drawn in ((Terminal(), True), (io.StringIO(), False)):
        bar = Progress(3, stream)
        for i in range(3):
            bar(i, {"failed": i == 1})
        bar.close()
        assert ("3/3" in stream.getvalue() and "1 failed" in stream.getvalue()) is drawn
