"""Compile every bundled gesture for every bundled robot; print compile times and fidelity.

    /work/venv/bin/python benchmarks/bench_compile.py [--robots pepper,nao] [--repeat 3]

Targets (issue 4): a typical library gesture (<= 10 key poses) compiles for Pepper in
<= 5 ms in-process warm; a fresh `laban compile` process <= 2 s; on Pepper every
reachable symbol within 1 degree of the robot's floor and a mean error <= 6 degrees.
Warm time per gesture is the best of ``--repeat`` runs, as wall time and as CPU time of
the compiling thread (the machine is shared with other jobs: CPU time is what the compiler
itself costs); the table reports median and p95 over gestures.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time


def _pct(xs: list[float], p: float) -> float:
    xs = sorted(xs)
    k = (len(xs) - 1) * p / 100
    lo, hi = int(k), min(int(k) + 1, len(xs) - 1)
    return xs[lo] + (xs[hi] - xs[lo]) * (k - lo)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", default=None, help="comma-separated robot names (default: all bundled)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--fresh-runs", type=int, default=3)
    args = ap.parse_args()

    from laban.backends.compile import _to_seconds, compile_score
    from laban.backends.robots import get_robot, list_robots
    from laban.compiler import ir
    from laban.compiler.pipeline import load_score
    from laban.stdlib_gestures import library

    t0 = time.perf_counter()
    names = library().names()
    scores = [load_score(n) for n in names]
    print(f"library: {len(scores)} gestures loaded in {time.perf_counter() - t0:.2f} s")
    n_kp = {s.name: len(ir.key_poses(_to_seconds(s))) for s in scores}
    robots = args.robots.split(",") if args.robots else list_robots()

    print()
    print(f"{'robot':<11} {'first':>7} {'median':>7} {'p95':>7} {'max':>7} {'cpu.med':>7} {'cpu.p95':>7} "
          f"{'typ.med':>7} {'typ.p95':>7}   (ms; typ. = <= 10 key poses, wall)")
    fid_rows = []
    for rn in robots:
        robot = get_robot(rn)
        t = time.perf_counter()
        compile_score(scores[0], robot)  # loads the model and the seed table
        first = (time.perf_counter() - t) * 1e3
        times, typ, cpus = [], [], []
        errs, within, reach, unreach, dropped, worst = [], 0, 0, 0, 0, 0.0
        for s in scores:
            best = best_cpu = float("inf")
            for _ in range(args.repeat):
                t, c = time.perf_counter(), time.thread_time()
                traj = compile_score(s, robot)
                best = min(best, (time.perf_counter() - t) * 1e3)
                best_cpu = min(best_cpu, (time.thread_time() - c) * 1e3)
            times.append(best)
            cpus.append(best_cpu)
            if n_kp[s.name] <= 10:
                typ.append(best)
            for e in traj.fidelity["per_symbol"]:
                if e["status"] == "ok" and e["error_deg"] is not None:
                    reach += 1
                    errs.append(e["error_deg"])
                    if e["floor_deg"] is None or e["error_deg"] <= e["floor_deg"] + 1.0:
                        within += 1
                    else:
                        worst = max(worst, e["error_deg"] - e["floor_deg"])
                elif e["status"] == "unreachable":
                    unreach += 1
                elif e["status"] == "dropped":
                    dropped += 1
        print(f"{rn:<11} {first:7.1f} {statistics.median(times):7.2f} {_pct(times, 95):7.2f} {max(times):7.2f} "
              f"{statistics.median(cpus):7.2f} {_pct(cpus, 95):7.2f} "
              f"{statistics.median(typ) if typ else float('nan'):7.2f} {_pct(typ, 95) if typ else float('nan'):7.2f}")
        fid_rows.append((rn, reach, statistics.mean(errs) if errs else 0.0, max(errs) if errs else 0.0, within, worst,
                         unreach, dropped))

    print()
    print(f"{'robot':<11} {'reachable':>9} {'mean°':>6} {'max°':>6} {'within floor+1°':>16} {'worst over floor°':>18} "
          f"{'unreachable':>11} {'dropped':>8}")
    for rn, reach, mean, mx, within, worst, unreach, dropped in fid_rows:
        print(f"{rn:<11} {reach:>9} {mean:6.2f} {mx:6.2f} {within:>9}/{reach:<6} {worst:18.2f} {unreach:>11} {dropped:>8}")

    print()
    try:
        with open("/proc/loadavg") as f:
            print(f"load average during the run: {f.read().split()[0]} (2 vCPU)")
    except OSError:
        pass
    walls = []
    for _ in range(args.fresh_runs):
        t = time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "laban.cli", "compile", "hello4", "--robot", "pepper", "-o", "/dev/null", "-q"],
                           capture_output=True, text=True)
        walls.append(time.perf_counter() - t)
        if r.returncode != 0:
            print(r.stderr)
            return 1
    print(f"fresh process `laban compile hello4 --robot pepper -o /dev/null`: median {statistics.median(walls):.2f} s "
          f"(runs: {', '.join(f'{w:.2f}' for w in walls)}; target <= 2 s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
