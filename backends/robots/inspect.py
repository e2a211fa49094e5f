"""``laban robots inspect MODEL.urdf|robot.toml`` and the printing of ``laban robots init``.

The tree: every link (mass, collision shapes) and every joint (type, axis in the root
frame at q = 0, limits, effort), indented by depth. For a robot.toml also what the
description makes of it: the columns, the collision geometry in use (shapes per link on
the verifier's model) and the reach per column (directions of 26 whose geometric floor is
within the description's threshold, from the seed table).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from laban.backends.robots.urdf_tree import UrdfTree, read_tree

__all__ = ["cmd_init", "cmd_inspect", "tree_lines"]


def tree_lines(t: UrdfTree) -> list[str]:
    P = t.poses()
    out = [f"{t.name}: {len(t.links)} links, {len(t.joints)} joints ({len(t.actuated)} actuated), root {t.root}"]

    def link_text(name: str) -> str:
        ln = t.links[name]
        shapes = ",".join(ln.shapes) or "no shape"
        bad = f"  ! {ln.inertia_note}" if not ln.inertia_ok else ""
        return f"{name} [{ln.mass:.3g} kg, {shapes}]{bad}"

    def walk(link: str, depth: int) -> None:
        for j in t.children.get(link, ()):
            pad = "  " * depth
            if j.type == "fixed":
                out.append(f"{pad}- {j.name} (fixed) -> {link_text(j.child)}")
            else:
                ax = P[j.child][:3, :3] @ np.asarray(j.axis)
                lim = "" if j.type == "continuous" else f" [{j.lower:.3g}, {j.upper:.3g}]"
                unit = "N" if j.type == "prismatic" else "N m"
                mim = f" mimic {j.mimic}" if j.mimic else ""
                out.append(f"{pad}- {j.name} ({j.type}{mim}) axis {np.round(ax, 2).tolist()}{lim} "
                           f"effort {j.effort:g} {unit} -> {link_text(j.child)}")
            walk(j.child, depth + 1)

    out.append(link_text(t.root))
    walk(t.root, 1)
    return out


def cmd_inspect(args: argparse.Namespace) -> int:
    path = Path(args.model)
    if path.suffix == ".toml" or path.is_dir():
        from laban.backends.robots import get_robot

        robot = get_robot(path)
        for line in tree_lines(read_tree(robot.urdf_path, robot.urdf_text())):
            print(line)
        print()
        for line in description_lines(robot):
            print(line)
        return 0
    for line in tree_lines(read_tree(path)):
        print(line)
    return 0


def description_lines(robot) -> list[str]:
    """Columns, collision geometry in use, reach per column (builds the seed table)."""
    from laban.backends.seeds import seed_table
    from laban.backends.simmodel import sim_model_for

    out = [f"{robot.name}: {robot.description}"]
    for col, seg in robot.segments.items():
        how = f"{seg.frame} axis {list(seg.facing)}" if seg.is_axis else f"{seg.origin} -> {seg.end}"
        out.append(f"  {col:<14} {how}")
    out.append(f"  rewrite        {', '.join(robot.rewrite)}")
    sm = sim_model_for(robot)
    shaped = sorted({b for b in sm.geom_body})
    out.append(f"  collision      {sm.geometry} ({'declared' if robot.collision_geometry else 'automatic'}): "
               f"{sm.model.ngeom} shapes on {len(shaped)} links, {len(sm.excluded_pairs)} excluded pairs")
    for a, b, why in robot.ignore_contacts:
        out.append(f"    ignore {a} / {b}: {why}")
    for fix in robot.urdf_fixes:
        out.append(f"  model fix      {fix}")
    table = seed_table(robot)
    thr = robot.reach_threshold_deg
    for g, arm in sorted(table.arms.items()):
        n_up = int(np.sum(arm.upper_floor <= thr))
        pairs = int(np.sum(arm.pair_err[:, :, 1] <= thr)) if arm.pair_err is not None else None
        out.append(f"  reach {g:<9} upper arm {n_up}/26" + (f", (upper arm, forearm) pairs {pairs}/676" if pairs is not None else ""))
    if table.head is not None:
        out.append(f"  reach head      {int(np.sum(table.head.floor <= thr))}/26")
    return out


def cmd_init(args: argparse.Namespace) -> int:
    from laban.backends.robots.init import init_robot
    from laban.backends.seeds import seed_table

    rep = init_robot(args.model, args.output, name=args.robot_name, force=args.force)
    print(f"wrote {rep.path} ({rep.seconds:.1f} s)")
    print("guessed:")
    for g in rep.guessed:
        print(f"  - {g}")
    print("check:")
    for c in rep.check:
        print(f"  - {c}")
    from laban.backends.robots import get_robot

    robot = get_robot(rep.path)
    import time

    t0 = time.perf_counter()
    seed_table(robot)
    print(f"seed table built in {time.perf_counter() - t0:.1f} s (cached for compile)")
    for line in description_lines(robot)[1:]:
        if line.strip().startswith("reach"):
            print(line)
    print(f"next: laban compile GESTURE --robot {rep.path}   |   laban verify --all --robot {rep.path}")
    return 0
