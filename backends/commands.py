"""`laban robots` and `laban compile`: thin handlers over the robot backends.

Nothing heavy at module level: placo, pinocchio and numpy load inside the handlers.
"""

from __future__ import annotations

import argparse
import json
import sys

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("robots", help="list the bundled robots; `robots init MODEL.urdf`, `robots inspect MODEL`",
                       description="laban robots [ROBOT]: the bundled robots, or one. "
                                   "laban robots init MODEL.urdf [-o DIR]: draft a robot.toml from a URDF. "
                                   "laban robots inspect MODEL.urdf|robot.toml: the kinematic tree (and, for a "
                                   "robot.toml, reach per column and the collision geometry in use).")
    p.add_argument("name", nargs="?", metavar="ROBOT|init|inspect", help="show one robot (name or robot.toml path)")
    p.add_argument("model", nargs="?", metavar="MODEL", help="for init / inspect: a URDF (or robot.toml for inspect)")
    p.add_argument("-o", "--output", metavar="DIR", help="init: write DIR/robot.toml (default ./<model name>/)")
    p.add_argument("--robot-name", metavar="NAME", help="init: the robot's name (default: the URDF's file name)")
    p.add_argument("--force", action="store_true", help="init: overwrite an existing robot.toml")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(handler=cmd_robots)

    p = sub.add_parser("compile", help="compile a gesture (.lab file or library name) into a joint trajectory")
    p.add_argument("source", metavar="FILE|NAME", help="a .lab file, '-' for stdin, or a library gesture name")
    p.add_argument("--robot", "-r", default="pepper", metavar="R", help="bundled robot name or robot.toml path (default pepper)")
    p.add_argument("-o", "--output", metavar="OUT", help="write the trajectory here (default: stdout)")
    p.add_argument("--format", "-f", choices=("json", "csv", "naoqi", "joint-trajectory-json", "rosbag2"), default="json",
                   help="output format (default json); rosbag2 writes a bag directory at -o DIR (docs/ros2.md)")
    p.add_argument("--topic", default=None, metavar="TOPIC",
                   help="rosbag2 / joint-trajectory-json: the topic (default /joint_trajectory_controller/joint_trajectory)")
    p.add_argument("--start-delay", type=float, default=0.0, metavar="S",
                   help="rosbag2 / joint-trajectory-json: add S seconds to every point's time_from_start (default 0)")
    p.add_argument("--rate", type=float, default=None, metavar="HZ", help="sampling rate [Hz] (default 50)")
    p.add_argument("--seed", type=int, default=0, metavar="N", help="seed of the score's variation blocks (default 0)")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="retime the score to S seconds first")
    p.add_argument("--summary", action="store_true",
                   help="print only the summary (duration, joints, fidelity, diagnostics), no trajectory")
    p.add_argument("--quiet", "-q", action="store_true", help="do not print diagnostics on stderr")
    p.set_defaults(handler=cmd_compile)


