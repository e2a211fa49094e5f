"""Find a robot's arms, head and torso in its kinematic tree (for ``laban robots init``).

Nothing here knows a robot: the guesses come from the tree's shape, its geometry at
q = 0 and the body-part words that URDF authors use in link and joint names.

1. The tree is cut into *chains*: runs of actuated joints between branching links (a link
   with two or more children that lead to actuated joints). A chain whose end carries only
   a small subtree (fingers, a gripper) is *terminal*.
2. Terminal chains are scored as arm, leg, head, wheel or finger from their words
   (``shoulder``, ``elbow``, ``leg``, ``knee``, ``head``, ``pan``, ``wheel``, ...), their
   length compared with the robot's size, and their number of joints.
3. Which way is up: from the legs' ends to the arms' roots to the head, snapped to an
   axis of the root frame (a y-up model such as a motion-capture human); z when nothing
   tells (REP 103). Forward is the root's x axis made orthogonal to up; left = up x forward.
   Left and right arms come from their words, else from the side they hang on; when the
   words contradict the geometry, forward is the root's -x.
4. Each arm's segments from its joint positions: the upper arm is the longest gap between
   consecutive joints (extended across roll joints along it), the forearm the longest gap
   after it (or the hand's tip); the arm group is every joint that moves those.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np

from laban.backends.robots.urdf_tree import Joint, UrdfTree

__all__ = ["Chain", "ArmGuess", "HeadGuess", "Anatomy", "analyse", "axis_name"]

_WORDS = {
    "arm": ("arm", "shoulder", "elbow", "wrist", "forearm", "upperarm", "lowerarm", "clavicle", "scapula"),
    "leg": ("leg", "hip", "knee", "ankle", "foot", "thigh", "shin", "tibia", "femur", "toe", "upperleg", "lowerleg"),
    "head": ("head", "neck", "cervical", "gaze", "face", "eye", "camera"),
    "wheel": ("wheel", "caster", "castor", "suspension", "track"),
    "finger": ("finger", "thumb", "index", "middle_f", "ring", "little", "pinky", "gripper", "knuckle", "palm",
               "hand_", "claw", "jaw"),
}
_LIMB = r"(arm|leg|hand|foot)"
# a side letter glued to a limb word counts too: ARMAR's `arml_sho1_joint`, `legr_knee_joint`
_LEFT = re.compile(r"(?i:(^|[_\-./ ])(l|lft)([_\-./ ]|$)|left"
                   rf"|(^|[_\-./ ]){_LIMB}l([_\-./ \d]|$)|(^|[_\-./ ])l{_LIMB}([_\-./ \d]|$))|^L(?=[A-Z])")
_RIGHT = re.compile(r"(?i:(^|[_\-./ ])(r|rgt)([_\-./ ]|$)|right"
                    rf"|(^|[_\-./ ]){_LIMB}r([_\-./ \d]|$)|(^|[_\-./ ])r{_LIMB}([_\-./ \d]|$))|^R(?=[A-Z])")


def _tokens(names: list[str]) -> str:
    return " ".join(n.lower() for n in names)


def _side_word(names: list[str]) -> str | None:
    """'left' / 'right' from the names (majority), None when they do not say."""
    lft = sum(1 for n in names if _LEFT.search(n) and not _RIGHT.search(n))
    rgt = sum(1 for n in names if _RIGHT.search(n) and not _LEFT.search(n))
    if lft > rgt:
        return "left"
    if rgt > lft:
        return "right"
    return None


@dataclass
class Chain:
    """Actuated joints between two branch links (``start`` above the first joint, ``end``
    below the last), with the links on the way."""

    start: str
    joints: list[Joint]
    links: list[str]
    end: str
    terminal: bool = True
    kind: str = "other"
    extent: float = 0.0

    @property
    def names(self) -> list[str]:
        return [j.name for j in self.joints] + self.links


@dataclass
class ArmGuess:
    side: str
    chain: Chain
    upper: tuple[str, str]  # (from, to) frames
    forearm: tuple[str, str] | None
    group: list[str]
    output: list[str]
    side_from: str = "geometry"  # "names", "geometry" or "midline" (a lone arm on the body's midline)


@dataclass
class HeadGuess:
    chain: Chain
    frame: str
    joints: list[str]
    yaw: bool
    pitch: bool


@dataclass
class Anatomy:
    tree: UrdfTree
    chains: list[Chain]
    arms: dict[str, ArmGuess]
    head: HeadGuess | None
    torso_frame: str
    up_world: np.ndarray
    forward_world: np.ndarray
    axes_torso: tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]
    root_up: tuple[float, float, float]
    up_from: str
    midline: bool = False  # one arm, on the body's midline: rule one_arm_midline (not mirrored)
    hand: str | None = None  # the chains that were taken for a hand's fingers (a model that is a hand)
    torso_yaw: str | None = None
    torso_yaw_sign: float = 1.0
    trunk_joints: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    checks: list[str] = field(default_factory=list)


def _actuated_below(tree: UrdfTree) -> dict[str, int]:
    out: dict[str, int] = {}

    def count(ln: str) -> int:
        n = 0
        for j in tree.children.get(ln, ()):
            n += (1 if j.actuated else 0) + count(j.child)
        out[ln] = n
        return n

    count(tree.root)
    return out


def _chains(tree: UrdfTree, pos: dict[str, np.ndarray]) -> list[Chain]:
    below = _actuated_below(tree)
    out: list[Chain] = []

    def leads(j: Joint) -> bool:
        return j.actuated or below[j.child] > 0

    def walk(link: str, start: str, joints: list[Joint], links: list[str]) -> None:
        kids = [j for j in tree.children.get(link, ()) if leads(j)]
        if len(kids) == 1:
            j = kids[0]
            walk(j.child, start, joints + ([j] if j.actuated else []), links + [j.child])
            return
        if joints:
            out.append(Chain(start, joints, links, link, terminal=not kids))
        for j in kids:
            walk(j.child, link, [j] if j.actuated else [], [j.child])

    walk(tree.root, tree.root, [], [])
    size = _size(pos)
    for c in out:
        pts = [pos[c.joints[0].child]] + [pos[j.child] for j in c.joints[1:]]
        tip = _tip(tree, pos, c.end)
        c.extent = float(sum(np.linalg.norm(b - a) for a, b in zip(pts, pts[1:])) + np.linalg.norm(tip - pts[-1]))
        if not c.terminal:
            # a chain ending in a hand (fingers, gripper) is terminal too
            sub = [pos[ln] for ln in tree.subtree_links(c.end)]
            reach = max(float(np.linalg.norm(p - pos[c.end])) for p in sub)
            # (on a small robot, a bench with two arms, a hand is more than 0.15 of its size:
            # OrcaBot's 14 cm hands on a 0.78 m body; its links' names say fingers), and a
            # gripper is a hand however long its fingers (Stretch's reach 0.23 m past its wrist)
            c.terminal = (reach < 0.3 * max(c.extent, 1e-6) and (reach < 0.15 * size or _fingers_below(tree, c.end))
                          or _hand_below(tree, c.end))
    return out


def _fingers_below(tree: UrdfTree, link: str) -> bool:
    """Whether ``link``'s subtree is named as a hand's (finger words on its links)."""
    names = " ".join(ln.lower() for ln in tree.subtree_links(link) if ln != link)
    return any(w in names for w in _WORDS["finger"] if w not in ("gripper", "hand_"))


def _hand_below(tree: UrdfTree, link: str) -> bool:
    """Every actuated joint below ``link`` is a finger's by its words (or cannot move): a
    gripper, however long its fingers (Stretch's reach 0.23 m past its wrist)."""
    js = [j for ln in tree.subtree_links(link) for j in tree.children.get(ln, ()) if j.actuated]
    words = _WORDS["finger"]
    return bool(js) and all(j.upper <= j.lower or any(w in _tokens([j.name, j.child]) for w in words)
                            for j in js)


def _size(pos: dict[str, np.ndarray]) -> float:
    P = np.array(list(pos.values()))
    return float(np.linalg.norm(P.max(0) - P.min(0))) or 1.0


def _tip(tree: UrdfTree, pos: dict[str, np.ndarray], link: str) -> np.ndarray:
    """The farthest link origin of ``link``'s subtree (a hand's end, a tool frame)."""
    sub = tree.subtree_links(link)
    base = pos[link]
    far = max(sub, key=lambda ln: float(np.linalg.norm(pos[ln] - base)))
    return pos[far]


def _classify(c: Chain, size: float) -> str:
    text = _tokens(c.names)
    score = {k: sum(text.count(w) for w in ws) for k, ws in _WORDS.items()}
    nrev = sum(1 for j in c.joints if j.type in ("revolute", "continuous"))
    if not c.terminal or nrev == 0:
        return "trunk" if not c.terminal else "other"
    if score["wheel"] and score["wheel"] >= max(score["arm"], score["head"]):
        return "wheel"
    if all(j.type == "continuous" for j in c.joints) and len(c.joints) <= 2 and not score["head"]:
        return "wheel"  # (by its joints only: a wordless head written continuous is found in _pick_head)
    if c.extent < 0.06 * size:
        if score["head"] > 0 and nrev <= 4:
            return "head"
        # no words: a head if it is above the arms at the torso, else a finger (_pick_head)
        return "head?" if nrev <= 3 and not score["finger"] else "finger"
    if score["finger"] > max(score["arm"], score["leg"], score["head"]) and c.extent < 0.2 * size:
        return "finger"
    if score["leg"] > score["arm"]:
        return "leg"
    if score["arm"] > 0 and nrev >= 2 and c.extent >= 0.12 * size:
        return "arm"
    if score["head"] > 0 and nrev <= 4:
        return "head"
    if nrev >= 3 and c.extent >= 0.2 * size:
        return "limb"  # an arm or a leg: decided by height once up is known
    if nrev <= 3 and c.extent < 0.2 * size:
        return "head?"
    return "other"


def _snap(v: np.ndarray) -> np.ndarray | None:
    n = float(np.linalg.norm(v))
    if n < 1e-6:
        return None
    v = v / n
    k = int(np.argmax(np.abs(v)))
    if abs(v[k]) < math.cos(math.radians(35)):
        return None
    out = np.zeros(3)
    out[k] = math.copysign(1.0, v[k])
    return out


def analyse(tree: UrdfTree) -> Anatomy:
    """Guess the robot's anatomy (see the module docstring)."""
    P = tree.poses()
    pos = {k: T[:3, 3] for k, T in P.items() if k in tree.links}
    size = _size(pos)
    chains = _chains(tree, pos)
    for c in chains:
        c.kind = _classify(c, size)
    notes: list[str] = []
    checks: list[str] = []
    up, up_from = _fixed_base_up(tree, P, chains) or _guess_up(tree, pos, chains)
    _limbs_by_height(tree, pos, chains, up, notes)
    hand = _fingers_of_a_hand(chains, notes)
    heads = _pick_head(tree, pos, chains, up, notes)
    fwd, left, sides = _forward_left(tree, pos, chains, up, notes, heads)
    chosen = _choose_arms(tree, P, sides, up, notes)
    head = _head(tree, P, heads[0], up, left) if heads else None
    # -- torso frame: where the arms (and the head) hang ----------------------------------
    roots = [a.chain.start for a in chosen.values()] + ([head.chain.start] if head else [])
    torso = _common_ancestor(tree, roots) if roots else tree.root
    R = P[torso][:3, :3]
    axes = tuple(tuple(float(round(x, 9)) for x in _clean(R.T @ a)) for a in (fwd, left, up))
    trunk = [j for j in tree.chain(torso) if j.actuated]
    yaw, sign = _torso_yaw(P, trunk, up)
    if not chosen:
        checks.append("no arm found: laban needs at least one arm chain (shoulder, elbow words or a long "
                      "chain of three or more joints)")
    midline = len(chosen) == 1 and _on_midline(tree, P, next(iter(chosen.values())), head, torso, up, left)
    if midline:
        chosen = _midline_arm(chosen, notes)
    return Anatomy(tree, chains, chosen, head, torso, up, fwd, axes,  # type: ignore[arg-type]
                   tuple(float(x) for x in up), up_from, midline, hand, yaw, sign, [j.name for j in trunk], notes,
                   checks)


MIDLINE_SHARE = 0.1
"""A lone arm whose base joint is within this share of the arm's length from the body's
sagittal plane stands on the midline."""
MIDLINE_RANGE = math.pi
"""... and whose base joint turns at least this far [rad] (half a turn: it faces either side)."""


def _on_midline(tree: UrdfTree, P: dict, arm: ArmGuess, head: HeadGuess | None, torso: str, up: np.ndarray,
                left: np.ndarray) -> bool:
    """Whether a lone arm stands on the body's midline, so that it reaches to either side
    alike (a fixed-base arm turning on its base): its first joint turns about the vertical,
    at least half a turn, in the sagittal plane (through the head's root on a robot with a
    head; on a headless fixed base the base joint is the body's centre). An arm mounted at
    one side, or whose base joint turns to one side only (TIAGo's), is not."""
    j0 = next((j for j in arm.chain.joints if j.type in ("revolute", "continuous")), None)
    if j0 is None:
        return False
    ax = P[j0.child][:3, :3] @ np.asarray(j0.axis)
    if abs(float(ax @ up)) < 0.9 or (j0.type == "revolute" and j0.upper - j0.lower < MIDLINE_RANGE):
        return False
    if head is None and not any(j.actuated for j in tree.chain(arm.chain.start)):
        return True
    centre = P[head.chain.joints[0].child][:3, 3] if head else P[torso][:3, 3]
    first = P[j0.child][:3, 3]
    return abs(float((first - centre) @ left)) < MIDLINE_SHARE * max(arm.chain.extent, 1e-6)


def _midline_arm(chosen: dict[str, ArmGuess], notes: list[str]) -> dict[str, ArmGuess]:
    """A lone arm on the midline has no side: it performs the right arm's columns (a
    convention; the left arm's symbols come to it as written, rule one_arm_midline)."""
    (side, arm), = chosen.items()
    j0 = next(j for j in arm.chain.joints if j.type in ("revolute", "continuous"))  # not a lift (Stretch 4's)
    notes.append(f"one arm on the body's midline (its base joint {j0.name} turns it about the "
                 "vertical, to either side): it performs the right arm's columns, and the left arm's when free, "
                 "as written (rule one_arm_midline)" + (f"; its pose at q = 0 leans {side}" if side != "right" else ""))
    arm.side, arm.side_from = "right", "midline"
    return {"right": arm}


def _fixed_base_up(tree: UrdfTree, P: dict, chains: list[Chain]) -> tuple[np.ndarray, str] | None:
    """Up for a lone arm on a fixed base (no legs, no head, nothing actuated between the root
    and the arm): the root's z (REP 103). The arm's roots say nothing there (they are where
    the base puts them: so100's sit at its -y edge), and its base joint's axis is only
    evidence when it is z (a pan joint; a shoulder roll at the root, TALOS's lone arm, is
    not). None for other robots."""
    limbs = [c for c in chains if c.kind in ("arm", "limb")]
    if len(limbs) != 1 or any(c.kind in ("leg", "head") for c in chains):
        return None
    c = limbs[0]
    if any(j.actuated for j in tree.chain(c.start)):
        return None
    j0 = next((j for j in c.joints if j.type in ("revolute", "continuous")), None)
    if j0 is None:
        return None
    ax = P[j0.child][:3, :3] @ np.asarray(j0.axis)
    if abs(float(ax[2])) > 0.9:
        return np.array([0.0, 0.0, 1.0]), f"z: a lone arm on a fixed base, its base joint {j0.name} turns about z"
    stands = _stands_along(P, tree.root, c, j0, ax)
    if stands is not None:
        return stands, (f"{axis_name(stands)}: a lone arm on a fixed base, its base joint {j0.name} turns about "
                        "that root axis and the arm rises along it (CHECK: the root frame is not z-up)")
    return np.array([0.0, 0.0, 1.0]), (f"z (REP 103): a lone arm on a fixed base; its first joint {j0.name} does not "
                                       "turn about z (CHECK: a model that is not z-up needs root_up)")


def _stands_along(P: dict, root: str, c: Chain, j0: Joint, ax: np.ndarray) -> np.ndarray | None:
    """The base joint's axis (snapped to a root axis, signed towards the arm) when the arm
    rises along it from the root (the base joint above the root, else the next joint above
    the base joint): an arm on a turntable whose root frame is not z-up (a y-up export).
    None otherwise (a shoulder roll at the root: TALOS's lone arm)."""
    a = _snap(ax)
    first = P[j0.child][:3, 3]
    steps = [first - P[root][:3, 3]] + [P[j.child][:3, 3] - first for j in c.joints[c.joints.index(j0) + 1:]]
    for d in steps:
        n = float(np.linalg.norm(d))
        if n > 0.01:
            if a is None or abs(float(d @ a)) < 0.9 * n:
                return None
            return a * math.copysign(1.0, float(d @ a))
    return None


def _base(pos: dict, c: Chain) -> np.ndarray:
    return pos[c.joints[0].child]


def _guess_up(tree: UrdfTree, pos: dict, chains: list[Chain]) -> tuple[np.ndarray, str]:
    """Up from the legs' ends to the arms' roots to the head, snapped to a root axis."""
    arms = [c for c in chains if c.kind == "arm"]
    legs = [c for c in chains if c.kind == "leg"]
    heads = [c for c in chains if c.kind == "head"]
    root = pos[tree.root]
    v = np.zeros(3)
    if arms:
        v += np.mean([_base(pos, c) for c in arms], 0) - root
    if legs:
        v += root - np.mean([_tip(tree, pos, c.end) for c in legs], 0)
    if heads and arms:
        v += np.mean([_base(pos, c) for c in heads], 0) - np.mean([_base(pos, c) for c in arms], 0)
    up = _snap(v) if (arms or legs) else None
    limbs = [c for c in chains if c.kind == "limb"]
    if up is None and not (arms or legs) and len(limbs) >= 3:
        # no words at all (``joint_1``...): a body with legs stands on them, and at q = 0 its
        # limbs hang (legs always, arms mostly; arms held out sideways cancel): up is against
        # (never the root's -z: no model is drawn upside down, but a hand's wordless fingers
        # point up from its palm at q = 0: the Allegro hand)
        hang = _snap(-sum((_tip(tree, pos, c.end) - _base(pos, c) for c in limbs), np.zeros(3)))
        if hang is not None and hang[2] > -0.5:
            return hang, f"the {len(limbs)} limbs (no body-part words) hang against it at q = 0"
    if up is None:
        return np.array([0.0, 0.0, 1.0]), "default (z, REP 103: nothing in the tree says otherwise)"
    return up, "the arms' roots, the legs' ends and the head"


def _limbs_by_height(tree: UrdfTree, pos: dict, chains: list[Chain], up: np.ndarray, notes: list[str]) -> None:
    """Limbs without words: arms attach above the middle of the body, legs below."""
    limbs = [c for c in chains if c.kind == "limb"]
    if not limbs:
        return
    h = {k: float(p @ up) for k, p in pos.items()}
    mid = 0.5 * (max(h.values()) + min(h.values()))
    lo, hi = min(h.values()), max(h.values())
    top = max(float(_base(pos, c) @ up) for c in limbs)
    for c in limbs:
        b, tip = float(_base(pos, c) @ up), float(_tip(tree, pos, c.end) @ up)
        # a leg hangs down to the floor from below the middle; or a long way from below other
        # limbs (a humanoid's hips are above the middle of its link origins: its legs are long;
        # arms hanging from a post to the floor start as high as each other); else an arm. A
        # lone limb is an arm (legs come in pairs; a lone arm on a stand hangs too).
        paired = len(limbs) + sum(1 for o in chains if o.kind == "leg") >= 2
        below = b < top - 0.1 * (hi - lo)
        leg = paired and tip < b and tip <= lo + 0.15 * (hi - lo) and (
            b < mid or below and b - tip > LEG_DROP * (hi - lo))
        c.kind = "leg" if leg else "arm"
        notes.append(f"chain {c.joints[0].name}..{c.joints[-1].name}: no body-part words, taken as "
                     f"{'an arm' if c.kind == 'arm' else 'a leg'} from its height")


LEG_DROP = 0.4
"""A wordless limb that reaches the floor from this share of the body's height above it is a
leg (an arm hanging at q = 0 ends near the hips)."""

HAND_FINGERS = 3
"""A link from which this many like arm-shaped chains branch is a palm: they are fingers
(a body carries at most two arms on one link; a hand carries three or more fingers)."""


def _fingers_of_a_hand(chains: list[Chain], notes: list[str]) -> str | None:
    """Arm-shaped chains that are the fingers of a hand (three or more of a like length from
    one link) become fingers; returns what was found, for the report."""
    by_start: dict[str, list[Chain]] = {}
    for c in chains:
        if c.kind == "arm":
            by_start.setdefault(c.start, []).append(c)
    found = None
    for start, cs in by_start.items():
        ext = [c.extent for c in cs]
        if len(cs) >= HAND_FINGERS and max(ext) <= 1.5 * min(ext):
            for c in cs:
                c.kind = "finger"
            found = f"{len(cs)} like chains branch from {start}: the fingers of a hand, not arms"
            notes.append(found)
    return found


def _pick_head(tree: UrdfTree, pos: dict, chains: list[Chain], up: np.ndarray, notes: list[str]) -> list[Chain]:
    """The head chain (at most one): the highest head-like chain above the arms."""
    arms = [c for c in chains if c.kind == "arm"]
    heads = [c for c in chains if c.kind == "head"]
    if not heads and arms:
        cand = _head_candidates(tree, pos, chains, arms, up)
        if cand:
            top = max(cand, key=lambda c: float(_base(pos, c) @ up))
            if float(_base(pos, top) @ up) > max(float(_base(pos, a) @ up) for a in arms):
                top.kind = "head"
                heads = [top]
                notes.append(f"chain {top.joints[0].name}..: no head words, taken as the head (short, above the arms)")
    if len(heads) > 1:  # e.g. a laser tilt mount: the head is the highest
        heads.sort(key=lambda c: -float(_base(pos, c) @ up))
        for c in heads[1:]:
            c.kind = "other"
            notes.append(f"chain {c.joints[0].name}: a second head-like chain, not used (lower than "
                         f"{heads[0].joints[0].name})")
        heads = heads[:1]
    return heads


HEAD_JOINTS = 4
"""A wordless head has at most this many joints (romeo's neck yaw, pitch, head pitch, roll)."""


def _head_candidates(tree: UrdfTree, pos: dict, chains: list[Chain], arms: list[Chain],
                     up: np.ndarray) -> list[Chain]:
    """Chains that could be a head without head words: short (``head?``), or of at most
    HEAD_JOINTS joints and shorter than the arms, ending above where they start, and not
    on an arm (a finger of a raised hand)."""
    on_arm = {ln for a in arms for ln in tree.subtree_links(a.joints[0].child)}
    shortest = min(a.extent for a in arms)

    def nrev(c: Chain) -> int:
        return sum(1 for j in c.joints if j.type in ("revolute", "continuous"))

    out = []
    for c in chains:
        if c.start in on_arm or not c.terminal or _fingers_named(c):
            continue
        by_type = c.kind == "wheel" and not any(w in _tokens(c.names) for w in _WORDS["wheel"])
        if c.kind == "head?" or (c.kind in ("other", "finger") or by_type) and (1 <= nrev(c) <= HEAD_JOINTS
                                                                 and c.extent < 0.75 * shortest
                                                                 and float((pos[c.end] - _base(pos, c)) @ up) >= 0):
            out.append(c)
    return out


def _fingers_named(c: Chain) -> bool:
    text = _tokens(c.names)
    return any(w in text for w in _WORDS["finger"])


def _forward_left(tree: UrdfTree, pos: dict, chains: list[Chain], up: np.ndarray,
                  notes: list[str], heads: list[Chain] = ()) -> tuple[np.ndarray, np.ndarray, list[tuple[Chain, str | None, float]]]:
    """(forward, left, per arm chain (chain, side word, offset along left)): forward is the
    root's x made level, flipped when the arms' names say left is the other way."""
    fwd = np.array([1.0, 0.0, 0.0]) - up * up[0]
    if np.linalg.norm(fwd) < 0.5:
        fwd = np.array([0.0, 1.0, 0.0]) - up * up[1]
    fwd = fwd / np.linalg.norm(fwd)
    left = np.cross(up, fwd)
    root = pos[tree.root]

    def centroid(c: Chain) -> np.ndarray:
        return np.mean([pos[j.child] for j in c.joints] + [_tip(tree, pos, c.end)], 0)

    lateral = _lateral(chains, centroid, up)
    turned = lateral is not None and abs(float(lateral @ fwd)) > 0.9
    if turned:
        # the pair of arms (or legs) lies apart along the root's forward guess: the body faces
        # the root's other level axis (ARMAR-4 faces -y, its arms lie apart along x)
        left = lateral
        fwd = np.cross(left, up)
        if _feet_point(tree, pos, chains, fwd) < 0:
            fwd, left = -fwd, -left
        notes.append(f"the {'arms' if sum(c.kind == 'arm' for c in chains) == 2 else 'legs'} lie apart along "
                     f"the root's {axis_name(left)} axis: forward is the root's {axis_name(fwd)} axis")
    sides: list[tuple[Chain, str | None, float]] = []
    for c in (c for c in chains if c.kind == "arm"):
        words = [n for n in c.names if not any(w in n.lower() for w in _WORDS["finger"])]  # not a gripper's
        sides.append((c, _side_word(words), float((centroid(c) - root) @ left)))
    # which side an arm's name says is judged where the arm attaches, not by where it reaches
    # at q = 0: Sawyer's one arm, `right_j0` on the pedestal's axis, reaches out over +y
    at = {id(c): float((pos[c.joints[0].child] - root) @ left) for c, _, _ in sides}
    agree = sum(1 for c, w, _ in sides if w and (at[id(c)] > 0) == (w == "left") and abs(at[id(c)]) > 1e-3)
    disagree = sum(1 for c, w, _ in sides if w and (at[id(c)] > 0) != (w == "left") and abs(at[id(c)]) > 1e-3)
    if disagree > agree:
        fwd, left = -fwd, -left
        sides = [(c, w, -g) for c, w, g in sides]
        notes.append(f"the arms' names put left on the root's {axis_name(left)} side: forward is the root's "
                     f"{axis_name(fwd)} axis")
    elif not turned and not any(w for _, w, _ in sides):
        face, what = _facing(tree, pos, chains, heads, fwd, up)
        if face is not None and float(face @ fwd) < 0.9:
            fwd, left = face, np.cross(up, face)
            sides = [(c, w, float((centroid(c) - root) @ left)) for c, w, _ in sides]
            notes.append(f"no side words on the arms; {what} point along the root's {axis_name(fwd)} axis: "
                         "forward is that axis")
    return fwd, left, sides


FACE_SHARE = 0.7
"""A head's sensor frames say where it faces when their level offset from the head's last
joint lies within acos(FACE_SHARE) of the forward guess (and is a centimetre or more)."""


def _facing(tree: UrdfTree, pos: dict, chains: list[Chain], heads: list[Chain], fwd: np.ndarray,
            up: np.ndarray) -> tuple[np.ndarray | None, str]:
    """Geometric evidence of which way the body faces, for a model whose arms have no side
    words: (a level root axis, what said it), None when nothing does. The feet point
    forward; else a head's frames (cameras, a screen) sit in its face, ahead of its joints."""
    legs = [c for c in chains if c.kind == "leg"]
    toes = sum((_tip(tree, pos, c.end) - pos[c.end] for c in legs), np.zeros(3))
    for v, what in ((toes, "the feet"), (_face(tree, pos, heads), "the head's frames (its face)")):
        v = v - up * float(v @ up)
        if float(np.linalg.norm(v)) > 0.01:
            d = _snap(v)
            if d is not None and float(np.linalg.norm(v @ d)) > FACE_SHARE * float(np.linalg.norm(v)):
                return d, what
    return None, ""


def _face(tree: UrdfTree, pos: dict, heads: list[Chain]) -> np.ndarray:
    """The mean offset of the head's frames below its last joint (its sensors' frames), 0
    without any."""
    for c in heads:
        offs = [pos[ln] - pos[c.end] for ln in tree.subtree_links(c.end) if ln != c.end]
        if offs:
            return np.mean(offs, 0)
    return np.zeros(3)


def axis_name(v: np.ndarray) -> str:
    """'x', '-y', ... for a root axis (the nearest one)."""
    k = int(np.argmax(np.abs(v)))
    return ("-" if v[k] < 0 else "") + "xyz"[k]


def _lateral(chains: list[Chain], centroid, up: np.ndarray) -> np.ndarray | None:
    """The level root axis along which the robot's two arms (else its two legs) lie apart,
    None when there is no such pair or it lies along no axis."""
    for kind in ("arm", "leg"):
        pair = [c for c in chains if c.kind == kind]
        if len(pair) != 2:
            continue
        d = centroid(pair[0]) - centroid(pair[1])
        d = d - up * float(d @ up)
        if float(np.linalg.norm(d)) < 0.1 * max(min(c.extent for c in pair), 1e-6):
            continue
        return _snap(d)
    return None


def _feet_point(tree: UrdfTree, pos: dict, chains: list[Chain], fwd: np.ndarray) -> float:
    """How far the feet reach along ``fwd`` beyond their ankles (the legs' last joints)
    [m, summed]: a foot points forward. 0 without legs."""
    return sum(float((_tip(tree, pos, c.end) - pos[c.end]) @ fwd) for c in chains if c.kind == "leg")


def _choose_arms(tree: UrdfTree, P: dict, sides: list[tuple[Chain, str | None, float]], up: np.ndarray,
                 notes: list[str]) -> dict[str, ArmGuess]:
    """At most one arm per side, the longest chains first."""
    chosen: dict[str, ArmGuess] = {}
    for c, w, g in sorted(sides, key=lambda s: -s[0].extent):
        side = w or ("left" if g > 0 else "right")
        if side in chosen:
            other = "right" if side == "left" else "left"
            if other in chosen or w is not None:
                notes.append(f"chain {c.joints[0].name}..: a further {side} arm, not used")
                continue
            side = other
        guess = _arm(tree, P, c, side, up)
        if guess is None:
            notes.append(f"chain {c.joints[0].name}..: too few joints for an arm, not used")
            continue
        guess.side_from = "names" if w else "geometry"
        chosen[side] = guess
    return chosen


def _torso_yaw(P: dict, trunk: list, up: np.ndarray) -> tuple[str | None, float]:
    """The first trunk joint whose axis is vertical, and its sign (+ turns left)."""
    for j in trunk:
        if j.type not in ("revolute", "continuous"):
            continue
        ax = P[j.child][:3, :3] @ np.asarray(j.axis)
        if abs(float(ax @ up)) > 0.9:
            return j.name, math.copysign(1.0, float(ax @ up))
    return None, 1.0


def _clean(v: np.ndarray) -> np.ndarray:
    v = np.where(np.abs(v) < 1e-9, 0.0, v)
    return v / np.linalg.norm(v)


def _common_ancestor(tree: UrdfTree, links: list[str]) -> str:
    paths = []
    for ln in links:
        p = [ln]
        while p[-1] in tree.parent_joint:
            p.append(tree.parent_joint[p[-1]].parent)
        paths.append(p[::-1])
    common = tree.root
    for level in zip(*paths):
        if all(x == level[0] for x in level):
            common = level[0]
        else:
            break
    return common


_WRIST_BONE = re.compile(r"(?<!meta)carpal")
"""The wrist's bones (the ORCA hand's `orcahand_left_L-Carpals` joint is the wrist, though
its name has `hand_`); a metacarpal is a finger's."""


def _arm(tree: UrdfTree, P: dict, c: Chain, side: str, up: np.ndarray) -> ArmGuess | None:
    js = [j for j in c.joints if j.type in ("revolute", "continuous")]
    for k, j in enumerate(js):  # a gripper or fingers at the end of the chain are not the arm
        words = _tokens([j.name, j.child])
        if (any(w in words for w in _WORDS["finger"]) and not any(w in words for w in _WORDS["arm"])
                and not _WRIST_BONE.search(words)):
            js = js[:k]
            break
    if len(js) < 2:
        return None
    pts = [P[j.child][:3, 3] for j in js]
    axes = [P[j.child][:3, :3] @ np.asarray(j.axis) for j in js]
    tip_link = max(c.end and tree.subtree_links(c.end), key=lambda ln: float(np.linalg.norm(P[ln][:3, 3] - pts[-1])))
    gaps = [float(np.linalg.norm(b - a)) for a, b in zip(pts, pts[1:])]
    n = len(pts)
    scale = max(gaps + [float(np.linalg.norm(P[tip_link][:3, 3] - pts[-1]))])
    if scale < 1e-6:
        return None

    def along(k: int, d: np.ndarray) -> bool:
        """Gap k is a (non-negligible) continuation along d."""
        return gaps[k] > 0.05 * scale and float((pts[k + 1] - pts[k]) @ d) > 0.95 * gaps[k]

    def rolls(k: int, d: np.ndarray, g: int) -> bool:
        """Joint k turns about d (a roll) and gap g goes on along d or along k's own axis: a
        roll joint set between two gaps that lean either side of its axis (GENE.01's upper-arm
        yaw: 16 deg off the gap above it, 13 deg off the one below, 21 deg between the two)."""
        c = float(axes[k] @ d)
        return abs(c) > 0.95 and (along(g, d) or along(g, math.copysign(1.0, c) * axes[k]))

    def span(i: int) -> tuple[int, int]:
        """Gap i (joint i -> i+1) extended across roll joints (axis along it) onto collinear gaps."""
        d = (pts[i + 1] - pts[i]) / gaps[i]
        a, b = i, i + 1
        while a > 0 and rolls(a, d, a - 1):
            a -= 1
        while b < n - 1 and rolls(b, d, b):
            b += 1
        return a, b

    def pointable(sp: tuple[int, int]) -> bool:
        """Some joint at or before the span's start turns about an axis off its line: a post
        that only its base yaw spins (pybullet-fleet's rail and mobile arms: the yaw joint, then
        a 0.30 m column up to the first pitch) is a pedestal, not an upper arm; taken as one,
        the robot.toml init wrote was refused (ROB-E002, no group joint turns it)."""
        d = pts[sp[1]] - pts[sp[0]]
        d = d / max(float(np.linalg.norm(d)), 1e-12)
        return any(abs(float(axes[k] @ d)) < 0.95 for k in range(sp[0] + 1))

    spans = sorted({sp for sp in (span(i) for i in range(n - 1) if gaps[i] > 0.05 * scale) if pointable(sp)})
    length = {sp: float(np.linalg.norm(pts[sp[1]] - pts[sp[0]])) for sp in spans}
    pairs = [(length[u] + length[f], u, f) for u in spans for f in spans if f[0] >= u[1]]
    forearm = None
    if pairs:
        _, (a, b), (fa, fb) = max(pairs)
        if length[(fa, fb)] < 0.25 * length[(a, b)]:
            pairs = []
        elif _jointless_forearm(P, pts, axes, tip_link, length, (a, b), (fa, fb)):
            # no joint at the wrist (a 4-DOF arm): the last span is the upper arm, the forearm
            # runs from the elbow to the hand's tip (the shoulder's offsets were no upper arm)
            pairs, spans = [], [(fa, fb)]
    if pairs:
        upper = (js[a].child, js[b].child)
        forearm = (js[fa].child, js[fb].child)
        group = [j.name for j in js[:fb]]
    else:
        if not spans:
            return None
        a, b = max(spans, key=lambda sp: length[sp])
        upper = (js[a].child, js[b].child)
        d = float(np.linalg.norm(P[tip_link][:3, 3] - pts[b]))
        ud = (pts[b] - pts[a]) / max(length[(a, b)], 1e-9)
        bends = any(abs(float(axes[k] @ ud)) < 0.7 for k in range(b, n))
        if d > 0.25 * length[(a, b)] and bends:
            forearm = (js[b].child, tip_link)
            group = [j.name for j in js]
        else:
            group = [j.name for j in js[:b]]
    output = [j.name for j in js]
    return ArmGuess(side, c, upper, forearm, group, output)


def _jointless_forearm(P: dict, pts: list, axes: list, tip_link: str, length: dict, u: tuple[int, int],
                       f: tuple[int, int]) -> bool:
    """Whether the pair (upper ``u``, forearm ``f``) is really (shoulder offset, upper arm) of
    an arm with no joint after its elbow: no joint lies beyond ``f``'s end (by a tenth of ``f``),
    a joint there bends the arm, and the hand's tip lies farther beyond it than ``u`` is long
    (the pair (``f``, elbow to tip) is the longer; G1's and TALOS's arms with their wrists
    welded: a 4 cm and a 15 cm shoulder offset were the upper arm)."""
    end = pts[f[1]]
    if any(float(np.linalg.norm(p - end)) > max(0.01, 0.1 * length[f]) for p in pts[f[1]:]):
        return False
    ud = (end - pts[f[0]]) / max(length[f], 1e-9)
    d = float(np.linalg.norm(P[tip_link][:3, 3] - end))
    return d > length[u] and any(abs(float(a @ ud)) < 0.7 for a in axes[f[1]:])


def _head(tree: UrdfTree, P: dict, c: Chain, up: np.ndarray, left: np.ndarray) -> HeadGuess:
    js = [j for j in c.joints if j.type in ("revolute", "continuous")]
    yaw = pitch = False
    for j in js:
        ax = P[j.child][:3, :3] @ np.asarray(j.axis)
        yaw |= abs(float(ax @ up)) > 0.7
        pitch |= abs(float(ax @ left)) > 0.7
    return HeadGuess(c, js[-1].child, [j.name for j in js], yaw, pitch)
