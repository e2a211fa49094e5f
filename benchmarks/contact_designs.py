"""Ways to answer the path check's contact queries with less work, measured on the rows a
cold compile of the library really queries (issue 17).

    /work/venv/bin/python benchmarks/contact_designs.py [--robots pepper,nao] [--rows 2000]

A compile's exact contact query (``ContactModel.contacts``: MuJoCo's kinematics and
collision of one configuration, then its contacts read in Python) costs 8-15 us, and a
cold compile of Pepper's library makes ~31 000 of them. Four pre-test designs were built
and measured slower before (docs/backends.md); this script measures the three that were
left, on the configurations of the library's own checks:

1. ``batch``: MuJoCo's own batch API (``mujoco.batch.Batch.forward`` to the position
   stage, one C call for many rows) as the pre-test "does this row have any contact": its
   ``ncon`` is exact (the same collision pipeline), so only the rows with contacts would
   still need the query. Printed: microseconds per row for chunks of 8 and 40 rows and for
   all rows at once, and whether ``ncon > 0`` agrees with the exact query on every row.
2. ``margin``: a copy of the model whose geoms report contacts up to ``M`` metres apart
   (``geom_margin``), so that a free row also tells how far it is from a contact. Printed:
   its cost per row and how far its penetration depths are from the exact model's.
3. ``certified``: conservative advancement. A signed distance moves by at most
   sum_j R_j |dq_j|, R_j bounding the distance of any collision shape below joint j from
   its axis (from the MuJoCo model's body and geom offsets and bounding radii, independent
   of the configuration), so a row is free without its query when that bound, from a row
   already queried, stays below that row's slack (DEPTH_TOL beyond the baseline, less the
   deepest counted contact). The share of rows this would skip is counted by replaying
   every ``PathChecker.excess`` call of the library (its rows in its order, up to where it
   stopped) with the exact model's slack, and with the slack a free row would have in the
   margin model (``M``: an optimistic bound of what the margin model could skip).

A design pays only when its cost per row times the rows it still queries is below the
exact query's cost on every row.
"""

from __future__ import annotations

import argparse
import time
from typing import Any, Callable

import numpy as np

MARGINS = (0.02, 0.05)  # [m] margin models measured
CERT_EPS = 2e-4  # [m] taken off every slack (MuJoCo's depths against the geometric ones)


