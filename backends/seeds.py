"""Per-robot seed tables: the best joint solutions for every discrete direction.

Directions are discrete (26 per segment), so the robust and fast design (ROBOTICS_NOTES,
pitfall 3) is a table, built once per robot by multi-start IK, of the best joints for each
head direction and each (upper arm, forearm) direction pair, per arm. The compiler seeds
each key pose from it and refines with a few QP steps. The table also gives each
direction's *geometric floor* (the best error the robot can achieve), used by the
``nearest_reachable`` rule and the fidelity report.

Tables of the bundled robots ship as package data (``robots/<name>/seeds.json``); a user
robot's table is built on first use and cached in ``seeds/`` of laban's cache folder
(:func:`laban.cachedir.cache_root`). Both are keyed by :meth:`Robot.fingerprint`.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from laban.backends.geometry import angle_deg
from laban.cachedir import cache_root
from laban.backends.robots.description import Robot
from laban.lang.directions import WELL_DEFINED_DIRECTIONS, Direction

__all__ = ["SeedTable", "ArmTable", "HeadTable", "seed_table", "build_seed_table", "ik_starts", "angle_deg", "DIRECTIONS",
           "FORMAT_VERSION"]

FORMAT_VERSION = 5  # 5: collisions judged by the one contact model (contact.py), not pinocchio's
DIRECTIONS: tuple[Direction, ...] = WELL_DEFINED_DIRECTIONS
DIR_INDEX: dict[Direction, int] = {d: i for i, d in enumerate(DIRECTIONS)}
VECTORS = np.array([d.vector() for d in DIRECTIONS], dtype=float)
_TIE_DEG = 0.5  # solutions within this of the best are "equally good" (tie-break candidates)
_COLLISION_PENALTY = 30.0  # [deg] handicap of a self-colliding solution when choosing


@dataclass
class ArmTable:
    """One arm: ``upper_floor[u]`` best upper-arm error [deg] for direction u;
    ``upper[u]`` candidate joint vectors (group order) for the upper arm alone; for a
    robot with forearm DOF, ``pair_err[u, f]`` = (upper, forearm) errors [deg] of the best
    solution of the pair and ``pair_q[(u, f)]`` its candidate joint vectors."""

    joints: list[str]
    upper_floor: np.ndarray
    upper: list[list[list[float]]]
    pair_err: np.ndarray | None = None
    pair_q: dict[tuple[int, int], list[list[float]]] = field(default_factory=dict)
    colliding: list[tuple[int, int]] = field(default_factory=list)  # pairs with no collision-free solution

    def to_json(self) -> dict:
        d = {"joints": self.joints, "upper_floor": _r(self.upper_floor.tolist()), "upper": _r(self.upper),
             "colliding": [list(p) for p in self.colliding]}
        if self.pair_err is not None:
            d["pair_err"] = _r(self.pair_err.tolist())
            d["pair_q"] = {f"{u},{f}": _r(q) for (u, f), q in self.pair_q.items()}
        return d

    @classmethod
    def from_json(cls, d: dict) -> "ArmTable":
        pe = np.array(d["pair_err"]) if "pair_err" in d else None
        pq = {tuple(int(x) for x in k.split(",")): v for k, v in d.get("pair_q", {}).items()}
        return cls(d["joints"], np.array(d["upper_floor"]), d["upper"], pe, pq,  # type: ignore[arg-type]
                   [tuple(p) for p in d.get("colliding", [])])

    def forearm_floor(self, u: int, f: int) -> float:
        assert self.pair_err is not None
        return float(self.pair_err[u, f, 1])


@dataclass
class HeadTable:
    joints: list[str]
    floor: np.ndarray
    q: list[list[list[float]]]

    def to_json(self) -> dict:
        return {"joints": self.joints, "floor": _r(self.floor.tolist()), "q": _r(self.q)}

    @classmethod
    def from_json(cls, d: dict) -> "HeadTable":
        return cls(d["joints"], np.array(d["floor"]), d["q"])


@dataclass
class SeedTable:
    robot: str
    fingerprint: str
    arms: dict[str, ArmTable]  # "right_arm", "left_arm"
    head: HeadTable | None
    build_seconds: float = 0.0

    def to_json(self) -> dict:
        return {
            "format": FORMAT_VERSION,
            "robot": self.robot,
            "fingerprint": self.fingerprint,
            "directions": [str(d) for d in DIRECTIONS],
            "build_seconds": round(self.build_seconds, 2),
            "arms": {k: v.to_json() for k, v in self.arms.items()},
            "head": self.head.to_json() if self.head else None,
        }

    @classmethod
    def from_json(cls, d: dict) -> "SeedTable":
        return cls(d["robot"], d["fingerprint"], {k: ArmTable.from_json(v) for k, v in d["arms"].items()},
                   HeadTable.from_json(d["head"]) if d.get("head") else None, d.get("build_seconds", 0.0))


def _r(x):
    if isinstance(x, float):
        return round(x, 5)
    if isinstance(x, list):
        return [_r(v) for v in x]
    return x


# -- building -----------------------------------------------------------------------------


def _halton(n: int, dim: int) -> np.ndarray:
    primes = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29][:dim]
    out = np.zeros((n, dim))
    for j, p in enumerate(primes):
        for i in range(n):
            f, r, k = 1.0, 0.0, i + 1
            while k > 0:
                f /= p
                r += f * (k % p)
                k //= p
            out[i, j] = r
    return out


def ik_starts(kin, joints: list[str], n: int) -> list[np.ndarray]:
    """Rest, plus a quasi-random spread of the group's joints inside their limits."""
    idx = [kin.index[j] for j in joints]
    lo, hi = kin.lower[idx], kin.upper[idx]
    pts = [kin.rest.copy()]
    for h in _halton(n, len(joints)):
        q = kin.rest.copy()
        q[idx] = lo + (hi - lo) * (0.1 + 0.8 * h)
        pts.append(q)
    return pts


