"""Snapshot of the compiled library: every library gesture x every bundled robot.

    python benchmarks/snapshot_library.py OUT_DIR        # write one .npz per robot
    python benchmarks/snapshot_library.py --compare DIR  # compare against a snapshot

The committed snapshot (tests/fixtures/backends/compiled/) was taken from main at
07e91d0, before the backend restructuring and the compile-speed work, and is what
tests/test_backends_snapshot.py compares against (1e-6 rad). Writing a snapshot is this
explicit command only; no test ever writes one."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def compile_library(robot: str) -> dict[str, np.ndarray]:
    from laban.backends.compile import compile_score
    from laban.backends.robots import get_robot
    from laban.compiler.pipeline import load_score
    from laban.stdlib_gestures import library

    r = get_robot(robot)
    out: dict[str, np.ndarray] = {}
    for name in library().names():
        t = compile_score(load_score(name), r)
        out[f"{name}/times"] = np.asarray(t.times, dtype=np.float64)
        out[f"{name}/positions"] = np.asarray(t.positions, dtype=np.float64)
        out[f"{name}/joints"] = np.asarray(t.joints)
        out[f"{name}/diagnostics"] = np.asarray(
            [f"{d.code}@{d.span.line}:{d.span.col}" if d.span else d.code for d in t.diagnostics])
    return out


def main(argv: list[str] | None = None) -> int:
    from laban.backends.robots import list_robots

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir", type=Path)
    ap.add_argument("--compare", action="store_true")
    ap.add_argument("--robot", action="append")
    a = ap.parse_args(argv)
    robots = a.robot or list_robots()
    bad = 0
    for robot in robots:
        got = compile_library(robot)
        path = a.dir / f"{robot}.npz"
        if not a.compare:
            a.dir.mkdir(parents=True, exist_ok=True)
            np.savez_compressed(path, **got)
            print(f"{robot}: {len(got) // 4} gestures -> {path}")
            continue
        ref = np.load(path)
        for key in ref.files:
            r, g = ref[key], got.get(key)
            if g is None or r.shape != g.shape:
                print(f"{robot} {key}: shape {r.shape} -> {None if g is None else g.shape}")
                bad += 1
            elif r.dtype.kind == "f":
                err = float(np.max(np.abs(r - g))) if r.size else 0.0
                if err > 1e-6:
                    print(f"{robot} {key}: max diff {err:.3g}")
                    bad += 1
            elif not np.array_equal(r, g):
                print(f"{robot} {key}: {list(r)} -> {list(g)}")
                bad += 1
        print(f"{robot}: compared {len(ref.files) // 4} gestures")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
