"""`laban naoqi-sim`: a call's round trip over qi on loopback, and the simulator's real-time
factor with Pepper while it serves calls.

    python benchmarks/bench_naoqi_sim.py [--robot pepper] [--calls 500] [--seconds 5]

Targets (issue 21): round trip <= 5 ms; real time >= 1x while serving calls."""

from __future__ import annotations

import argparse
import statistics
import threading
import time


def main() -> None:
    import qi

    from laban.backends.naoqi_sim import NaoqiSim

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robot", default="pepper")
    ap.add_argument("--calls", type=int, default=500)
    ap.add_argument("--seconds", type=float, default=5.0)
    a = ap.parse_args()
    t = time.perf_counter()
    sim = NaoqiSim(a.robot, listen="tcp://127.0.0.1:0")
    print(f"start-up ({a.robot} model + qi session): {time.perf_counter() - t:.2f} s")
    s = qi.Session()
    s.connect(sim.url)
    m = s.service("ALMotion")
    for name, call in (("getAngles('Body', True)", lambda: m.getAngles("Body", True)),
                       ("setAngles('HeadYaw', 0.1, 0.1)", lambda: m.setAngles("HeadYaw", 0.1, 0.1))):
        rtt = []
        for _ in range(a.calls):
            t = time.perf_counter()
            call()
            rtt.append((time.perf_counter() - t) * 1e3)
        rtt.sort()
        print(f"round trip {name}: median {statistics.median(rtt):.2f} ms, p95 {rtt[int(0.95 * len(rtt))]:.2f} ms, "
              f"p99 {rtt[int(0.99 * len(rtt))]:.2f} ms over {a.calls} calls (target <= 5 ms)")
    # real time while serving: a long arm motion plus a client polling at 100 Hz
    stop = threading.Event()

    def poll() -> None:
        while not stop.is_set():
            m.getAngles("Body", True)
            time.sleep(0.01)

    th = threading.Thread(target=poll, daemon=True)
    th.start()
    sim.body.lag_max = 0.0
    sim0, wall0 = sim.body.now(), time.perf_counter()
    keys = [0.3 * ((-1) ** k) for k in range(int(a.seconds))]
    m.angleInterpolation(["RShoulderPitch", "LShoulderPitch", "HeadYaw"], [keys] * 3,
                         [[1.0 + k for k in range(len(keys))]] * 3, True)
    stop.set()
    th.join()
    factor = (sim.body.now() - sim0) / (time.perf_counter() - wall0)
    print(f"real-time factor while serving (100 Hz polling + a {len(keys)} s motion): {factor:.3f}x, "
          f"worst lag behind the wall clock {sim.body.lag_max * 1e3:.1f} ms (target >= 1x)")
    s.close()
    sim.close()


if __name__ == "__main__":
    main()