def _distinct(cands: list[tuple[float, np.ndarray]], best: float, idx: list[int], keep: int = 3,
              min_dist: float = 0.25) -> list[list[float]]:
    out: list[np.ndarray] = []
    for err, q in sorted(cands, key=lambda c: c[0]):
        if err > best + _TIE_DEG:
            break
        g = q[idx]
        if all(np.max(np.abs(g - o)) > min_dist for o in out):
            out.append(g)
        if len(out) >= keep:
            break
    return [o.tolist() for o in out]


def _finite(x: float) -> float:
    return float(x) if math.isfinite(x) else 180.0


def _build_arm(kin, side: str) -> ArmTable:
    upper_col, fore_col = f"{side}_arm", f"{side}_forearm"
    joints = list(kin.robot.groups[upper_col])
    idx = [kin.index[j] for j in joints]
    n = len(DIRECTIONS)
    upper_floor = np.zeros(n)
    upper: list[list[list[float]]] = []
    starts = ik_starts(kin, joints, 10)
    upper_sols: list[list[np.ndarray]] = []
    for u in range(n):
        tgt = {upper_col: VECTORS[u]}
        cands = []
        for s in starts:
            q = kin.solve(s, tgt, iterations=40, tol=1e-6)
            kin.set_q(q)
            cands.append((kin.errors_deg(tgt)[upper_col], q))
        cands = [(_finite(e), q) for e, q in cands]  # a failed solve (NaN) loses, never poisons min()
        best = min(c[0] for c in cands)
        upper_floor[u] = best
        upper.append(_distinct(cands, best, idx))
        upper_sols.append([q for e, q in sorted(cands, key=lambda c: c[0]) if e <= best + _TIE_DEG][:4])
    table = ArmTable(joints, upper_floor, upper)
    if fore_col in kin.segments:
        _build_pairs(kin, side, table, upper_sols)
    return table


def _collides_for(kin, group: str):
    """``q -> bool``: ``q`` has a contact beyond the rest pose's (and the shared tolerance,
    contact.DEPTH_TOL) on a body ``group`` moves, in the one contact model the compiler's
    key-pose and path checks and the verifier use (backends/contact.py)."""
    from laban.backends.contact import contact_model_for

    cm = contact_model_for(kin.robot, kin.joint_names)
    if not cm.active:
        return lambda q: False
    base = dict(cm.rest_depth)
    return lambda q: bool(cm.beyond(q, base, group=group))