def cmd_robots(args: argparse.Namespace) -> int:
    from laban.backends.robots import get_robot, list_robots

    if args.name in ("init", "inspect"):
        from laban.lang.errors import Diagnostic, LabanError, Severity

        if not args.model:
            raise LabanError(Diagnostic("CLI-E001", Severity.ERROR, f"laban robots {args.name}: missing MODEL",
                                        hint=f"laban robots {args.name} path/to/model.urdf"))
        from laban.backends.robots.inspect import cmd_init, cmd_inspect

        return (cmd_init if args.name == "init" else cmd_inspect)(args)
    if args.model:
        from laban.lang.errors import Diagnostic, LabanError, Severity

        raise LabanError(Diagnostic("CLI-E001", Severity.ERROR, f"laban robots: unexpected argument {args.model!r}",
                                    hint="laban robots [ROBOT] | init MODEL.urdf [-o DIR] | inspect MODEL"))

    robots = [get_robot(args.name)] if args.name else [get_robot(n) for n in list_robots()]
    if args.json:
        print(json.dumps([r.summary() for r in robots] if not args.name else robots[0].summary(), indent=2))
        return 0
    if args.name:
        r = robots[0]
        print(f"{r.name}: {r.description}")
        print(f"  model      {r.urdf_path}")
        print(f"  DOF        {r.dof} (output joints: {', '.join(r.joints)})")
        for col, seg in r.segments.items():
            how = f"{seg.frame} axis {list(seg.facing)}" if seg.is_axis else f"{seg.origin} -> {seg.end}"
            print(f"  {col:<14} {how}")
        print(f"  torso yaw  {r.torso_yaw_joint or 'none'}")
        print(f"  rewrite    {', '.join(r.rewrite) or 'none'}")
        print(f"  collision  {r.collision_geometry or 'automatic'} geometry"
              + (f", fallback {r.collision_fallback}" if r.collision_geometry else "")
              + f"; {len(r.ignore_contacts)} ignored pair(s), {len(r.drop_shapes)} dropped shape(s); "
              f"start pose {r.collision_start}")
        if tuple(r.root_up) != (0.0, 0.0, 1.0):
            print(f"  root up    {list(r.root_up)}")
        for j, e in r.effort.items():
            print(f"  effort     {j} = {e:g} (robot.toml overrides the URDF)")
        for fix in r.urdf_fixes:
            print(f"  model fix  {fix}")
        if r.attribution:
            print(f"  source     {r.attribution}")
        return 0
    print(f"{'robot':<12} {'DOF':>4} {'out':>4}  {'torso yaw':<16} rewrite rules")
    for r in robots:
        print(f"{r.name:<12} {r.dof:>4} {len(r.joints):>4}  {(r.torso_yaw_joint or '-'):<16} {', '.join(r.rewrite)}")
    return 0


def cmd_compile(args: argparse.Namespace) -> int:
    from laban.backends.compile import DEFAULT_RATE, compile_gesture
    from laban.lang.errors import render_from_files

    source = args.source
    if source == "-":
        source = sys.stdin.read()
    traj = compile_gesture(source, args.robot, rate=args.rate if args.rate is not None else DEFAULT_RATE, seed=args.seed,
                           target_duration=args.duration)
    if args.summary:
        print(traj.summary())
    elif args.format in ("rosbag2", "joint-trajectory-json"):
        _write_ros(traj, args)
    else:
        text = traj.format(args.format)
        if args.output:
            with open(args.output, "w", encoding="utf-8") as f:
                f.write(text if text.endswith("\n") else text + "\n")
            if not args.quiet:
                print(traj.summary(), file=sys.stderr)
        else:
            sys.stdout.write(text if text.endswith("\n") else text + "\n")
    if not args.quiet and traj.diagnostics:
        # --summary: one line per diagnostic, no excerpts
        print(render_from_files(traj.diagnostics, excerpts=not args.summary), file=sys.stderr)
    return 0


def _write_ros(traj, args: argparse.Namespace) -> None:
    """The ROS 2 formats (laban.backends.ros): a rosbag2 directory, or rosbridge JSON."""
    from laban.backends import ros
    from laban.lang.errors import Diagnostic, LabanError, Severity

    topic = args.topic or ros.DEFAULT_TOPIC
    if args.format == "rosbag2":
        if not args.output:
            raise LabanError(Diagnostic("ROB-E020", Severity.ERROR, "--format rosbag2 writes a directory: give -o DIR",
                                        hint="laban compile hello --robot pepper --format rosbag2 -o hello_bag"))
        path = ros.write_rosbag2(traj, args.output, topic=topic, start_delay=args.start_delay)
        if not args.quiet:
            print(f"wrote {path} ({len(traj.times)} points on {topic}); play it with: ros2 bag play {path}", file=sys.stderr)
        return
    text = ros.to_rosbridge_json(traj, topic=topic, start_delay=args.start_delay)
    if args.output:
        with open(args.output, "w", encoding="utf-8") as f:
            f.write(text + "\n")
    else:
        sys.stdout.write(text + "\n")
