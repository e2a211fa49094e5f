"""Instructions of a cold compile, counted by valgrind (load-independent), and where they go.

    python benchmarks/callgrind_compile.py --robot pepper --set median   # or --set tail,
    python benchmarks/callgrind_compile.py --robot nao --gestures hello,beat3  # or a list

On a shared machine (load average 5-15) CPU times move by 10-40 % from run to run; the
instruction count of the same compile does not move at all, so an A/B of two checkouts
is exact to the instruction (run it with each checkout's PYTHONPATH). The script runs
itself under ``valgrind --tool=callgrind`` with instrumentation off, builds the robot's
models with one compile, then counts only the compiles of the chosen gestures (every
memo emptied before each, as ``bench_compile.py``'s cold table), and prints the total
and its split by shared object: the Python interpreter, numpy, MuJoCo (the contact
queries), placo (the IK's QP), pinocchio (the torque model, gravity), libc (malloc, ...).
About 30 s for eight gestures. Needs ``valgrind`` (Debian package).

What-if counts: ``--constant paths.FREE_VARIANTS=1`` (repeatable) sets a numeric constant
of a ``laban.backends`` module before the compiles, to count what a search budget costs
without editing the code (the compiled output then changes: such a count says nothing
about whether the change is acceptable)."""

from __future__ import annotations

import argparse
import collections
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

# Fixed sets (Pepper's library by cold CPU time, 2026-12-17): gestures near the median,
# and the tail (the staging search and the key-pose tilt search).
SETS = {
    "median": "hello,away,confuse_r,big2,open_two_arms,interesting,small,tired",
    "tail": "think_d_high_s,question,thanks,hungry,panic,please4",
}
_ENV = "_LABAN_CALLGRIND_CHILD"
_OBJECTS = (("libpython", "python"), ("_multiarray_umath", "numpy"), ("libmujoco", "mujoco"), ("placo", "placo"),
            ("pinocchio", "pinocchio"), ("libc.so", "libc"), ("libstdc++", "libstdc++"), ("libm.so", "libm"))


def _set_constants(assignments: list[str]) -> None:
    """``MODULE.NAME=VALUE`` each: the numeric constant NAME of ``laban.backends.MODULE``
    set to VALUE (of the constant's own type)."""
    import importlib

    for item in assignments:
        m = re.fullmatch(r"(\w+)\.(\w+)=(.+)", item)
        if m is None:
            _fail(f"--constant {item!r}: expected MODULE.NAME=VALUE, e.g. paths.FREE_VARIANTS=1")
        try:
            module = importlib.import_module(f"laban.backends.{m.group(1)}")
            value = float(m.group(3))
        except (ImportError, ValueError) as e:
            _fail(f"--constant {item!r}: {e}")
        old = getattr(module, m.group(2), None)
        if not isinstance(old, (int, float)) or isinstance(old, bool):
            _fail(f"--constant {item!r}: laban.backends.{m.group(1)} has no numeric constant {m.group(2)}")
        setattr(module, m.group(2), type(old)(value))


def _fail(message: str) -> None:
    print(message, file=sys.stderr)
    raise SystemExit(2)


def _child(robot_name: str, gestures: list[str], constants: list[str]) -> None:
    """Under callgrind: compile, counting only the chosen gestures' compiles."""
    from laban.backends.compile import compile_score
    from laban.backends.memo import clear_all
    from laban.backends.robots import get_robot
    from laban.compiler.pipeline import load_score

    _set_constants(constants)
    robot = get_robot(robot_name)
    scores = [load_score(n) for n in gestures]
    compile_score(load_score("hello"), robot)  # the models, not counted

    def instrument(flag: str) -> None:
        subprocess.run(["callgrind_control", "-i", flag, str(os.getpid())], stdout=subprocess.DEVNULL, check=False)
        time.sleep(0.5)  # valgrind picks the command up while this process runs

    instrument("on")
    for s in scores:
        clear_all()
        compile_score(s, robot)
    instrument("off")


def _split(out_file: str) -> tuple[int, collections.Counter]:
    text = subprocess.run(["callgrind_annotate", "--inclusive=no", "--threshold=100", out_file],
                          capture_output=True, text=True, check=True).stdout
    total, by = 0, collections.Counter()
    for line in text.splitlines():
        m = re.match(r"\s*([\d,]+) \([^)]*\)\s+(.*)$", line)
        if not m:
            continue
        n, rest = int(m.group(1).replace(",", "")), m.group(2)
        if "PROGRAM TOTALS" in rest:
            total = n
            continue
        o = re.search(r"\[([^\]]+)\]\s*$", rest)
        if o is None:  # a line of the object above it: the interpreter's inlined sources, libc's, libm's
            by["python" if "Python-3" in rest else "libm" if "/math/" in rest else "libc"] += n
            continue
        obj = o.group(1).rsplit("/", 1)[-1]
        by[next((name for key, name in _OBJECTS if key in obj), "other")] += n
    return total, by


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="pepper")
    ap.add_argument("--set", choices=sorted(SETS), default="median")
    ap.add_argument("--gestures", default=None, help="comma-separated gesture names (instead of --set)")
    ap.add_argument("--constant", action="append", default=[], metavar="MODULE.NAME=VALUE",
                    help="set a numeric constant of laban.backends.MODULE first (what-if counts; repeatable)")
    a = ap.parse_args(argv)
    gestures = (a.gestures or SETS[a.set]).split(",")
    if os.environ.get(_ENV):
        _child(a.robot, gestures, a.constant)
        return 0
    if a.constant:
        _set_constants(a.constant)  # (a bad one fails here, not silently under valgrind)
    if not shutil.which("valgrind") or not shutil.which("callgrind_annotate"):
        print("valgrind is not installed (apt-get install valgrind)", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "callgrind.out")
        cmd = ["valgrind", "--tool=callgrind", "--instr-atstart=no", f"--callgrind-out-file={out}",
               sys.executable, os.path.abspath(__file__), "--robot", a.robot, "--gestures", ",".join(gestures),
               *(f"--constant={c}" for c in a.constant)]
        subprocess.run(cmd, env={**os.environ, _ENV: "1"}, check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)
        total, by = _split(out)
    what = f", with {' '.join(a.constant)}" if a.constant else ""
    print(f"{a.robot}: {len(gestures)} gestures ({','.join(gestures)}), cold compiles{what}")
    print(f"instructions: {total / 1e6:.1f} M ({total / len(gestures) / 1e6:.1f} M per gesture)")
    for name, n in by.most_common():
        print(f"  {name:<10} {n / 1e6:8.1f} M  {100 * n / max(total, 1):5.1f} %")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
