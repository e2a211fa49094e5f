"""`laban verify` and `laban render-motion`: thin handlers over laban.backends.verify.

Nothing heavy at module level: numpy, placo and mujoco load inside the handlers.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("verify", help="play compiled gestures in MuJoCo and check tracking, limits, collisions, legibility")
    p.add_argument("source", nargs="?", metavar="FILE|NAME", help="a .lab file or a library gesture name")
    p.add_argument("--robot", "-r", default=None, metavar="R", help="bundled robot name or robot.toml path (default pepper)")
    p.add_argument("--all", action="store_true", help="every gesture of the bundled library")
    p.add_argument("--all-robots", action="store_true", help="on every bundled robot")
    p.add_argument("--json", action="store_true", help="print the report(s) as JSON")
    p.add_argument("--detail", action="store_true", help="with --json: per-joint tracking, per-symbol legibility, sim timing")
    p.add_argument("--seed", type=int, default=0, metavar="N", help="seed of the score's variation blocks (default 0)")
    p.add_argument("--quiet", "-q", action="store_true", help="no diagnostics, only the result line / table")
    p.set_defaults(handler=cmd_verify)

    p = sub.add_parser("render-motion", help="render the simulated performance offscreen (.png, .gif or .mp4)")
    p.add_argument("source", metavar="FILE|NAME", help="a .lab file or a library gesture name")
    p.add_argument("--robot", "-r", default="pepper", metavar="R", help="bundled robot name or robot.toml path (default pepper)")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="output file: .png (key frames, or --time), .gif or .mp4")
    p.add_argument("--fps", type=float, default=20.0, help="frames per second of .gif/.mp4 (default 20)")
    p.add_argument("--size", default="480x360", metavar="WxH", help="picture size in pixels (default 480x360)")
    p.add_argument("--time", type=float, default=None, metavar="S", help=".png: the frame at S seconds instead of the key frames")
    p.add_argument("--seed", type=int, default=0, metavar="N", help="seed of the score's variation blocks (default 0)")
    p.set_defaults(handler=cmd_render_motion)


def _usage(msg: str, hint: str | None = None):
    from laban.lang.errors import Diagnostic, LabanError, Severity

    return LabanError(Diagnostic("VER-E003", Severity.ERROR, msg, hint=hint))


class _Progress:
    """A one-line progress bar on stderr, only when stderr is a terminal."""

    def __init__(self) -> None:
        self.on = sys.stderr.isatty()
        self.t0 = time.perf_counter()

    def __call__(self, i: int, n: int, what: str) -> None:
        if not self.on:
            return
        w = 30
        k = int(w * i / max(n, 1))
        el = time.perf_counter() - self.t0
        sys.stderr.write(f"\r[{'#' * k}{'.' * (w - k)}] {i}/{n} {el:5.1f} s {what[:40]:<40}")
        if i >= n:
            sys.stderr.write("\r" + " " * (w + 90) + "\r")
        sys.stderr.flush()


def _print_diags(rep) -> None:
    from laban.lang.errors import render_from_files

    if rep.diagnostics:
        print(render_from_files(rep.diagnostics), file=sys.stderr)


def cmd_verify(args: argparse.Namespace) -> int:
    from laban.backends.robots import get_robot, list_robots

    if args.all_robots and args.robot:
        raise _usage("--robot and --all-robots exclude each other")
    if args.all_robots and not args.all:
        raise _usage("--all-robots goes with --all", hint="laban verify --all --all-robots")
    if args.all and args.source:
        raise _usage("give a gesture or --all, not both")
    if not args.all and not args.source:
        raise _usage("nothing to verify", hint="laban verify gesture.lab --robot pepper, or laban verify --all")
    from laban.backends.verify.verifier import verify_gesture, verify_many
    from laban.backends.verify.report import summary_table

    if args.all:
        from laban.stdlib_gestures import library

        robots = list_robots() if args.all_robots else [args.robot or "pepper"]
        for r in robots:  # a robot.toml that is missing or wrong: its one error, exit 2 (not 92 `compile`)
            get_robot(r)
        reports = verify_many(library().names(), robots, progress=_Progress(), seed=args.seed)
        if args.json:  # JSON on stdout, the table for people on stderr
            print(json.dumps([r.to_json(detail=args.detail) for r in reports], indent=1))
            if not args.quiet:
                print(summary_table(reports), file=sys.stderr)
        else:
            print(summary_table(reports))
        return 0 if all(r.passed for r in reports) else 1

    source = args.source
    if source == "-":
        source = sys.stdin.read()
    rep = verify_gesture(source, args.robot or "pepper", seed=args.seed)
    if args.json:
        print(json.dumps(rep.to_json(detail=args.detail), indent=1))
    else:
        if not args.quiet:
            _print_diags(rep)
        t = rep.tracking
        lg = rep.legibility
        mr = "-" if lg.get("match_rate") is None else f"{lg['match_rate']:.2f}"
        p = rep.primary_reason
        result = "passed" if rep.passed else f"FAILED ({rep.failure_kind}{': ' + p.category if p else ''})"
        print(f"{rep.gesture} on {rep.robot}: {result}; tracking RMS "
              f"{t['rms_deg']:.2f} deg (max {t['max_deg']:.2f}); {len(rep.limit_violations)} limit findings, "
              f"{len(rep.collisions)} collisions; legibility {mr} ({lg.get('matched', 0)}/{lg.get('reachable', 0)} "
              f"reachable symbols), D = {lg['distance_rad']:.2f} rad; simulated at {rep.sim.get('realtime_factor', 0):.0f}x real time"
              + (f"; collision geometry {rep.sim['collision_geometry']}" if rep.sim.get("collision_geometry") else ""))
    return 0 if rep.passed else 1


def cmd_render_motion(args: argparse.Namespace) -> int:
    from laban.backends.verify.render import render_motion

    try:
        w, h = (int(x) for x in args.size.lower().split("x"))
    except ValueError:
        raise _usage(f"bad --size {args.size!r}", hint="WIDTHxHEIGHT, e.g. 640x480") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise _usage(f"--size {args.size} out of range (16..4096 pixels)")
    if args.fps <= 0 or args.fps > 120:
        raise _usage(f"--fps {args.fps} out of range (0 < fps <= 120)")
    out = render_motion(args.source, args.robot, args.output, fps=args.fps, width=w, height=h, time=args.time,
                        seed=args.seed)
    print(f"wrote {out['path']}: {out['frames']} frame(s), {out['seconds']:.2f} s of motion", file=sys.stderr)
    return 0
