"""Snapshot of the compiled library: every library gesture x every bundled robot.

    python benchmarks/snapshot_library.py OUT_DIR        # write one .npz per robot
    python benchmarks/snapshot_library.py --compare DIR  # compare against a snapshot
    ... --robot icub --gesture beat                       # only these (writing: the others kept)

The committed snapshot (tests/fixtures/backends/compiled/) was taken from main at
07e91d0, before the backend restructuring and the compile-speed work, and is what
tests/test_backends_library.py compares against (the same float64 values within 1e-9,
what another CPU's SIMD kernels change in the last bits, and the same diagnostics at the
same places; `--compare` here is to the bit unless `--tol` is given). Writing a snapshot is this explicit command only; no
test ever writes one: a change that is meant to change the compiled output rewrites it
here and says so in its commit."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


FIELDS = ("times", "positions", "joints", "diagnostics")


def trajectory_view(name: str, t) -> dict[str, np.ndarray]:
    """The arrays of one compiled gesture kept in a snapshot (keys ``NAME/FIELD``)."""
    return {
        f"{name}/times": np.asarray(t.times, dtype=np.float64),
        f"{name}/positions": np.asarray(t.positions, dtype=np.float64),
        f"{name}/joints": np.asarray(t.joints),
        f"{name}/diagnostics": np.asarray(
            [f"{d.code}@{d.span.line}:{d.span.col}" if d.span else d.code for d in t.diagnostics]),
    }


def compile_library(robot: str, gestures: list[str] | None = None) -> dict[str, np.ndarray]:
    from laban.backends.compile import compile_score
    from laban.backends.robots import get_robot
    from laban.compiler.pipeline import load_score
    from laban.stdlib_gestures import library

    r = get_robot(robot)
    out: dict[str, np.ndarray] = {}
    for name in gestures or library().names():
        out.update(trajectory_view(name, compile_score(load_score(name), r)))
    return out


def differences(ref, got: dict[str, np.ndarray], tol: float = 0.0) -> list[str]:
    """What differs between a snapshot ``ref`` (an npz) and compiled arrays ``got``: every
    snapshot key must be there with the same shape and values (floats within ``tol``;
    0: the same bits)."""
    out = []
    for key in ref.files:
        r, g = ref[key], got.get(key)
        if g is None or r.shape != g.shape:
            out.append(f"{key}: shape {r.shape} -> {None if g is None else g.shape}")
        elif r.dtype.kind == "f":
            err = float(np.max(np.abs(r - g))) if r.size else 0.0
            if err > tol or (tol == 0.0 and not np.array_equal(r, g)):
                out.append(f"{key}: max diff {err:.3g}")
        elif not np.array_equal(r, g):
            out.append(f"{key}: {list(r)} -> {list(g)}")
    return out


class _Only:
    """The keys of a snapshot that belong to ``gestures``."""

    def __init__(self, z, gestures: list[str]):
        self.z, self.files = z, [k for k in z.files if k.split("/")[0] in gestures]

    def __getitem__(self, key: str) -> np.ndarray:
        return self.z[key]


def main(argv: list[str] | None = None) -> int:
    from laban.backends.robots import list_robots

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir", type=Path)
    ap.add_argument("--compare", action="store_true")
    ap.add_argument("--robot", action="append")
    ap.add_argument("--gesture", action="append", help="only these gestures (writing updates them in the "
                    "robot's snapshot, the others kept)")
    ap.add_argument("--tol", type=float, default=0.0, help="float tolerance of --compare [rad, s] (0: the same bits)")
    a = ap.parse_args(argv)
    robots = a.robot or list_robots()
    bad = 0
    for robot in robots:
        got = compile_library(robot, a.gesture)
        path = a.dir / f"{robot}.npz"
        if not a.compare:
            a.dir.mkdir(parents=True, exist_ok=True)
            if a.gesture and path.exists():
                with np.load(path) as old:
                    got = {**{k: old[k] for k in old.files if k.split("/")[0] not in a.gesture}, **got}
            np.savez_compressed(path, **got)
            print(f"{robot}: {len(got) // 4} gestures -> {path}")
            continue
        ref = np.load(path)
        if a.gesture:
            ref = _Only(ref, a.gesture)
        for line in differences(ref, got, a.tol):
            print(f"{robot} {line}")
            bad += 1
        print(f"{robot}: compared {len(ref.files) // 4} gestures")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
