"""viewer_scripts/: --help works, and without a display each says so (exit 1), no traceback."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPTS = Path(__file__).resolve().parents[1] / "viewer_scripts"


def _run(*args):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, env=env,
                          timeout=120, check=False)


@pytest.mark.parametrize("script", ["open_recording.py", "stream_live.py", "mujoco_viewer.py"])
def test_help(script):
    res = _run(str(SCRIPTS / script), "--help")
    assert res.returncode == 0 and "usage:" in res.stdout


@pytest.mark.parametrize(("argv", "name"), [
    (["stream_live.py"], "stream_live"),
    (["mujoco_viewer.py"], "mujoco_viewer"),
])
def test_no_display_is_a_clear_message(argv, name):
    res = _run(str(SCRIPTS / argv[0]), *argv[1:])
    assert res.returncode == 1 and "no display" in res.stderr and "Traceback" not in res.stderr


def test_open_recording_checks_the_file_then_the_display(tmp_path):
    res = _run(str(SCRIPTS / "open_recording.py"), str(tmp_path / "missing.rrd"))
    assert res.returncode == 2 and "no such file" in res.stderr
    rrd = tmp_path / "x.rrd"
    rrd.write_bytes(b"")
    res = _run(str(SCRIPTS / "open_recording.py"), str(rrd))
    assert res.returncode == 1 and "no display" in res.stderr


def test_stream_live_can_save_without_a_display(tmp_path):
    out = tmp_path / "live.rrd"
    res = _run(str(SCRIPTS / "stream_live.py"), "--plant", "analytic", "--duration", "0.2",
               "--save", str(out))
    assert res.returncode == 0, res.stderr
    assert out.stat().st_size > 1000
