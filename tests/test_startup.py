"""Start-up of the ``mjflex`` command: what answers without the numerical stack, ``--version``,
``params`` and the "did you mean" hints. Untimed (benchmarks/bench_startup.py times them)."""

import dataclasses
import json
import re
import subprocess
import sys

import pytest

import mjflex
from mjflex import Params
from mjflex._text import format_table, suggest
from mjflex.cli import main, parameter_rows

HEAVY = ("numpy", "scipy", "mujoco", "numba", "rerun", "matplotlib")

# Runs mjflex.cli.main(argv) in a fresh interpreter, then prints the exit status and the
# top-level names of every imported module (one JSON line on stderr, after main's own output).
_PROBE = """
import json, sys
from mjflex.cli import main
try:
    code = main(sys.argv[1:])
except SystemExit as exc:
    code = exc.code
names = sorted({name.partition(".")[0] for name in sys.modules})
print(json.dumps({"code": code, "modules": names}), file=sys.stderr)
"""


def probe(*argv: str) -> tuple[int, str, str, set[str]]:
    res = subprocess.run([sys.executable, "-c", _PROBE, *argv], capture_output=True, text=True,
                         check=False)
    *err_lines, last = res.stderr.strip().splitlines()
    report = json.loads(last)
    assert res.returncode == 0, res.stderr
    return report["code"], res.stdout, "\n".join(err_lines), set(report["modules"])


@pytest.mark.parametrize(
    ("argv", "code"),
    [
        (["--help"], 0),
        (["--version"], 0),
        (["simulate", "--help"], 0),
        (["sweep", "--help"], 0),
        (["params"], 0),
        (["params", "--json", "-"], 0),
        (["simulate", "--bogus"], 2),
        (["simulate", "--theta0", "abc"], 2),
        (["simulate", "--plant", "lego", "--poles", "-5,-3+5j,-3-5j"], 2),
        (["frobnicate"], 2),
    ],
)
def test_light_paths_do_not_import_the_numerical_stack(argv, code):
    got, _, err, modules = probe(*argv)
    assert got == code, err
    assert not modules & set(HEAVY), sorted(modules & set(HEAVY))
    if code == 2:
        assert len(err.splitlines()) == 1 and err.startswith("mjflex: error:")


def test_import_mjflex_is_light():
    res = subprocess.run(
        [sys.executable, "-c", "import sys, mjflex; print(' '.join(sorted(sys.modules)))"],
        capture_output=True, text=True, check=True)
    loaded = {name.partition(".")[0] for name in res.stdout.split()}
    assert not loaded & set(HEAVY)


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"mjflex {mjflex.__version__}"


def _choices(parser, command: str, dest: str) -> tuple:
    (action,) = [a for a in parser.commands[command]._actions if a.dest == dest]
    return tuple(action.choices)


def test_the_parsers_choices_are_the_registrys():
    from mjflex import registry, simulate
    from mjflex.cli import build_parser

    parser = build_parser()
    controllers, plants = tuple(registry.CONTROLLERS), tuple(registry.PLANTS)
    assert controllers == ("backstepping", "sliding-mode", "open-loop", "crane", "pid")
    assert plants == ("mujoco", "analytic")
    for command in ("simulate", "sweep", "bench", "robustness"):
        assert _choices(parser, command, "controller") == controllers, command
    for command in ("simulate", "sweep"):
        assert _choices(parser, command, "plant") == plants, command
    # one registry each: the simulation's names are the same objects
    assert simulate.CONTROLLERS is registry.CONTROLLERS and simulate.PLANTS is registry.PLANTS
    from mjflex import plants as plants_module

    assert plants_module.PLANTS is registry.PLANTS


def test_params_json_lists_every_field(capsys):
    assert main(["params", "--json", "-"]) == 0
    out, err = capsys.readouterr()
    rows = json.loads(out)
    assert err == ""
    assert [r["name"] for r in rows] == Params.field_names()
    defaults = Params().flat()
    for row in rows:
        assert set(row) == {"name", "group", "unit", "default", "range", "range_text", "source",
                            "knowledge"}
        assert row["knowledge"] in ("known", "uncertain")
        assert row["unit"] and row["source"], row
        assert row["default"] == defaults[row["name"]]
        assert getattr(Params(), row["group"]) is not None
    by_name = {r["name"]: r for r in rows}
    assert by_name["payload"]["unit"] == "kg" and by_name["payload"]["group"] == "boom"
    assert by_name["pressure_clamp"]["default"] is True
    assert by_name["payload"]["range"] == [0.0, 1e5]  # what `--set payload=` accepts, kg


