"""Front-end speed: parse + lower + passes of the whole bundled library, in-process, and
`laban fmt --check stdlib_gestures` as a fresh process.

Targets (issue 17): parse + lower + passes of the library <= 40 ms in-process (warm);
`laban fmt --check stdlib_gestures` in a fresh process <= 0.3 s.

The machine is shared: each figure is measured in ``--rounds`` rounds of ``--repeat``
runs; the table gives the median of each round's runs, the minimum of those medians
(the least disturbed round) and CPU time of the measuring thread beside wall time.
The fresh process runs with Python's bytecode cache on (in a temporary
PYTHONPYCACHEPREFIX, written by one unmeasured run first), as an installed package has
it: this environment sets PYTHONDONTWRITEBYTECODE, and compiling every laban module from
source would add ~0.3 s to each fresh process that no user sees.

    python benchmarks/bench_lang.py [--rounds 5] [--repeat 10] [--fresh-runs 5] [--instructions]

``--instructions`` also counts the instructions of one library pass (parse + lower +
passes, and parse alone) with valgrind's callgrind, which the machine's load does not
change: the process warms up, then only what runs inside ``functools.reduce`` over the
passes is counted (``--toggle-collect=functools_reduce``), averaged over two passes.
"""

from __future__ import annotations

import argparse
import functools
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

from laban.compiler.pipeline import build
from laban.lang.formatter import format_document
from laban.lang.parser import parse
from laban.stdlib_gestures import LIBRARY_DIR


def _rounds(fn, rounds: int, repeat: int) -> tuple[list[float], list[float]]:
    """Per round: (median wall [s], median CPU [s])."""
    walls, cpus = [], []
    for _ in range(rounds):
        w, c = [], []
        for _ in range(repeat):
            t0, c0 = time.perf_counter(), time.thread_time()
            fn()
            w.append(time.perf_counter() - t0)
            c.append(time.thread_time() - c0)
        walls.append(statistics.median(w))
        cpus.append(statistics.median(c))
    return walls, cpus


def _row(label: str, walls: list[float], cpus: list[float], target_ms: float | None) -> str:
    t = f"  target <= {target_ms:g} ms" if target_ms else ""
    return (f"{label:<34} wall median {statistics.median(walls) * 1e3:6.1f} ms, min of medians "
            f"{min(walls) * 1e3:6.1f} ms | cpu median {statistics.median(cpus) * 1e3:6.1f} ms, "
            f"min {min(cpus) * 1e3:6.1f} ms{t}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--repeat", type=int, default=10)
    ap.add_argument("--fresh-runs", type=int, default=5)
    ap.add_argument("--instructions", action="store_true", help="count a pass's instructions with callgrind")
    ap.add_argument("--_passes", default=None, help=argparse.SUPPRESS)  # (the process callgrind runs)
    a = ap.parse_args()

    files = sorted(LIBRARY_DIR.glob("*.lab"))
    texts = [(str(f), f.read_text()) for f in files]
    n_bytes = sum(len(t) for _, t in texts)
    docs = [parse(t, n) for n, t in texts]
    n_scores = sum(len(d.scores) for d in docs)

    def parse_all() -> None:
        for name, text in texts:
            parse(text, name)

    def front_end() -> None:  # parse + lower + passes: what the compiler needs
        for name, text in texts:
            doc = parse(text, name)
            for s in doc.scores:
                build(doc, s.name, seed=0, library=None)

    def fmt_all() -> None:
        for d in docs:
            format_document(d)

    front_end()  # warm: grammar, imports
    fmt_all()
    if a._passes:  # under callgrind: two counted passes of one kind
        fn = front_end if a._passes == "front" else parse_all
        functools.reduce(lambda *_: fn(), range(3))
        return 0
    print(f"library: {len(files)} files, {n_scores} scores, {n_bytes / 1024:.0f} KiB; "
          f"{a.rounds} rounds x {a.repeat} runs")
    fw, fc = _rounds(front_end, a.rounds, a.repeat)
    print(_row("parse + lower + passes", fw, fc, 40))
    pw, pc = _rounds(parse_all, a.rounds, a.repeat)
    print(_row("  of which parse", pw, pc, None) + f"  ({n_bytes / min(pw) / 1e6:.2f} MB/s)")
    mw, mc = _rounds(fmt_all, a.rounds, a.repeat)
    print(_row("format (beside)", mw, mc, None))

    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    with tempfile.TemporaryDirectory() as cache:
        env["PYTHONPYCACHEPREFIX"] = cache
        cli = [sys.executable, "-m", "laban.cli", "fmt", "--check", str(LIBRARY_DIR)]
        subprocess.run(cli, check=True, capture_output=True, env=env)  # writes the bytecode cache
        walls, cpus = [], []
        for _ in range(a.fresh_runs):
            t0 = time.perf_counter()
            before = os.times()
            subprocess.run(cli, check=True, capture_output=True, env=env)
            after = os.times()
            walls.append(time.perf_counter() - t0)
            cpus.append((after.children_user - before.children_user) + (after.children_system - before.children_system))
    print(f"fresh `laban fmt --check stdlib_gestures`: wall median {statistics.median(walls):.3f} s, best "
          f"{min(walls):.3f} s | cpu median {statistics.median(cpus):.3f} s, best {min(cpus):.3f} s  target <= 0.3 s")
    if a.instructions:
        _instructions()
    try:
        with open("/proc/loadavg") as f:
            print(f"load average: {f.read().split()[0]} (2 vCPU shared)")
    except OSError:
        pass
    return 0


def _instructions() -> None:
    if shutil.which("valgrind") is None:
        print("instructions: valgrind is not installed")
        return
    for kind, label in (("front", "parse + lower + passes"), ("parse", "  of which parse")):
        out = subprocess.run(["valgrind", "--tool=callgrind", "--toggle-collect=functools_reduce",
                              "--callgrind-out-file=/dev/null", sys.executable, __file__, "--_passes", kind],
                             capture_output=True, text=True, check=True).stderr
        counted = [int(line.rsplit(":", 1)[1]) for line in out.splitlines() if "Collected :" in line]
        print(f"{label:<34} {counted[-1] / 2 / 1e6:6.1f} M instructions per library pass (callgrind)")


if __name__ == "__main__":
    raise SystemExit(main())