def _library_rows(robot: Any, cap: int) -> tuple[Any, list[np.ndarray], list[tuple]]:
    """(the path checker, up to ``cap`` configurations the library's cold compile queries
    exactly, every ``excess`` call as (rows in order, base, group, where it stopped))."""
    from laban.backends import compile as backend
    from laban.backends import paths
    from laban.backends.memo import clear_all
    from laban.compiler.pipeline import load_score
    from laban.stdlib_gestures import library

    queried: list[np.ndarray] = []
    calls: list[tuple] = []
    checkers: list[Any] = []
    exact, excess = paths.PathChecker._contacts, paths.PathChecker.excess

    def record_query(self, q):
        queried.append(np.array(q))
        return exact(self, q)

    def record_excess(self, Q, base, group=None, stop=np.inf, first=None, effort=True):
        out = excess(self, Q, base, group, stop, first, effort)
        order = list(range(len(Q))) if first is None else [first, *(k for k in range(len(Q)) if k != first)]
        if out.depth >= stop and out.row >= 0:
            order = order[:order.index(out.row) + 1]
        calls.append((np.array(Q)[order], dict(base), group))
        if not checkers:
            checkers.append(self)
        return out

    paths.PathChecker._contacts, paths.PathChecker.excess = record_query, record_excess
    try:
        for name in library().names():
            clear_all()
            backend.compile_score(load_score(name), robot)
    finally:
        paths.PathChecker._contacts, paths.PathChecker.excess = exact, excess
    step = max(1, len(queried) // cap)
    return checkers[0], queried[::step][:cap], calls


def _per_row_us(fn: Callable[[], Any], rows: int, repeat: int = 3) -> float:
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best / rows * 1e6


def _batch_figures(cm: Any, Q: np.ndarray, exact_any: np.ndarray) -> str:
    import mujoco
    from mujoco import batch as mjbatch

    b = mjbatch.Batch(cm.m, nsim=len(Q), nthread=1)
    qpos, ncon = b.bind("qpos"), b.bind("ncon")
    rows = np.tile(cm.m.qpos0, (len(Q), 1))  # the configurations in MuJoCo's qpos
    rows[:, cm.qpos_adr] = Q[:, cm.q_idx]
    pos = int(mujoco.mjtStage.mjSTAGE_POS.value)
    out = []
    for chunk in (8, 40, len(Q)):
        def run(chunk=chunk):
            for k in range(0, len(Q), chunk):
                ids = np.arange(k, min(k + chunk, len(Q)))
                qpos[ids] = rows[ids]
                b.forward(ids=ids, stage=pos)
        out.append(f"{_per_row_us(run, len(Q)):.1f}")
    agree = bool(np.array_equal(ncon[:len(Q)].ravel() > 0, exact_any))
    return f"batch us/row (chunks 8 / 40 / all): {' / '.join(out)}; ncon > 0 agrees with the exact query: {agree}"


def _margin_model(robot: Any, joint_names: list[str], margin: float) -> Any:
    """A contact model of its own MuJoCo model copy, whose geoms touch up to ``margin`` apart
    (the margin is a model parameter: the model's data is the same size)."""
    from laban.backends.contact import ContactModel

    mm = ContactModel(robot, joint_names)
    mm.m.geom_margin[:] = margin
    return mm


def _deepest(contacts) -> dict:
    out: dict = {}
    for pair, depth in contacts:
        out[pair] = max(out.get(pair, -np.inf), depth)
    return out


def _margin_figures(robot: Any, pc: Any, Q: np.ndarray, margin: float) -> str:
    cm = pc.contact
    mm = _margin_model(robot, pc.joint_names, margin)
    us = _per_row_us(lambda: [mm.contacts(q, min_depth=-1.0) for q in Q], len(Q))
    worst = 0.0
    for q in Q:
        wide = _deepest(mm.contacts(q, min_depth=-1.0))
        for pair, depth in _deepest(cm.contacts(q)).items():
            worst = max(worst, abs(wide.get(pair, -np.inf) - depth))
    return f"margin {margin * 100:.0f} cm: {us:.1f} us/row, depths within {worst * 1e3:.4f} mm of the exact model's"


def joint_reach(pc: Any) -> np.ndarray:
    """Per joint of the compiler's order: a bound on how fast [m/rad, or m/m for a slide]
    any collision shape below it moves as the joint turns, whatever the configuration (the
    distances from the joint's anchor to the shapes of its subtree, along the chain)."""
    m = pc.contact.m
    children: dict[int, list[int]] = {b: [] for b in range(m.nbody)}
    for b in range(1, m.nbody):
        children[int(m.body_parentid[b])].append(b)
    memo: dict[int, float] = {}

    def reach(b: int) -> float:  # max |p - origin of body b| over the shapes of its subtree
        if b not in memo:
            r = max((float(np.linalg.norm(m.geom_pos[g])) + float(m.geom_rbound[g])
                     for g in range(m.ngeom) if m.geom_bodyid[g] == b), default=0.0)
            for c in children[b]:
                r = max(r, float(np.linalg.norm(m.body_pos[c])) + reach(c))
            memo[b] = r
        return memo[b]

    index = {name: k for k, name in enumerate(pc.joint_names)}
    R = np.zeros(len(pc.joint_names))
    for j in range(m.njnt):
        k = index.get(m.joint(j).name)
        if k is not None:
            slide = int(m.jnt_type[j]) == 2
            R[k] = 1.0 if slide else reach(int(m.jnt_bodyid[j])) + float(np.linalg.norm(m.jnt_pos[j]))
    return R


def certified_share(pc: Any, calls: list[tuple], free_slack: float) -> tuple[int, int]:
    """(rows that a queried row's slack certifies free, rows looked at) over ``calls``;
    ``free_slack``: the extra slack [m] a row without contact has (0: the exact model)."""
    from laban.backends.contact import DEPTH_TOL

    R = joint_reach(pc)
    skipped = looked = 0
    for Q, base, group in calls:
        certs: list[tuple[np.ndarray, float]] = []
        for q in Q:
            looked += 1
            if any(float(np.abs(q - qc) @ R) < s - CERT_EPS for qc, s in certs[-3:]):
                skipped += 1
                continue
            contacts = pc.contacts(q)
            slack = DEPTH_TOL + (free_slack if not contacts else 0.0)
            for pair, depth in contacts:
                if pc.contact.moves_with(pair, group):
                    slack = min(slack, DEPTH_TOL + base.get(pair, 0.0) - depth)
            if slack > CERT_EPS:
                certs.append((q, slack))
    return skipped, looked


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", default="pepper,nao")
    ap.add_argument("--rows", type=int, default=2000, help="configurations timed per design")
    args = ap.parse_args()
    from laban.backends.robots import get_robot

    for name in args.robots.split(","):
        robot = get_robot(name)
        pc, rows, calls = _library_rows(robot, args.rows)
        Q = np.array(rows)
        cm = pc.contact
        exact_any = np.array([bool(cm.contacts(q)) for q in Q])
        us = _per_row_us(lambda: [cm.contacts(q) for q in Q], len(Q))
        print(f"{name}: {len(Q)} of the library's exactly queried rows; exact query {us:.1f} us/row "
              f"({exact_any.mean() * 100:.0f} % of them with a contact)")
        print("  " + _batch_figures(cm, Q, exact_any))
        for margin in MARGINS:
            print("  " + _margin_figures(robot, pc, Q, margin))
        for slack, what in ((0.0, "exact model"), (MARGINS[-1], f"margin model, {MARGINS[-1] * 100:.0f} cm")):
            skipped, looked = certified_share(pc, calls, slack)
            print(f"  certified free ({what}): {skipped} of {looked} rows the checks look at "
                  f"({skipped / max(looked, 1) * 100:.1f} %)")


if __name__ == "__main__":
    main()
