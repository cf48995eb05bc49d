"""How far the saved reference runs move on another machine: the spread behind the tolerances of
the tests that compare against ``tests/data/reference_runs.npz`` (``pytest -m reference``).

A run on another x86-64 machine differs from the one that wrote the references in the last bits:
numpy's SIMD kernels of ``sin``/``cos``/``sinh``/``cosh`` (the mode shapes of ``beam.py``, from
which the controller's one-mode model is built) and OpenBLAS's kernels (the controller's design,
the chain fit) are chosen by the CPU. This script reproduces those differences here and measures
what they do to each reference run:

- ``OPENBLAS_CORETYPE`` set to other kernels (SandyBridge, Prescott, Zen, Nehalem);
- numpy's dispatched SIMD kernels switched off (``NPY_DISABLE_CPU_FEATURES``), i.e. the
  baseline kernels another CPU would run;
- the plain-Python path (``MJFLEX_NO_JIT=1``), the path that wrote the references;
- every input of the run moved by one ulp (EI, payload, β_e, θ0), one at a time.

For each variant and run it prints the largest |difference| per signal over the run, relative to
the signal's largest |value| (the measure the tests assert), and the largest over all variants.
Each variant runs in its own process (the kernels are picked at start-up)::

    python benchmarks/reference_spread.py            # the runs: ~4 min on 2 cores
    python benchmarks/reference_spread.py --files    # the generated MJCF files: ~2 min
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "reference_runs.npz"
SIGNALS = ("theta", "theta_dot", "tip_deflection", "spool", "p1", "p2", "torque")

ENVIRONMENTS = {
    "this machine": {},
    "OPENBLAS_CORETYPE=SandyBridge": {"OPENBLAS_CORETYPE": "SandyBridge"},
    "OPENBLAS_CORETYPE=Prescott": {"OPENBLAS_CORETYPE": "Prescott"},
    "OPENBLAS_CORETYPE=Nehalem": {"OPENBLAS_CORETYPE": "Nehalem"},
    "OPENBLAS_CORETYPE=Zen": {"OPENBLAS_CORETYPE": "Zen"},
    "numpy baseline SIMD": {"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR"},
    "plain Python (MJFLEX_NO_JIT=1)": {"MJFLEX_NO_JIT": "1"},
}
ULP_INPUTS = ("EI", "payload", "beta_e", "theta0")

_CHILD = r"""
import json, math, sys
import numpy as np
from dataclasses import replace
from mjflex.simulate import RunSpec, run
name, bump = sys.argv[1], sys.argv[2]
specs = {"backstepping_mujoco": RunSpec(), "openloop_mujoco": RunSpec(controller="open-loop"),
         "backstepping_analytic": RunSpec(plant="analytic")}
spec = specs[name]
if bump == "trig":  # every sin/cos/sinh/cosh of beam.py one ulp up: another CPU's SIMD kernel
    import types
    import mjflex.beam as beam
    ulp = lambda f: (lambda x, *a, **k: np.nextafter(f(x, *a, **k), np.inf))  # noqa: E731
    beam.np = types.SimpleNamespace(**{**{k: getattr(np, k) for k in dir(np)
                                          if not k.startswith("__")},
                                       **{k: ulp(getattr(np, k))
                                          for k in ("sin", "cos", "sinh", "cosh")}})
elif bump == "theta0":
    spec = replace(spec, theta0=float(np.nextafter(spec.theta0, 1.0)))
elif bump != "-":
    value = spec.params.flat()[bump]
    bumped = float(np.nextafter(value, 2 * value))
    spec = replace(spec, params=spec.params.replace(**{bump: bumped}))
traj = run(spec).trajectory
ref = np.load(sys.argv[3])
out = {}
for sig in json.loads(sys.argv[4]):
    want = ref[f"{name}/{sig}"]
    got = traj.spool_cmd if sig == "spool" and "spool_cmd" in traj.extra else getattr(traj, sig)
    out[sig] = float(np.max(np.abs(got - want)) / np.max(np.abs(want)))