def _pair_bases(kin, joints: list[str], sols: list[np.ndarray], elbow_starts: list[np.ndarray]) -> list[np.ndarray]:
    """Starts for a (u, f) pair: the upper arm's best solutions, each with the elbow
    joints varied (the shoulder solution kept)."""
    bases = []
    for qb in sols[:3]:
        bases.append(qb)
        for es in elbow_starts[1:]:
            q = qb.copy()
            for j in joints[2:]:
                q[kin.index[j]] = es[kin.index[j]]
            bases.append(q)
    return bases


def _solve_pair(kin, tgt: dict, bases: list[np.ndarray], upper_col: str, fore_col: str) -> list[tuple]:
    """(upper error, forearm error, q) from each base. A base with the same bits as an
    earlier one (upper-arm solutions that ended on the same joint limits: 5 % of iCub's and
    TALOS's solves) has that one's answer: a solve is a function of its seed, targets and
    weights (the model is set to the seed first; the solver keeps nothing between solves)."""
    from laban.backends.kinematics import UNREACHABLE_FOREARM_WEIGHT

    cands = _solve_each(kin, tgt, bases, upper_col, fore_col, iterations=30)
    if min(c[1] for c in cands) > kin.robot.reach_threshold_deg:
        # Out of reach: the compiler then weights the forearm down (see
        # UNREACHABLE_FOREARM_WEIGHT); store solutions made the same way.
        low = {fore_col: UNREACHABLE_FOREARM_WEIGHT}
        cands = _solve_each(kin, tgt, [q0 for _, _, q0 in cands], upper_col, fore_col, iterations=40, weights=low)
    return cands


def _solve_each(kin, tgt: dict, seeds: list[np.ndarray], upper_col: str, fore_col: str, iterations: int,
                weights: dict | None = None) -> list[tuple]:
    """(upper error, forearm error, q) solved from each seed, once per distinct seed."""
    out, done = [], {}
    for s in seeds:
        key = s.tobytes()
        hit = done.get(key)
        if hit is None:
            q = kin.solve(s, tgt, iterations=iterations, tol=1e-6, weights=weights)
            kin.set_q(q)
            e = kin.errors_deg(tgt)
            hit = done[key] = (e[upper_col], e[fore_col], q)
        out.append(hit)
    return out


def _build_pairs(kin, side: str, table: ArmTable, upper_sols: list[list[np.ndarray]]) -> None:
    """Fill ``table``'s (upper arm, forearm) pairs: errors, candidates, colliding pairs."""
    upper_col, fore_col = f"{side}_arm", f"{side}_forearm"
    joints, idx = table.joints, [kin.index[j] for j in table.joints]
    n = len(DIRECTIONS)
    pair_err = np.zeros((n, n, 2))
    elbow_starts = ik_starts(kin, joints, 3)
    collides = _collides_for(kin, upper_col)
    for u in range(n):
        bases = _pair_bases(kin, joints, upper_sols[u], elbow_starts)
        for f in range(n):
            tgt = {upper_col: VECTORS[u], fore_col: VECTORS[f]}
            cands = _solve_pair(kin, tgt, bases, upper_col, fore_col)
            ok = [c for c in cands if c[0] <= table.upper_floor[u] + _TIE_DEG] or cands
            # Prefer solutions free of self-collision: a colliding one competes as if it
            # were _COLLISION_PENALTY degrees worse.
            hits = [collides(c[2]) for c in ok]
            pen = [(_finite(c[1]) + (_COLLISION_PENALTY if hit else 0.0), c) for c, hit in zip(ok, hits)]
            best_f = min(p for p, _ in pen)
            win = min((c for p, c in pen if p <= best_f + 1e-9), key=lambda c: c[0])
            pair_err[u, f] = (win[0], win[1])
            if all(hits):
                table.colliding.append((u, f))
            table.pair_q[(u, f)] = _distinct([(p, c[2]) for p, c in pen], best_f, idx, keep=4, min_dist=0.3)
    table.pair_err = pair_err


