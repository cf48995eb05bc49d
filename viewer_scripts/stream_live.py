#!/usr/bin/env python3
"""Run one rollout and stream it live to a rerun viewer as it is computed.

    python viewer_scripts/stream_live.py --plant mujoco --set payload=600
    python viewer_scripts/stream_live.py --connect rerun+http://HOST:9876/proxy
    python viewer_scripts/stream_live.py --save live.rrd     # no viewer: write the stream

By default a local viewer is spawned; that needs a display. Without one, use --save or
--connect to a viewer running elsewhere. Streams every --every-th control tick (default 10).
"""

import argparse
import math
import sys

import rerun as rr

from mjflex.params import ParamError, Params, parse_assignments
from mjflex.plants import make_plant
from mjflex.recording import blueprint, has_display
from mjflex.rollout import rollout
from mjflex.simulate import CONTROLLERS, PLANTS, RunSpec, make_controller


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--plant", choices=PLANTS, default="mujoco")
    ap.add_argument("--controller", choices=CONTROLLERS, default="backstepping")
    ap.add_argument("--duration", type=float, default=5.0, metavar="S")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--every", type=int, default=10, metavar="N", help="stream every N ticks")
    sink = ap.add_mutually_exclusive_group()
    sink.add_argument("--connect", metavar="URL", help="stream to a running viewer")
    sink.add_argument("--save", metavar="FILE.rrd", help="write the stream to a file instead")
    args = ap.parse_args()
    try:
        params = Params().replace(**parse_assignments(args.overrides))
        spec = RunSpec(params=params, controller=args.controller, plant=args.plant,
                       duration=args.duration)
        spec.validate()
    except (ParamError, ValueError) as exc:
        print(f"stream_live: error: {exc}", file=sys.stderr)
        return 2
    if args.every < 1:
        print("stream_live: error: --every must be >= 1", file=sys.stderr)
        return 2
    if not (args.save or args.connect) and not has_display():
        print("stream_live: no display here to spawn a viewer ($DISPLAY and $WAYLAND_DISPLAY "
              "are unset); use --save FILE.rrd, or --connect URL to a viewer elsewhere",
              file=sys.stderr)
        return 1
    rec = rr.RecordingStream("mjflex-live")
    bp = blueprint(args.controller != "open-loop", args.controller == "backstepping")
    if args.save:
        rec.save(args.save, default_blueprint=bp)
    elif args.connect:
        rec.connect_grpc(args.connect, default_blueprint=bp)
    else:
        rec.spawn(default_blueprint=bp)
    plant = make_plant(spec.plant, spec.params)
    theta_d = math.degrees(spec.theta_final)
    tick = [0]

    def on_tick(obs, spool, diag):
        tick[0] += 1
        if tick[0] % args.every:
            return
        rec.set_time("sim_time", duration=obs.t)
        rec.log("plots/theta", rr.Scalars([math.degrees(obs.theta), theta_d]))
        rec.log("plots/tip_deflection", rr.Scalars(obs.tip_deflection))
        rec.log("plots/spool", rr.Scalars(spool))
        rec.log("plots/torque", rr.Scalars(obs.torque))
        rec.log("plots/pressure", rr.Scalars([obs.p1, obs.p2]))
        if "s" in diag:
            rec.log("plots/sliding/s", rr.Scalars(diag["s"]))
        if "z" in diag:
            rec.log("plots/backstepping/z", rr.Scalars(diag["z"]))
        points, pin, base = plant.boom_geometry()
        rec.log("world/boom", rr.LineStrips3D([points], radii=0.08, colors=[[230, 150, 30]]))
        rec.log("world/cylinder", rr.LineStrips3D([[base, pin]], radii=0.06))
        rec.log("world/payload", rr.Points3D([points[-1]], radii=0.25))

    traj = rollout(plant, make_controller(spec), theta0=spec.theta0, theta_final=spec.theta_final,
                   duration=spec.duration, on_tick=on_tick,
                   belief=spec.controller_belief().params)
    rec.flush()
    print(f"streamed {traj.t.size} ticks ({traj.failure or 'completed'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
