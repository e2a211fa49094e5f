"""Robots laban does not bundle, from their URDF alone: init -> compile -> verify --all.

    python benchmarks/bench_robots_init.py                  # the default models below
    python benchmarks/bench_robots_init.py --quick          # init + seed table + compile only
    python benchmarks/bench_robots_init.py MODEL.urdf ...   # others (paths, or paths under
                                                            # example-robot-data's robots/)
    python benchmarks/bench_robots_init.py --thirty         # ~30-DOF models (THIRTY_DOF): init +
                                                            # seed table time only (issue 12)

Per model, with the robot.toml that `laban robots init` wrote (no hand edits): the time
of `robots init` and of the seed table, how many library gestures compile (exit 0 or 1),
how many are a located error (exit 2) and how many crash (exit 3, a bug), and the
`laban verify --all` pass count with the reasons of the failures. Figures on this shared
2-core machine are inflated by the other work on it: say so when quoting them.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

MODELS = (
    "tiago_description/robots/tiago.urdf",      # one arm, 2-DOF head, torso lift
    "baxter_description/urdf/baxter.urdf",      # two arms, pan-only head
    "pr2_description/urdf/pr2.urdf",            # two arms, torso lift, laser tilt mount
    "human_description/robots/human.urdf",      # y-up root, 36 DOF
    "alex_description/urdf/alex_nub_hands.urdf",  # OBJ collision meshes
    "centauro_description/urdf/centauro.urdf",  # legs beside the arms, a friction-loaded head pitch
    "tiago_pro_description/robots/tiago_pro.urdf",  # two arms over a wide mobile base
    "tiago_description/robots/tiago_dual.urdf",  # two arms over TIAGo's base, torso lift
    "simple_humanoid_description/urdf/simple_humanoid.urdf",  # no head
)
THIRTY_DOF = (  # issue 12: `robots init` + seed table of a ~30-DOF model under 30 s here (aim: <= 15 s CPU)
    "g1_description/urdf/g1_29dof_rev_1_0.urdf",  # Unitree G1, 29 DOF (the bundled g1's model; its shoulder axes re-measured)
    "human_description/robots/human.urdf",        # 36 DOF, a head
    "talos_data/robots/talos_reduced.urdf",       # 32 DOF, a head
    "icub_description/robots/icub.urdf",          # 32 DOF, a 3-joint neck; most arm pairs out of reach (re-solved)
)
THIRTY_CPU_TARGET = 15.0  # [s] init + table, CPU (this process and its children)
ONE_ARM = (  # fixed-base arms: no head, no torso, one arm on the midline (rule one_arm_midline)
    "kinova_description/robots/kinova.urdf",
    "panda_description/urdf/panda.urdf",
    "xarm_description/urdf/xarm7.urdf",
    "so_arm_description/urdf/so100.urdf",
    "z1_description/urdf/z1.urdf",
    "ur_description/urdf/ur5_robot.urdf",
    "tiago_description/robots/tiago.urdf",      # one arm at one side (rule one_arm)
)


def _resolve(m: str) -> Path:
    p = Path(m)
    if p.is_file():
        return p
    from laban.backends.robots.description import example_robot_data_dir

    return example_robot_data_dir() / m


def _cpu() -> float:
    """CPU seconds of this process and of its finished children (the seed table's arm jobs)."""
    import resource

    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def run_one(urdf: Path, work: Path, verify: bool, compile_library: bool = True) -> dict:
    from laban.backends.compile import compile_score
    from laban.backends.robots import get_robot
    from laban.backends.robots.init import init_robot
    from laban.backends.seeds import build_seed_table
    from laban.compiler.pipeline import load_score
    from laban.lang.errors import LabanError
    from laban.stdlib_gestures import library

    out: dict = {"model": str(urdf)}
    t0, c0 = time.perf_counter(), _cpu()
    rep = init_robot(urdf, work / urdf.stem, force=True)
    out["init_s"], out["init_cpu_s"] = time.perf_counter() - t0, _cpu() - c0
    robot = get_robot(rep.path)
    out["robot"], out["dof"], out["arms"] = robot.name, robot.dof, sum(c in robot.segments for c in ("left_arm", "right_arm"))
    t0, c0 = time.perf_counter(), _cpu()
    build_seed_table(robot)  # the table build alone (compile caches its own; the arms in parallel processes)
    out["seeds_s"], out["seeds_cpu_s"] = time.perf_counter() - t0, _cpu() - c0
    out["load"] = os.getloadavg()[0]
    if not compile_library:
        return out
    ok = located = crashed = 0
    crashes = []
    for name in library().names():
        try:
            compile_score(load_score(name), robot)
            ok += 1
        except LabanError:
            located += 1
        except Exception as e:  # noqa: BLE001 - counted: exit 3
            crashed += 1
            crashes.append(f"{name}: {type(e).__name__}: {e}")
    out.update(compiled=ok, located_errors=located, crashed=crashed, crashes=crashes[:5])
    if verify:
        env = dict(os.environ)
        p = subprocess.run([sys.executable, "-m", "laban.cli", "verify", "--all", "--quiet", "--robot", str(rep.path)],
                           capture_output=True, text=True, env=env)
        m = re.search(r"(\d+) runs: (\d+) passed, (\d+) failed(.*)", p.stdout)
        out["failures"] = [" ".join(ln.split()[:1] + ln.split()[6:])[:160] for ln in p.stdout.splitlines()
                           if " FAIL " in ln]  # gesture, primary reason and finding
        out["verify"] = m.group(0) if m else f"exit {p.returncode}: {p.stderr.strip()[-300:]}"
        out["verify_exit"] = p.returncode
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("models", nargs="*", help="URDF paths (default: the models in MODELS)")
    ap.add_argument("--quick", action="store_true", help="skip verify --all")
    ap.add_argument("--one-arm", action="store_true", help="the one-arm models (ONE_ARM) instead of MODELS; "
                    "target: verify --all >= 80 of 92 on each")
    ap.add_argument("--thirty", action="store_true", help="the ~30-DOF models (THIRTY_DOF) instead of MODELS, "
                    "init + seed table only (a fresh cache each: the first model of a robot pays its mesh pieces)")
    args = ap.parse_args(argv)
    from laban.lang.errors import LabanError

    with tempfile.TemporaryDirectory() as d:
        os.environ.setdefault("LABAN_CACHE_DIR", str(Path(d) / "cache"))
        for k, m in enumerate(args.models or (THIRTY_DOF if args.thirty else ONE_ARM if args.one_arm else MODELS)):
            if args.thirty:  # each model from a fresh cache, as a user's first `robots init` + compile
                os.environ["LABAN_CACHE_DIR"] = str(Path(d) / f"cache{k}")
            try:
                r = run_one(_resolve(m), Path(d), verify=not (args.quick or args.thirty), compile_library=not args.thirty)
            except LabanError as e:  # a model init or the loader refuses (no arm, unreadable): said, then the next
                print(f"{m}: {str(e).splitlines()[0]}")
                sys.stdout.flush()
                continue
            cpu = r["init_cpu_s"] + r["seeds_cpu_s"]
            print(f"{r['robot']}: {r['dof']} DOF, {r['arms']} arm(s); robots init {r['init_s']:.1f} s "
                  f"({r['init_cpu_s']:.1f} s CPU), seed table {r['seeds_s']:.1f} s ({r['seeds_cpu_s']:.1f} s CPU): "
                  f"init + table {r['init_s'] + r['seeds_s']:.1f} s wall, {cpu:.1f} s CPU (target < 30 s wall"
                  + (f"; 30-DOF aim <= {THIRTY_CPU_TARGET:.0f} s CPU: {'met' if cpu <= THIRTY_CPU_TARGET else 'NOT met'}"
                     if r["dof"] >= 28 else "") + f"; load average {r['load']:.1f})")
            if "compiled" not in r:
                sys.stdout.flush()
                continue
            print(f"    library: {r['compiled']} compiled, {r['located_errors']} located errors, {r['crashed']} crashed")
            for c in r["crashes"]:
                print(f"    crash: {c}")
            if "verify" in r:
                target = 80 if r["arms"] == 1 else 85
                m_ = re.match(r"(\d+) runs: (\d+) passed", r["verify"])
                met = "" if m_ is None else (" (target >= %d of 92: %s)" % (target, "met" if int(m_.group(2)) >= target
                                                                              else "NOT met"))
                print(f"    verify --all: {r['verify']}{met}")
                for line in r.get("failures", ()):
                    print(f"        {line}")
            sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