def _build_head(kin) -> HeadTable | None:
    """Per direction, the neck solutions that face it best *with the head upright*: a
    Labanotation head direction is where the face points, not a licence to cock the head.
    A 3-DOF neck (iCub: pitch, roll, yaw) can face higher than its pitch limit by rolling
    70 deg and yawing, which points the face closer but reads as a different gesture (and
    put iCub's head into its own upper arm). So solutions are ranked by
    ``Kinematics.head_cost`` (direction error plus a price on roll) and the floor is the
    direction error of the cheapest one. Two-joint necks (yaw + pitch) never roll."""
    if "head" not in kin.segments:
        return None
    joints = list(kin.robot.groups["head"])
    idx = [kin.index[j] for j in joints]
    n = len(DIRECTIONS)
    floor = np.zeros(n)
    qs = []
    runs: list[tuple[np.ndarray, tuple[str, ...]]] = [(s, ()) for s in ik_starts(kin, joints, 6)]
    for d in range(n):
        tgt = {"head": VECTORS[d]}
        cands, errs = [], {}
        for s, fixed in runs:
            q = kin.solve(s, tgt, iterations=40, tol=1e-6, fixed=fixed)
            kin.set_q(q)
            cands.append((kin.head_cost(tgt["head"]), q))
            errs[id(q)] = kin.errors_deg(tgt)["head"]
        best = min(cands, key=lambda c: c[0])
        floor[d] = errs[id(best[1])]
        qs.append(_distinct(cands, best[0], idx, keep=2))
    return HeadTable(joints, floor, qs)


def build_seed_table(robot: Robot) -> SeedTable:
    """Multi-start IK over every discrete direction (a few seconds per robot)."""
    from laban.backends.kinematics import kinematics_for

    t0 = time.perf_counter()
    kin = kinematics_for(robot)
    _check_groups_move(kin)
    sides = [side for side in ("right", "left") if f"{side}_arm" in robot.segments]
    arms = _arms_in_parallel(robot, kin, sides) if len(sides) > 1 and _jobs() > 1 else None
    if arms is None:
        arms = {f"{side}_arm": _build_arm(kin, side) for side in sides}
    head = _build_head(kin)
    kin.set_q(kin.rest)
    return SeedTable(robot.name, robot.fingerprint(), arms, head, time.perf_counter() - t0)


def _jobs() -> int:
    """Processes for the arms' tables: ``$LABAN_SEED_JOBS``, default the CPUs (at most 2:
    one per arm)."""
    try:
        return max(1, int(os.environ.get("LABAN_SEED_JOBS", "") or min(2, os.cpu_count() or 1)))
    except ValueError:
        return 1


def _arm_job(path: str, side: str) -> ArmTable:
    from laban.backends.kinematics import kinematics_for
    from laban.backends.robots import get_robot

    return _build_arm(kinematics_for(get_robot(path)), side)


def _arms_in_parallel(robot: Robot, kin, sides: list[str]) -> dict[str, ArmTable] | None:
    """The last arm's table in a process of its own while this one builds the others (they
    are independent: the same tables as one after the other, in about half the wall time on
    two cores; one process started, not one per arm, as a start costs a second of CPU:
    imports, the kinematic and the contact models). None when a process cannot be started
    here (the caller builds them in turn)."""
    import concurrent.futures as cf
    import multiprocessing as mp

    try:
        with cf.ProcessPoolExecutor(1, mp_context=mp.get_context("spawn")) as ex:
            fut = ex.submit(_arm_job, str(robot.path), sides[-1])
            arms = {f"{side}_arm": _build_arm(kin, side) for side in sides[:-1]}
            arms[f"{sides[-1]}_arm"] = fut.result()
            return {f"{side}_arm": arms[f"{side}_arm"] for side in sides}
    except (OSError, cf.process.BrokenProcessPool, RuntimeError):
        return None


def _check_groups_move(kin) -> None:
    """A located error (not a crash in the builder) when a group's joints cannot turn its
    segment: each segment must change direction when some joint of its group moves."""
    from laban.lang.errors import Diagnostic, LabanError, Severity

    robot = kin.robot
    for col in kin.segments:
        g = robot.group_of_column(col)
        joints = robot.groups.get(g, ())
        kin.set_q(kin.rest)
        v0 = kin.segment_vector(col)
        moved = False
        for j in joints:
            q = kin.rest.copy()
            i = kin.index[j]
            q[i] = q[i] + 0.1 if q[i] + 0.1 <= kin.upper[i] else q[i] - 0.1
            kin.set_q(q)
            if float(np.linalg.norm(kin.segment_vector(col) - v0)) > 1e-4:
                moved = True
                break
        kin.set_q(kin.rest)
        if not moved or not np.all(np.isfinite(v0)):
            raise LabanError(Diagnostic("ROB-E002", Severity.ERROR,
                                        f"{robot.path}: `groups.{g}`: none of {', '.join(joints)} turns segment {col!r}",
                                        hint="list the joints between the segment's frames and the torso frame "
                                             "(`laban robots inspect` prints the tree)"))


