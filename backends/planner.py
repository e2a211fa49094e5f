"""A joint-space path search for an arm move no staging frees (the last resort of paths.py).

paths.py stages a colliding arm move by rules (the upper arm leads, through the side, ...)
and by a via-point search; both try one or two intermediate poses near the humanoid
arm's usual ones. On a body unlike a humanoid's (PR2's wide mobile base beside its
hanging hands) none may be free although a free way exists. This module searches one: a bidirectional RRT-connect in
the moving group's joints, between the move's two key poses (both free: ROB-W005 is the
key pose's), with the collision and effort model the verifier uses (the
:class:`~laban.backends.paths.PathChecker`, against the rest of the body where the other
groups are during the move), then shortcut-smoothed.

The path's waypoints become consecutive minimum-jerk stages (zero velocity at each)
filling the move's time span; the retimer then stretches them to the velocity,
acceleration and torque limits like any staged move, and every waypoint lies inside the
joint limits, so the straight segments do. Minimum jerk between two waypoints follows
the straight segment the search checked, so the path the verifier sees is the one
searched (the caller checks it again on the retimed timeline).

The search is seeded from the move (its joints and end poses) and bounded by counts
(configurations checked, nodes), never by time: a compile repeats bit for bit.
"""

from __future__ import annotations

import functools
import math
import threading
import zlib

import numpy as np

from laban.backends.motion import Move, positions

__all__ = ["plan_path", "forget", "PLANNED", "PathSpace", "connected"]

PLANNED = "planned path"  # the staging name (ROB-W006's strategy)
STEP_RAD = 0.4  # [rad] (Euclidean, the group's joints) a tree grows at most this far per step
CHECK_RAD = 0.025  # [rad] largest joint change between the configurations checked along a segment
MAX_ITERS = 600  # RRT-connect rounds (one random sample each; the library's free ones took at most 285)
MAX_CHECKS = 400_000  # configurations checked at most (x the rows of the rest of the body; ~4 us each)
SHORTCUTS = 60  # random shortcut attempts on the found path
ENV_ROWS = 6  # times of the move's span where the rest of the body is taken (deduplicated)
SEED_SALT = 104_729
MEMO_SIZE = 256  # searches remembered per checker (a compile stages a move again on each sweep)

_MISS = object()
_LOCK = threading.Lock()


def forget(pc) -> None:
    """Drop the searches remembered for the checker ``pc``."""
    with _LOCK:
        pc.__dict__.pop("_plans", None)


