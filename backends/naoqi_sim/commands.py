"""`laban naoqi-sim`: a virtual Pepper or NAO over real NAOqi messaging (qi)."""

from __future__ import annotations

import argparse
import sys
import time

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("naoqi-sim", help="a simulated Pepper/NAO serving ALMotion, ALTextToSpeech, ... over qi")
    p.add_argument("--robot", "-r", default="pepper", help="bundled robot name or robot.toml path (default pepper)")
    p.add_argument("--listen", default="tcp://127.0.0.1:9559", metavar="URL",
                   help="qi endpoint to listen on (default tcp://127.0.0.1:9559; port 0 picks a free one)")
    p.add_argument("--realtime", dest="realtime", action="store_true", default=True,
                   help="step the physics in real time (default)")
    p.add_argument("--no-realtime", dest="realtime", action="store_false",
                   help="step as fast as possible while something moves or waits")
    p.add_argument("--render", metavar="OUT.mp4", help="on exit, write a video of what the robot did (.mp4 or .gif)")
    p.add_argument("--log", metavar="OUT.npz|OUT.json", help="on exit, write the joint log (commanded and measured)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="stop after S seconds of wall time (default: until Ctrl-C)")
    p.add_argument("--no-synthesis", action="store_true", help="time speech by estimate even if espeak-ng is installed")
    p.set_defaults(handler=cmd_naoqi_sim)


def cmd_naoqi_sim(args: argparse.Namespace) -> int:
    if args.render:
        from laban.backends.simmodel import select_gl

        select_gl()  # before mujoco is imported: the offscreen GL backend is chosen then
    from .joints import NaoqiError
    from .server import NaoqiSim

    try:
        sim = NaoqiSim(args.robot, listen=args.listen, realtime=args.realtime, synthesise=not args.no_synthesis)
    except NaoqiError as e:
        print(f"laban naoqi-sim: {e.reason}", file=sys.stderr)
        return 2
    print(f"naoqi-sim: {sim.body.robot.name} listening on {sim.url} "
          "(ALMotion, ALTextToSpeech, ALRobotPosture, ALMemory, LabanSim); Ctrl-C to stop", file=sys.stderr, flush=True)
    try:
        end = None if args.duration is None else time.monotonic() + args.duration
        while end is None or time.monotonic() < end:
            time.sleep(0.1)
    except KeyboardInterrupt:
        pass
    finally:
        sim.close()
    from .record import write_log, write_video

    if args.log:
        print(f"naoqi-sim: joint log -> {write_log(sim.body, args.log)}", file=sys.stderr)
    if args.render:
        print(f"naoqi-sim: video -> {write_video(sim.body, args.render)}", file=sys.stderr)
    return 0