# -- loading ------------------------------------------------------------------------------

_TABLES: dict[str, SeedTable] = {}


def _cache_dir() -> Path:
    return cache_root()


def table_paths(robot: Robot) -> list[Path]:
    """Where a table may be: beside the description (shipped), then the user cache."""
    return [robot.path.parent / "seeds.json", _cache_dir() / "seeds" / f"{robot.name}-{robot.fingerprint()}.json"]


def seed_table(robot: Robot, *, build: bool = True) -> SeedTable:
    """The robot's seed table: memory, shipped file, user cache, else built and cached."""
    fp = robot.fingerprint()
    hit = _TABLES.get(fp)
    if hit is not None:
        return hit
    for p in table_paths(robot):
        try:
            d = json.loads(p.read_text())
        except (OSError, ValueError):
            continue
        if d.get("format") == FORMAT_VERSION and d.get("fingerprint") == fp:
            t = SeedTable.from_json(d)
            _TABLES[fp] = t
            return t
    if not build:
        raise LookupError(f"no seed table for {robot.name}")
    t = build_seed_table(robot)
    out = table_paths(robot)[1]
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_suffix(".tmp")
        tmp.write_text(json.dumps(t.to_json(), separators=(",", ":")))
        tmp.replace(out)
    except OSError:
        pass  # a read-only home: keep the table in memory only
    _TABLES[fp] = t
    return t


# (bytes, strides) of a vector -> its nearest_index: a plain dict (its get and set are atomic:
# threads share it), emptied when it grows past 8192
_NEAREST: dict[tuple, int] = {}


def nearest_index(v: "np.ndarray | tuple[float, float, float]") -> int:
    """Index of the discrete direction closest to a unit vector. Remembered on the vector's
    bytes and strides (the same numpy call on the same input: the same answer)."""
    a = np.asarray(v, float)
    key = (a.tobytes(), a.strides)
    hit = _NEAREST.get(key)
    if hit is None:
        if len(_NEAREST) > 8192:
            _NEAREST.clear()
        hit = _NEAREST[key] = int(np.argmax(VECTORS @ a))
    return hit


def main(argv: list[str] | None = None) -> int:
    """``python -m laban.backends.seeds [ROBOT...]``: (re)build seed tables."""
    import argparse
    import sys

    from laban.backends.robots import get_robot, list_robots
    from laban.lang.errors import LabanError

    ap = argparse.ArgumentParser(
        prog="python -m laban.backends.seeds",
        description="Build the IK seed table of each robot (the best joint solutions per discrete direction, "
                    "and each direction's geometric floor) and write it as seeds.json beside the robot's "
                    "description. With no ROBOT: every bundled robot (their tables ship with the package).")
    ap.add_argument("robots", nargs="*", metavar="ROBOT", help="a bundled robot name or a path to a robot.toml")
    args = ap.parse_args(argv)
    names = args.robots or list_robots()
    for name in names:
        try:
            robot = get_robot(name)
            t = build_seed_table(robot)
        except LabanError as e:
            print(str(e), file=sys.stderr)
            return 2
        out = robot.path.parent / "seeds.json"
        out.write_text(json.dumps(t.to_json(), separators=(",", ":")))
        thr = robot.reach_threshold_deg
        reach = ", ".join(f"{g} {int(np.sum(a.upper_floor <= thr))}/26" for g, a in sorted(t.arms.items()))
        head = f", head {int(np.sum(t.head.floor <= thr))}/26" if t.head else ""
        print(f"{robot.name}: {t.build_seconds:.1f} s -> {out} ({out.stat().st_size // 1024} KiB); "
              f"upper-arm reach {reach}{head}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