class PathSpace:
    """The free space of one group's move: configurations of the group's joints (``m.idx``)
    checked with the rest of the body where it is at ENV_ROWS times of the move's span
    (all of them must be free: conservative while other groups move), counting only
    contacts and efforts beyond ``mbase`` (the baseline of the move's end poses)."""

    def __init__(self, m: Move, others: list[Move], pc, q_start: np.ndarray, mbase: dict, n: int):
        self.m, self.pc, self.mbase = m, pc, mbase
        times = m.w0 + (m.w1 - m.w0) * (np.arange(1, n + 1) / (n + 1))
        pick = np.unique(np.linspace(0, n - 1, min(n, ENV_ROWS)).round().astype(int))
        env = positions(others, q_start, times[pick])
        keep = [k for k in range(len(env)) if not any(np.array_equal(env[k], env[j]) for j in range(k))]
        self.env = env[keep]
        lo, hi = pc.lower[m.idx].astype(float), pc.upper[m.idx].astype(float)
        span = np.abs(m.q1 - m.q0) + math.pi
        self.lo = np.where(np.isfinite(lo), lo, np.minimum(m.q0, m.q1) - span)
        self.hi = np.where(np.isfinite(hi), hi, np.maximum(m.q0, m.q1) + span)
        self.checks = 0

    @classmethod
    def between(cls, m: Move, env: np.ndarray, pc, mbase: dict) -> "PathSpace":
        """The free space of ``m``'s group with the rest of the body at the rows ``env``
        (full configurations, compiler order) instead of where a timeline has it."""
        sp = cls.__new__(cls)
        sp.m, sp.pc, sp.mbase, sp.env, sp.checks = m, pc, mbase, np.asarray(env, float), 0
        lo, hi = pc.lower[m.idx].astype(float), pc.upper[m.idx].astype(float)
        span = np.abs(m.q1 - m.q0) + math.pi
        sp.lo = np.where(np.isfinite(lo), lo, np.minimum(m.q0, m.q1) - span)
        sp.hi = np.where(np.isfinite(hi), hi, np.maximum(m.q0, m.q1) + span)
        return sp

    @property
    def spent(self) -> bool:
        return self.checks >= MAX_CHECKS

    def free(self, qs: np.ndarray) -> bool:
        """Whether every configuration of ``qs`` (rows of the group's joints) is free.

        The rows are looked at last first, then coarse to fine (:func:`_probe_order`): a
        segment that runs into the body is found so after a few of them (the far end of a
        tree's step is where it is new). Free or not does not depend on the order (the
        check stops at its first row with an excess), nor does the budget (``checks``
        counts the rows built)."""
        r = len(self.env)
        qs = qs[_probe_order(len(qs))]
        Q = np.repeat(self.env[None, :, :], len(qs), axis=0).reshape(len(qs) * r, -1)
        Q[:, self.m.idx] = np.repeat(qs, r, axis=0)
        self.checks += len(Q)
        return self.pc.excess(Q, self.mbase, self.m.group, stop=1e-12).depth <= 0

    def segment_free(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Whether the straight segment a -> b (``a`` excluded) is free, every CHECK_RAD."""
        k = max(1, math.ceil(float(np.max(np.abs(b - a))) / CHECK_RAD))
        f = (np.arange(1, k + 1) / k)[:, None]
        return self.free(a + f * (b - a))


@functools.lru_cache(maxsize=512)
def _probe_order(k: int) -> np.ndarray:
    """0 .. k-1: the last, then the others whose index + 1 has the most trailing zero
    bits first (coarse to fine)."""
    rest = sorted(range(k - 1), key=lambda i: (-((i + 1) & -(i + 1)), i))
    return np.array([k - 1, *rest] if k else [], dtype=int)


def _seed(m: Move) -> int:
    data = np.asarray(m.idx, np.int64).tobytes() + np.asarray(m.q0, float).tobytes() + \
        np.asarray(m.q1, float).tobytes()
    return zlib.crc32(data) ^ SEED_SALT


class _Tree:
    """One RRT tree: nodes (rows) and each node's parent (-1: the root)."""

    def __init__(self, root: np.ndarray):
        self.nodes = [root.copy()]
        self.parent = [-1]
        self._arr = root[None, :].copy()

    def nearest(self, q: np.ndarray) -> int:
        return int(np.argmin(np.sum((self._arr - q) ** 2, axis=1)))

    def add(self, q: np.ndarray, parent: int) -> int:
        self.nodes.append(q.copy())
        self.parent.append(parent)
        self._arr = np.vstack([self._arr, q[None, :]])
        return len(self.nodes) - 1

    def branch(self, k: int) -> list[np.ndarray]:
        """The nodes from the root to node ``k``."""
        out = []
        while k >= 0:
            out.append(self.nodes[k])
            k = self.parent[k]
        return out[::-1]


def _extend(sp: PathSpace, tree: _Tree, q: np.ndarray) -> tuple[str, int]:
    """One step of ``tree`` toward ``q``: ("reached" | "advanced" | "trapped", the node)."""
    k = tree.nearest(q)
    a = tree.nodes[k]
    d = float(np.linalg.norm(q - a))
    if d < 1e-9:
        return "reached", k
    b = q if d <= STEP_RAD else a + (q - a) * (STEP_RAD / d)
    if not sp.segment_free(a, b):
        return "trapped", k
    return ("reached" if d <= STEP_RAD else "advanced"), tree.add(b, k)


def _connect(sp: PathSpace, tree: _Tree, q: np.ndarray) -> tuple[str, int]:
    """Steps of ``tree`` toward ``q`` until it reaches it or is trapped."""
    while True:
        status, k = _extend(sp, tree, q)
        if status != "advanced" or sp.spent:
            return status, k


def rrt_connect(sp: PathSpace, rng: np.random.Generator, iters: int = MAX_ITERS) -> list[np.ndarray] | None:
    """Waypoints from ``m.q0`` to ``m.q1`` through free space, or None within ``iters`` rounds."""
    m = sp.m
    start, goal = _Tree(m.q0), _Tree(m.q1)
    a, b = start, goal
    for _ in range(iters):
        if sp.spent:
            return None
        q = rng.uniform(sp.lo, sp.hi)
        status, k = _extend(sp, a, q)
        if status != "trapped":
            status2, k2 = _connect(sp, b, a.nodes[k])
            if status2 == "reached":
                ka, kb = (k, k2) if a is start else (k2, k)
                return start.branch(ka) + goal.branch(kb)[::-1][1:]
        a, b = b, a
    return None


def shortcut(sp: PathSpace, path: list[np.ndarray], rng: np.random.Generator) -> list[np.ndarray]:
    """``path`` with the waypoints that a free straight segment can skip removed: random
    pairs first (SHORTCUTS tries), then greedily from the start the farthest free one."""
    path = list(path)
    for _ in range(SHORTCUTS):
        if len(path) < 3 or sp.spent:
            break
        i, j = sorted(rng.choice(len(path), size=2, replace=False).tolist())
        if j - i >= 2 and sp.segment_free(path[i], path[j]):
            path = path[: i + 1] + path[j:]
    out, i = [path[0]], 0
    while i < len(path) - 1:
        j = len(path) - 1
        while j > i + 1 and not sp.segment_free(path[i], path[j]):
            j -= 1
        out.append(path[j])
        i = j
    return out


def path_stages(m: Move, path: list[np.ndarray], warp) -> list[Move]:
    """``m`` along the waypoints ``path``: one minimum-jerk stage per segment, filling
    ``m``'s span, each segment's share of it growing as the square root of its largest
    joint change (a short stop-and-go segment needs relatively more time)."""
    d = np.array([math.sqrt(float(np.max(np.abs(b - a)))) for a, b in zip(path, path[1:])])
    cuts = m.t0 + (m.t1 - m.t0) * np.concatenate([[0.0], np.cumsum(d) / float(np.sum(d))])
    cuts[-1] = m.t1
    out = []
    for k, (a, b) in enumerate(zip(path, path[1:])):
        x = Move(m.group, m.idx, float(cuts[k]), float(cuts[k + 1]), a.copy(), b.copy(), m.cause, staged=PLANNED)
        x.w0, x.w1 = warp(x.t0), warp(x.t1)
        out.append(x)
    return out


def plan_path(m: Move, others: list[Move], pc, q_start: np.ndarray, warp, mbase: dict,
              n: int) -> list[Move] | None:
    """The stages of a free joint-space path for the arm move ``m`` (``others``: the rest
    of the timeline, at its current times; ``n``: the rows the caller checks the move on),
    or None when the key poses themselves are not free against the rest of the body
    during the move or no path is found within the budget (MAX_ITERS, MAX_CHECKS)."""
    if float(np.max(np.abs(m.q1 - m.q0), initial=0.0)) < 1e-9:
        return None
    sp = PathSpace(m, others, pc, q_start, mbase, n)
    hit = _remembered(sp)
    return None if hit is None else path_stages(m, hit, warp)


def _remembered(sp: PathSpace) -> list[np.ndarray] | None:
    """:func:`_search` of ``sp``, remembered by what decides it (the same inputs, the same
    answer: the search is seeded from the move)."""
    m = sp.m
    key = (m.group, sp.env.tobytes(), sp.lo.tobytes(), sp.hi.tobytes(),
           np.asarray(m.q0, float).tobytes(), np.asarray(m.q1, float).tobytes(),
           tuple(sorted((repr(k), v) for k, v in sp.mbase.items())))
    with _LOCK:
        memo = sp.pc.__dict__.setdefault("_plans", {})  # lives and dies with the checker (its robot's shapes)
        hit = memo.get(key, _MISS)
    if hit is _MISS:
        hit = _search(sp)
        with _LOCK:
            if len(memo) >= MEMO_SIZE:
                memo.pop(next(iter(memo)))
            memo[key] = hit
    return hit


def _search(sp: PathSpace) -> list[np.ndarray] | None:
    """The waypoints of a free path (at least one between the ends), or None."""
    m = sp.m
    if not sp.free(np.array([m.q0, m.q1])):
        return None
    rng = np.random.default_rng(_seed(m))
    path = rrt_connect(sp, rng)
    if path is None:
        return None
    path = shortcut(sp, path, rng)
    if len(path) < 3:  # the straight move is free against these rows: staging had other reasons
        return None
    return [np.clip(p, sp.lo, sp.hi) for p in path]


def connected(sp: PathSpace, iters: int) -> bool:
    """Whether a free way joins ``sp``'s move's two ends (both free, then the straight
    segment or an RRT-connect of ``iters`` rounds, seeded from the move): the question
    a key pose re-chosen for the path search asks (rekey.py), bounded by counts."""
    m = sp.m
    if not sp.free(np.array([m.q0, m.q1])):
        return False
    if sp.segment_free(m.q0, m.q1):
        return True
    return rrt_connect(sp, np.random.default_rng(_seed(m)), iters) is not None