def test_params_table_and_file(capsys, tmp_path):
    path = tmp_path / "params.json"
    assert main(["params", "--json", str(path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["name", "group", "unit", "default", "range", "knowledge",
                                "source"]
    assert len(lines) == 2 + len(Params.field_names())
    beta = next(line for line in lines if line.startswith("beta_e "))
    assert beta.split()[1:4] == ["hydraulics", "Pa", "1.5e+09"]
    source_col = lines[0].index("source")
    assert all(line[source_col - 2:source_col] == "  " for line in lines[2:])
    assert len(json.loads(path.read_text(encoding="utf-8"))) == len(Params.field_names())


def test_parameter_rows_take_a_params_instance():
    rows = {r["name"]: r for r in parameter_rows(Params().replace(payload=600.0, links=20))}
    assert rows["payload"]["default"] == 600.0 and rows["links"]["default"] == 20
    group, f = Params.field_info("beta_e")
    assert rows["beta_e"]["source"] == f.metadata["source"] and group == "hydraulics"
    assert all(dataclasses.is_dataclass(getattr(Params(), r["group"])) for r in rows.values())


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["simulte"], "invalid choice: 'simulte' (choose from 'simulate',"),
        (["simulte"], "; did you mean 'simulate'?"),
        (["simulate", "--plant", "mujoc"], "did you mean 'mujoco'?"),
        (["simulate", "--controller", "sliding_mode"], "did you mean 'sliding-mode'?"),
        (["simulate", "--pols", "-1"], "arguments: --pols -1; did you mean '--poles'?"),
        (["modes", "--jsn=-"], "unrecognized arguments: --jsn=-; did you mean '--json'?"),
        (["--vesion"], "did you mean '--version'?"),
    ],
)
def test_typos_get_a_suggestion(capsys, argv, match):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and match in err


def test_no_suggestion_when_nothing_is_close(capsys):
    assert main(["frobnicate"]) == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'frobnicate'" in err and "did you mean" not in err
    assert main(["simulate", "--zzzz"]) == 2
    assert capsys.readouterr().err.strip() == "mjflex: error: unrecognized arguments: --zzzz"


def test_suggest():
    names = Params.field_names()
    assert suggest("paylod", names) == "did you mean 'payload'?"
    assert suggest("Beta-E", names) == "did you mean 'beta_e'?"
    assert suggest("theta-min", names) == "did you mean 'theta_min'?"
    assert suggest("xyzzy", names) == ""
    assert suggest("anything", []) == ""
    assert suggest("mass", ["mass", "masses"]) == "did you mean 'mass'?"
    two = suggest("theta_mn", names, n=2)
    assert two.startswith("did you mean 'theta_min' or ") and two.endswith("?")
    three = suggest("ab", ["abc", "abd", "abe"], n=3)
    assert re.fullmatch(r"did you mean '(ab.)', '(ab.)' or '(ab.)'\?", three), three
    assert sorted(re.findall(r"'(ab.)'", three)) == ["abc", "abd", "abe"]


def test_format_table():
    text = format_table([("a", "1"), ("long", "22")], header=("k", "v"))
    assert text.splitlines() == ["k     v", "----  --", "a     1", "long  22"]


def test_only_the_console_script_freezes_the_collector():
    # main() as the console script (argv None) exempts what is alive from the collections of
    # interpreter shutdown (0.1-0.2 s with numba and MuJoCo loaded); main(argv) called from Python
    # (tests, scripts) leaves the collector as it is.
    code = ("import gc, sys\n"
            "from mjflex.cli import main\n"
            "before = gc.get_freeze_count()\n"
            "main(['params'])\n"
            "untouched = gc.get_freeze_count() == before\n"
            "sys.argv = ['mjflex', 'params']\n"
            "code = main()\n"
            "print(untouched, code, gc.get_freeze_count() > 0, file=sys.stderr)\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stderr.split() == ["True", "0", "True"], res.stderr
