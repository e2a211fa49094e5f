"""MuJoCo verification speed and quality over the bundled library.

Prints, for Pepper (or the robots given on the command line):
- `laban verify --all --robot pepper` as a fresh process (target <= 30 s, issue 5);
- the in-process library run: compile + simulate + check per gesture;
- the simulation speed: simulated seconds / wall seconds of the MuJoCo stepping
  (target >= 100x real time for Pepper), aggregate and per-gesture percentiles;
- tracking RMS (worst joint per gesture; target <= 1 deg), legibility match rate over
  the reachable symbols (target >= 0.95) and D, pass/fail counts with the reasons.

Run: python benchmarks/bench_verify.py [ROBOT ...] [--no-cli]
"""

from __future__ import annotations

import collections
import statistics
import subprocess
import sys
import time


def _pct(xs: list[float], p: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(p * (len(xs) - 1) + 0.5))]


def bench_robot(robot: str) -> None:
    from laban.backends.verify.verifier import verify_many
    from laban.stdlib_gestures import library

    names = library().names()
    verify_many(names[:1], [robot])  # warm: imports, seed table, MuJoCo model
    t0 = time.perf_counter()
    reps = verify_many(names, [robot])
    wall = time.perf_counter() - t0
    ran = [r for r in reps if r.sim]
    sim_s = sum(r.sim["duration_s"] for r in ran)
    step_s = sum(r.sim["wall_s"] for r in ran)
    rtf = [r.sim["realtime_factor"] for r in ran]
    rms = [r.tracking["rms_deg"] for r in ran]
    matched = sum(r.legibility.get("matched", 0) for r in ran)
    reach = sum(r.legibility.get("reachable", 0) for r in ran)
    D = [r.legibility["distance_rad"] for r in ran]
    n_pass = sum(r.passed for r in reps)
    print(f"== {robot}: {len(reps)} gestures")
    print(f"in-process verify of the library: {wall:.2f} s ({1000 * wall / len(reps):.0f} ms per gesture)")
    print(f"simulation: {sim_s:.1f} simulated s in {step_s:.2f} s of stepping = {sim_s / step_s:.0f}x real time "
          f"(per gesture: min {min(rtf):.0f}x, median {statistics.median(rtf):.0f}x)")
    print(f"tracking RMS (worst joint): median {statistics.median(rms):.2f} deg, p90 {_pct(rms, 0.9):.2f}, "
          f"max {max(rms):.2f}; gestures <= 1 deg: {sum(x <= 1.0 for x in rms)}/{len(rms)}")
    print(f"legibility: {matched}/{reach} reachable symbols re-notated as written = "
          f"{matched / max(reach, 1):.3f}; D median {statistics.median(D):.2f} rad, max {max(D):.2f}")
    print(f"passed {n_pass}/{len(reps)}")
    reasons = collections.Counter()
    for r in reps:
        codes = sorted({d.code for d in r.diagnostics if d.severity.value == "error"})
        if codes:
            reasons["+".join(codes)] += 1
    for k, v in reasons.most_common():
        print(f"  failed by {k}: {v}")


def bench_cli(robot: str) -> None:
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "laban.cli", "verify", "--all", "--robot", robot],
                       capture_output=True, text=True)
    wall = time.perf_counter() - t0
    last = p.stdout.strip().splitlines()[-1] if p.stdout.strip() else p.stderr.strip()[-200:]
    print(f"`laban verify --all --robot {robot}` (fresh process): {wall:.1f} s, exit {p.returncode}: {last}")


def main(argv: list[str]) -> None:
    robots = [a for a in argv if not a.startswith("-")] or ["pepper"]
    for r in robots:
        if "--no-cli" not in argv:
            bench_cli(r)
        bench_robot(r)


if __name__ == "__main__":
    main(sys.argv[1:])
