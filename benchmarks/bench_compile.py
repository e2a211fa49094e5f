"""Compile every bundled gesture for every bundled robot; print compile times, the work
done per gesture, and fidelity.

    /work/venv/bin/python benchmarks/bench_compile.py [--robots pepper,nao] [--repeat 3] [--rounds 1]
                                                      [--edge-calls 60] [--fresh-runs 3]

Targets (issue 17): Pepper and NAO median <= 5 ms, p95 <= 20 ms, max <= 50 ms per library
gesture, warm, in-process; the edge runtime's cache miss (`EdgeRuntime.perform`, compile
included) p99 <= 30 ms on Pepper. (Issue 4: a fresh `laban compile` process <= 2 s; on
Pepper every reachable symbol within 1 degree of the robot's floor.)

Warm time per gesture is the best of ``--repeat`` runs, as wall time and as CPU time of
the compiling thread; the table reports median, p95 and max over gestures. With
``--rounds`` > 1 the whole sweep is repeated and the least disturbed round (min of the
medians, p95s, maxes) is printed beside the median round: the machine is shared, and
timings measured under load are inflated. The work table counts what load does not
distort: IK solves (``Kinematics.solve``), exact contact queries (MuJoCo kinematics +
collision of one configuration), RNEA evaluations of the torque model and gravity
evaluations, per gesture (one extra sweep with counting wrappers, not timed).

The compiler remembers exact sub-results across compiles (``laban.backends.memo``: contact
answers and gravity shares per configuration, torque-model answers per move, key-pose
solutions per inputs). So that a repeat never times a remembered compile, every memo is
emptied before each timed compile of the ``cold`` table (nothing remembered but the
robot's models) and once at the start of each round of the ``sweep`` table (the library
compiled once in its order: a gesture benefits from what the gestures before it
computed, as in a long-running process: each gesture's *first* compile in a warm process,
never a repeat). The work table counts both ways; the targets line is printed for both.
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


def _clear_memos() -> None:
    from laban.backends.memo import clear_all

    clear_all()


def _count_work(robot, scores, compile_score, cold: bool) -> dict:
    """Work per gesture over the library, counted by wrapping the functions that do it;
    ``cold``: the memos emptied before each gesture, else once before the sweep."""
    from laban.backends import dynamics, kinematics, paths

    counts = {"ik": 0, "contacts": 0, "rnea": 0, "gravity": 0}
    per_gesture = []
    exact = "_contacts" if hasattr(paths.PathChecker, "_contacts") else "contacts"
    patched = [(kinematics.Kinematics, "solve", "ik"), (paths.PathChecker, exact, "contacts"),
               (dynamics.Dynamics, "gravity_and_motion", "rnea"), (dynamics.Dynamics, "gravity", "gravity")]
    saved = [(cls, name, getattr(cls, name)) for cls, name, _ in patched]
    batched = getattr(dynamics.Dynamics, "phases_gravity_and_motion", None)

    def counting(fn, key):
        def wrapper(*a, **k):
            counts[key] += 1
            return fn(*a, **k)
        return wrapper

    def counting_phases(fn):  # the torque model's batch: one RNEA evaluation per phase
        def wrapper(self, bodies, *a, **k):
            if self._identity:  # (otherwise it calls gravity_and_motion, counted there)
                counts["rnea"] += len(bodies)
            return fn(self, bodies, *a, **k)
        return wrapper

    try:
        for cls, name, key in patched:
            setattr(cls, name, counting(getattr(cls, name), key))
        if batched is not None:
            dynamics.Dynamics.phases_gravity_and_motion = counting_phases(batched)
        _clear_memos()
        for s in scores:
            if cold:
                _clear_memos()
            before = counts["contacts"]
            compile_score(s, robot)
            per_gesture.append(counts["contacts"] - before)
    finally:
        for cls, name, fn in saved:
            setattr(cls, name, fn)
        if batched is not None:
            dynamics.Dynamics.phases_gravity_and_motion = batched
    n = max(len(scores), 1)
    out = {k: v / n for k, v in counts.items()}
    out["contacts_median"] = statistics.median(per_gesture) if per_gesture else 0
    out["contacts_max"] = max(per_gesture, default=0)
    return out


def _edge_miss(n: int) -> None:
    """EdgeRuntime.perform on Pepper with every cache cleared before each call (a cache
    miss: choose, compile, time), over the library's concepts; p50/p99/max."""
    from laban.backends.runtime import EdgeRuntime
    from laban.stdlib_gestures import concept_words

    words = [ws[0] for _, ws in sorted(concept_words().items()) if ws]
    rt = EdgeRuntime("pepper")
    rt.perform("hello")  # models loaded once: a cache miss is not a cold start
    lat: list[float] = []
    gestures: set[str] = set()
    for i in range(n):
        _clear_memos()  # nothing remembered from the compiles before: a cold miss
        rt.cache.clear()
        for attr in ("_scores", "_strokes"):
            cache = getattr(rt, attr, None)
            if hasattr(cache, "clear"):
                cache.clear()
        # the frame around the word holds no word of any concept: an earlier "I say {w} to
        # you" chose the concept `say` for all 60 sentences and timed one gesture 60 times
        text = f"the {words[i % len(words)]} today"
        t0 = time.perf_counter()
        performed = rt.perform(text)
        lat.append((time.perf_counter() - t0) * 1e3)
        gestures.add(performed.gesture)
    print()
    print(f"edge `perform` cache miss on pepper ({n} sentences, one word of each concept in turn, "
          f"{len(gestures)} different gestures performed): p50 {_pct(lat, 50):.1f} ms, "
          f"p99 {_pct(lat, 99):.1f} ms, max {max(lat):.1f} ms  (target p99 <= 30 ms)")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", default=None, help="comma-separated robot names (default: all bundled)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--fresh-runs", type=int, default=3)
    ap.add_argument("--rounds", type=int, default=1, help="repeat the timed sweep; report the median and the best round")
    ap.add_argument("--edge-calls", type=int, default=60, help="EdgeRuntime.perform cache misses timed on Pepper (0: skip)")
    ap.add_argument("--no-fidelity", action="store_true")
    args = ap.parse_args()

    from laban.backends.compile import compile_score
    from laban.backends.robots import get_robot, list_robots
    from laban.compiler.pipeline import load_score
    from laban.stdlib_gestures import library

    t0 = time.perf_counter()
    names = library().names()
    scores = [load_score(n) for n in names]
    print(f"library: {len(scores)} gestures loaded in {time.perf_counter() - t0:.2f} s")
    robots = args.robots.split(",") if args.robots else list_robots()

    print()
    print(f"{'robot':<11} {'first':>7} {'median':>7} {'p95':>7} {'max':>7} {'cpu.med':>7} {'cpu.p95':>7} {'cpu.max':>7}"
          f"   (ms, warm; cold: memos emptied, best of {args.repeat} per gesture; sweep: the library once in order; 'best round' = min over {args.rounds} rounds)")
    fid_rows = []
    work_rows = []
    for rn in robots:
        robot = get_robot(rn)
        t = time.perf_counter()
        compile_score(scores[0], robot)  # loads the model and the seed table
        first = (time.perf_counter() - t) * 1e3
        stats, sweeps = [], []  # per round: (median, p95, max, cpu median, cpu p95, cpu max)
        for _ in range(args.rounds):
            times, cpus = [], []
            for s in scores:
                best = best_cpu = float("inf")
                for _ in range(args.repeat):
                    _clear_memos()
                    t, c = time.perf_counter(), time.thread_time()
                    traj = compile_score(s, robot)
                    best = min(best, (time.perf_counter() - t) * 1e3)
                    best_cpu = min(best_cpu, (time.thread_time() - c) * 1e3)
                times.append(best)
                cpus.append(best_cpu)
            stats.append((statistics.median(times), _pct(times, 95), max(times),
                          statistics.median(cpus), _pct(cpus, 95), max(cpus)))
            _clear_memos()
            times, cpus = [], []
            for s in scores:
                t, c = time.perf_counter(), time.thread_time()
                compile_score(s, robot)
                times.append((time.perf_counter() - t) * 1e3)
                cpus.append((time.thread_time() - c) * 1e3)
            sweeps.append((statistics.median(times), _pct(times, 95), max(times),
                           statistics.median(cpus), _pct(cpus, 95), max(cpus)))
        for label, st in (("cold", stats), ("sweep", sweeps)):
            med = [statistics.median(col) for col in zip(*st)]
            best_round = [min(col) for col in zip(*st)]
            print(f"{rn:<11} {first:7.1f} " + " ".join(f"{v:7.2f}" for v in med) + f"   {label}, median round")
            if args.rounds > 1:
                print(f"{'':<11} {'':>7} " + " ".join(f"{v:7.2f}" for v in best_round) + f"   {label}, best round")
        if rn in ("pepper", "nao"):
            # cold: nothing remembered from other gestures; sweep: each gesture's first
            # compile in a warm process (the library once, in order)
            for label, st in (("cold", stats), ("sweep", sweeps)):
                cpu = [statistics.median(col) for col in zip(*st)][3:]
                print(f"{'':<11} targets (issue 17): median <= 5, p95 <= 20, max <= 50 ms; {label} CPU "
                      f"{cpu[0]:.1f} / {cpu[1]:.1f} / {cpu[2]:.1f} ms: "
                      + ("met" if cpu[0] <= 5 and cpu[1] <= 20 and cpu[2] <= 50 else "NOT met"))
        work_rows.append((rn + " cold", _count_work(robot, scores, compile_score, cold=True)))
        work_rows.append((rn + " sweep", _count_work(robot, scores, compile_score, cold=False)))
        if args.no_fidelity:
            continue
        errs, within, reach, unreach, dropped, worst = [], 0, 0, 0, 0, 0.0
        for s in scores:
            traj = compile_score(s, robot)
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
        fid_rows.append((rn, reach, statistics.mean(errs) if errs else 0.0, max(errs) if errs else 0.0, within, worst,
                         unreach, dropped))

    print()
    print(f"{'robot':<17} {'IK solves':>10} {'contacts':>9} {'(median':>8} {'max)':>6} {'RNEA':>7} {'gravity':>8}"
          "   (work per gesture, mean over the library; contacts = exact MuJoCo queries)")
    for rn, w in work_rows:
        print(f"{rn:<17} {w['ik']:10.1f} {w['contacts']:9.1f} {w['contacts_median']:8.0f} {w['contacts_max']:6.0f} "
              f"{w['rnea']:7.1f} {w['gravity']:8.1f}")

    if args.edge_calls and "pepper" in robots:
        _edge_miss(args.edge_calls)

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
    if not walls:
        return 0
    print(f"fresh process `laban compile hello4 --robot pepper -o /dev/null`: median {statistics.median(walls):.2f} s "
          f"(runs: {', '.join(f'{w:.2f}' for w in walls)}; target <= 2 s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
