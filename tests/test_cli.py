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


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["modes", "--set", "paylod=3"], "unknown parameter 'paylod'"),
        (["modes", "--set", "payload=abc"], "payload must be a number, got 'abc'"),
        (["modes", "--set", "payload=-5"], "payload must be >= 0 kg, got -5"),
        (["modes", "--set", "EI=nan"], "EI must be finite, got nan"),
        (["modes", "--set", "payload"], "NAME=VALUE"),
        (["modes", "--json", "/nonexistent/dir/x.json"], "cannot write '/nonexistent/dir/x.json'"),
        (["modes", "--bogus"], "unrecognized arguments: --bogus"),
        (["nosuchcommand"], "invalid choice"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, argv, match):
    code, out, err = run(capsys, *argv)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and match in lines[0] and lines[0].startswith("mjflex: error:")
    assert "Traceback" not in err


def test_console_script_help_runs():
    res = subprocess.run([sys.executable, "-m", "mjflex.cli", "--help"], capture_output=True,
                         text=True, check=False)
    assert res.returncode == 0 and "modes" in res.stdout
