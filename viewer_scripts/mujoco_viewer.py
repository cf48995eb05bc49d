#!/usr/bin/env python3
"""Watch the closed loop in MuJoCo's passive viewer, in real time.

    python viewer_scripts/mujoco_viewer.py --controller backstepping --set payload=600

The hydraulics and the controller run in this process; the viewer only draws. MuJoCo's viewer
needs a display (GLFW): without one this script says so and exits 1 (it checks first, since
MuJoCo would otherwise end the process).
"""

import argparse
import math
import sys
import time

from mjflex.params import ParamError, Params, parse_assignments
from mjflex.plants import MujocoPlant
from mjflex.recording import has_display
from mjflex.rollout import rollout
from mjflex.simulate import CONTROLLERS, RunSpec, make_controller


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--controller", choices=CONTROLLERS, default="backstepping")
    ap.add_argument("--duration", type=float, default=5.0, metavar="S")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--speed", type=float, default=1.0, help="playback speed (1 = real time)")
    args = ap.parse_args()
    try:
        params = Params().replace(**parse_assignments(args.overrides))
        spec = RunSpec(params=params, controller=args.controller, plant="mujoco",
                       duration=args.duration)
        spec.validate()
    except (ParamError, ValueError) as exc:
        print(f"mujoco_viewer: error: {exc}", file=sys.stderr)
        return 2
    if not (args.speed > 0):
        print("mujoco_viewer: error: --speed must be > 0", file=sys.stderr)
        return 2
    if not has_display():
        print("mujoco_viewer: no display here ($DISPLAY and $WAYLAND_DISPLAY are unset); run "
              "it on a machine with one, or record the run instead: "
              "mjflex simulate --rrd run.rrd", file=sys.stderr)
        return 1
    import mujoco.viewer

    plant = MujocoPlant(spec.params)
    with mujoco.viewer.launch_passive(plant.model, plant.data) as viewer:
        start = time.perf_counter()

        def on_tick(obs, spool, diag):
            if not viewer.is_running():
                raise _ViewerClosed
            viewer.sync()
            lag = obs.t / args.speed - (time.perf_counter() - start)
            if lag > 0:
                time.sleep(lag)

        try:
            traj = rollout(plant, make_controller(spec), theta0=spec.theta0,
                           theta_final=spec.theta_final, duration=spec.duration,
                           on_tick=on_tick, belief=spec.controller_belief().params)
        except _ViewerClosed:
            print("viewer closed")
            return 0
    print(f"{traj.failure or 'completed'}: theta = {math.degrees(traj.theta[-1]):.2f} deg at "
          f"t = {traj.t[-1]:.3f} s")
    return 0


class _ViewerClosed(Exception):
    pass


if __name__ == "__main__":
    sys.exit(main())
