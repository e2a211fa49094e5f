"""Profile the warm compile of the whole library for one robot.

    python benchmarks/profile_compile.py --robot pepper [--rounds 3] [--pyinstrument OUT.html]
    py-spy record -r 250 -f flamegraph -o docs/profile/pepper.svg -- \
        python benchmarks/profile_compile.py --robot pepper --rounds 5

The robot's models (placo, seed table, MuJoCo, pinocchio) are built by one compile before
the profiled rounds, so the profile shows the per-gesture cost only. With
``--pyinstrument`` the rounds run under pyinstrument and its HTML report is written;
the top functions by own time are printed either way (cProfile, ``--top``)."""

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
    a = ap.parse_args(argv)

    from laban.backends.compile import compile_score
    from laban.backends.robots import get_robot
    from laban.compiler.pipeline import load_score
    from laban.stdlib_gestures import library

    robot = get_robot(a.robot)
    scores = [load_score(n) for n in library().names()]
    compile_score(scores[0], robot)

    def rounds() -> None:
        for _ in range(a.rounds):
            for s in scores:
                compile_score(s, robot)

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


if __name__ == "__main__":
    raise SystemExit(main())