print(json.dumps(out))
"""


def measure(name: str, env: dict[str, str], bump: str = "-") -> dict[str, float]:
    full = {**os.environ, **env, "OPENBLAS_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, "-c", _CHILD, name, bump, str(DATA),
                          json.dumps(SIGNALS)], env=full, capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


_FILES_CHILD = r"""
import json, sys
from dataclasses import replace
from pathlib import Path
import numpy as np
sys.path.insert(0, sys.argv[2])
from textnumbers import number_differences
from mjflex.knuckle import MODEL_PATH, KnuckleBoom, knuckle_xml
from mjflex.mjcf import tune_chain
from mjflex.params import Params
bump = sys.argv[1]
kb, params = KnuckleBoom(), Params()
if bump == "EI":  # every beam's EI one ulp up
    kb = replace(kb, boom_EI=float(np.nextafter(kb.boom_EI, np.inf)),
                 jib_EI=float(np.nextafter(kb.jib_EI, np.inf)))
out = {}
files = [("knuckle_boom.xml", knuckle_xml(kb), MODEL_PATH)]
if bump == "-":  # flexarm.xml's header names its parameters: an ulp off is another boom
    files.append(("flexarm.xml", tune_chain(params).xml, MODEL_PATH.parent / "flexarm.xml"))
for name, text, path in files:
    worst, differ, skeleton = number_differences(text, path.read_text(encoding="utf-8"))
    out[name] = [worst, differ, skeleton]
print(json.dumps(out))
"""


def measure_files(env: dict[str, str], bump: str = "-") -> dict[str, list]:
    """The generated MJCF files against the committed ones, in a fresh process with an empty
    cache (so every fit is computed under ``env``)."""
    import tempfile

    with tempfile.TemporaryDirectory() as cache:
        full = {**os.environ, **env, "OPENBLAS_NUM_THREADS": "1", "MJFLEX_CACHE_DIR": cache}
        out = subprocess.run([sys.executable, "-c", _FILES_CHILD, bump, str(ROOT / "tests")],
                             env=full, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def files() -> None:
    print("\ngenerated MJCF against models/: largest relative difference of a number "
          "(how many differ)")
    worst: dict[str, float] = {}
    variants = [(label, env, "-") for label, env in ENVIRONMENTS.items()]
    variants += [("EI + 1 ulp", {}, "EI")]
    for label, env, bump in variants:
        got = measure_files(env, bump)
        cells = "  ".join(f"{name}: {w:.2e} ({n})" + (f" {sk}" if sk else "")
                          for name, (w, n, sk) in got.items())
        print(f"  {label:34s} {cells}")
        for name, (w, _, _) in got.items():
            worst[name] = max(worst.get(name, 0.0), w)
    print("largest over every variant: " + ", ".join(f"{k} {v:.2e}" for k, v in worst.items()))


def main() -> None:
    if "--files" in sys.argv:
        files()
        return
    runs = ("backstepping_mujoco", "openloop_mujoco", "backstepping_analytic")
    worst = {r: 0.0 for r in runs}
    for run_name in runs:
        print(f"\n{run_name}: largest |run - reference| / max|reference| per signal")
        variants = [(label, env, "-") for label, env in ENVIRONMENTS.items()]
        variants += [("beam.py sin/cos/sinh/cosh + 1 ulp", {}, "trig")]
        variants += [(f"{p} + 1 ulp", {}, p) for p in ULP_INPUTS]
        for label, env, bump in variants:
            rel = measure(run_name, env, bump)
            top = max(rel.values())
            worst[run_name] = max(worst[run_name], top)
            cells = " ".join(f"{s}={v:.1e}" for s, v in rel.items())
            print(f"  {label:34s} max {top:.2e}   {cells}")
    print("\nlargest over every variant:")
    for run_name, value in worst.items():
        print(f"  {run_name:24s} {value:.2e}")


if __name__ == "__main__":
    main()
