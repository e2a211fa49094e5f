"""Profile the warm compile of the whole library for one robot.

    python benchmarks/profile_compile.py --robot pepper [--rounds 3] [--pyinstrument OUT.html] [--middle]
    py-spy record -r 250 -f flamegraph -o docs/profile/pepper.svg -- \
        python benchmarks/profile_compile.py --robot pepper --rounds 5

The robot's models (placo, seed table, MuJoCo, pinocchio) are built by one compile before
the profiled rounds, so the profile shows the per-gesture cost only. With
``--pyinstrument`` the rounds run under pyinstrument and its HTML report is written;
the top functions by own time are printed either way (cProfile, ``--top``). With
``--stages`` no profiler runs: CPU time of each backend stage per gesture (every memo
emptied first, best of ``--rounds``), median / mean / max over the library. With
``--middle`` only the middle half of the library by CPU time is profiled (or staged),
every memo emptied before each compile: what sets the median, not the tail."""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="pepper")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--pyinstrument", default=None, help="write pyinstrument's HTML report here")
    ap.add_argument("--top", type=int, default=0, help="print the N functions of most cumulative time (cProfile)")
    ap.add_argument("--stages", action="store_true", help="CPU time per backend stage instead of a profile")
    ap.add_argument("--middle", action="store_true",
                    help="only the middle half of the library by compile time (what sets the median), "
                         "chosen by one timed pass with the memos emptied before each gesture")
    a = ap.parse_args(argv)

    from laban.backends.compile import compile_score
    from laban.backends.robots import get_robot
    from laban.compiler.pipeline import load_score
    from laban.stdlib_gestures import library

    robot = get_robot(a.robot)
    scores = [load_score(n) for n in library().names()]
    compile_score(scores[0], robot)
    if a.middle:
        scores = _middle(robot, scores)
    clear = None
    if a.middle:  # the median is a cold compile's (bench_compile's `cold` table): nothing remembered
        from laban.backends.memo import clear_all as clear

    def rounds() -> None:
        for _ in range(a.rounds):
            for s in scores:
                if clear is not None:
                    clear()
                compile_score(s, robot)

    if a.stages:
        return _stages(robot, scores, a.rounds)
    t0 = time.perf_counter()
    if a.pyinstrument:
        from pyinstrument import Profiler

        p = Profiler(interval=0.0005)
        p.start()
        rounds()
        p.stop()
        with open(a.pyinstrument, "w") as f:
            f.write(p.output_html())
    elif a.top:
        prof = cProfile.Profile()
        prof.enable()
        rounds()
        prof.disable()
        pstats.Stats(prof, stream=sys.stdout).sort_stats("cumulative").print_stats(a.top)
    else:
        rounds()
    dt = time.perf_counter() - t0
    print(f"{a.robot}: {a.rounds} x {len(scores)} gestures in {dt:.2f} s "
          f"({dt / a.rounds / len(scores) * 1e3:.2f} ms per gesture, profiler overhead included)")
    return 0


def _middle(robot, scores: list) -> list:
    """The gestures between the 25th and the 75th percentile of CPU time per compile."""
    from laban.backends.compile import compile_score
    from laban.backends.memo import clear_all

    cpu = []
    for s in scores:
        clear_all()
        c = time.thread_time()
        compile_score(s, robot)
        cpu.append(time.thread_time() - c)
    order = sorted(range(len(scores)), key=cpu.__getitem__)
    mid = order[len(order) // 4: (3 * len(order)) // 4]
    print(f"middle half: {len(mid)} gestures of {cpu[mid[0]] * 1e3:.1f}-{cpu[mid[-1]] * 1e3:.1f} ms CPU "
          f"(median {sorted(cpu)[len(cpu) // 2] * 1e3:.1f} ms)")
    return [scores[k] for k in sorted(mid)]


def _stages(robot, scores, rounds: int) -> int:
    """CPU time [ms] of each stage of :data:`laban.backends.compile.STAGES` per gesture."""
    import statistics

    from laban.backends import compile as C
    from laban.backends.memo import clear_all

    names = [n for n, _ in C.STAGES]
    per: dict[str, list[float]] = {n: [] for n in names}
    total = []
    for s in scores:
        best: list[float] | None = None
        for _ in range(max(rounds, 1)):
            clear_all()
            b = C.Backend.of(robot, C.DEFAULT_RATE)
            v, ts = s, []
            for _n, stage in C.STAGES:
                c = time.thread_time()
                v, _ = stage(b, v)
                ts.append((time.thread_time() - c) * 1e3)
            if best is None or sum(ts) < sum(best):
                best = ts
        for n, t in zip(names, best):
            per[n].append(t)
        total.append(sum(best))
    print(f"{'stage':<18} {'median':>7} {'mean':>7} {'max':>7}   (CPU ms per gesture, best of {rounds}, memos emptied)")
    for n in names + ["total"]:
        xs = total if n == "total" else per[n]
        print(f"{n:<18} {statistics.median(xs):7.2f} {statistics.mean(xs):7.2f} {max(xs):7.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
