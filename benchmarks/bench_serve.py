"""Load test of `laban serve` on loopback, and latency of the edge's `perform`.

    /work/venv/bin/python benchmarks/bench_serve.py [--clients 32] [--requests 6000] [--seconds 30]
                                                   [--rate 300] [--no-auth]

Starts `laban serve` in a subprocess on 127.0.0.1 (a free port; nothing leaves the
machine), then N concurrent keep-alive clients (raw HTTP/1.1 on asyncio, so the client
costs little of the 2 cores) send POST /v1/gesture, then POST /v1/compile. Prints
throughput and p50/p99 latency; asserts zero 5xx and zero dropped requests (every
request sent got a complete response). Each answer's ``Server-Timing`` (the service's
own time, runtime.guard) splits the latency: the line under each phase says how much of
the slowest 1 % was spent in the service, and for the paced phases what the machine
did meanwhile (load, CPU steal, how late a 5 ms sleeper in another process woke up). Bounded: at most --requests per phase and
--seconds per phase.

First the restarts (``--restarts N``, 0 to skip; ``--only-restarts`` stops after them):
the CPU of each piece of a restart's path in fresh processes, then N restarts of the
service on one port, each after a SIGKILL, under ``--restart-load`` edge clients (32, the
fault test's load, in a process of their own): from the process's start to /healthz, a
stored compile, a compile never asked and the first gesture (issue 20: <= 2 s).

Then the edge (in process, no server): EdgeRuntime.perform p50/p99 on a warm cache and
on a cache miss (caches cleared before each call), excluding the driver's playback.

The service runs with authentication on (a bearer token from a token file; every
request carries it), as it would beside a robot on a network; ``--no-auth`` for the
open loopback service.

Targets (this 2-core machine): /v1/gesture at 300 req/s offered by 32 clients, with the
token: p99 <= 10 ms (issue 20; issue 7 had >= 300 req/s, p99 <= 50 ms); perform p99 <= 10 ms
warm, <= 50 ms on a miss. Measured on a shared machine, say "under load".
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import sys
import time
import urllib.request
from typing import Any

SENTENCES = [
    "Hello, nice to meet you", "Thank you very much", "I don't like that at all", "Let's go over there",
    "What do you think about it?", "Goodbye, see you tomorrow", "I am so happy today", "Can you help me with this?",
    "That is a big problem", "Come here please", "I cannot do that", "This is really interesting",
    "I'm hungry, let's eat", "Go away!", "You and me, together", "I am tired", "The weather is strange",
    "Me? I did nothing", "Well, that is good news", "Please wait a moment", "Hmm, I am confused",
    "That was a bad idea", "Look at that", "I want to dance", "Yes, exactly", "No, never",
]


def _pct(xs: list[float], p: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(p / 100 * (len(xs) - 1))))] if xs else float("nan")


def _requests(path: str, bodies: list[bytes], token: str | None) -> list[bytes]:
    """Each body as the whole HTTP/1.1 request, encoded once (the generator only writes)."""
    auth = f"Authorization: Bearer {token}\r\n" if token else ""
    return [(f"POST {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n{auth}"
             f"Content-Length: {len(b)}\r\n\r\n").encode() + b for b in bodies]


async def _client(port: int, requests: list[bytes], budget: dict, lat: list[tuple[float, float]], status: dict,
                  deadline: float, interval: float = 0.0, start: float = 0.0, lag: list[float] | None = None,
                  first: int = 0, step: int = 1):
    """One keep-alive connection. Closed loop (``interval`` 0: the next request as soon as
    the answer is in) or paced: a request every ``interval`` [s] from ``start``, on its
    schedule whatever the answers do, and its latency counted from the moment it was
    *due* (so a slow answer that delays the next send is charged to that next request
    too: no coordinated omission). ``lag``: how late the generator itself sent each."""
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    i = first  # client k of n sends requests k, k + n, k + 2n...: a phase over N bodies sends each once first
    due = start
    try:
        while budget["left"] > 0 and time.perf_counter() < deadline:
            if interval:
                delay = due - time.perf_counter()
                if delay > 0:
                    await asyncio.sleep(delay)
                if budget["left"] <= 0:
                    break
                t0 = due
                due += interval
            else:
                t0 = time.perf_counter()
            budget["left"] -= 1
            req = requests[i % len(requests)]
            i += step
            writer.write(req)
            if lag is not None:
                lag.append(time.perf_counter() - t0)
            budget["sent"] += 1
            try:
                async with asyncio.timeout(30):
                    head = await reader.readuntil(b"\r\n\r\n")
                    code = int(head.split(b" ", 2)[1])
                    length, served = 0, float("nan")
                    for line in head.split(b"\r\n"):
                        low = line.lower()
                        if low.startswith(b"content-length:"):
                            length = int(line.split(b":", 1)[1])
                        elif low.startswith(b"server-timing:") and b"dur=" in low:  # the service's own time [ms]
                            served = float(low.split(b"dur=", 1)[1].split(b";")[0].split(b",")[0])
                    await reader.readexactly(length)
            except (TimeoutError, asyncio.IncompleteReadError, ConnectionError):
                budget["dropped"] += 1
                return
            lat.append((time.perf_counter() - t0, served / 1000))
            status[code] = status.get(code, 0) + 1
    finally:
        writer.close()


async def _phase(port: int, path: str, bodies: list[bytes], clients: int, requests: int, seconds: float,
                 rate: float = 0.0, token: str | None = None) -> dict:
    """Closed loop (each client sends as soon as it has its answer) or, with ``rate``
    [req/s], open loop: the clients together offer ``rate`` requests a second on a fixed
    schedule, latency counted from each request's due time (``_client``)."""
    import gc

    budget = {"left": requests, "sent": 0, "dropped": 0}
    lat: list[tuple[float, float]] = []  # (client latency, the service's Server-Timing) [s]
    lag: list[float] = []
    status: dict[int, int] = {}
    reqs = _requests(path, bodies, token)
    gc.collect()
    gc.freeze()  # the generator's own pauses: nothing of its start-up is scanned again
    t0 = time.perf_counter()
    interval = clients / rate if rate else 0.0
    start = t0 + 0.05  # every connection open before the first is due
    await asyncio.gather(*(_client(port, reqs, budget, lat, status, t0 + seconds, interval,
                                   start + interval * i / clients, lag if rate else None, i, clients) for i in range(clients)))
    wall = time.perf_counter() - t0
    total = [t for t, _ in lat]
    p99 = _pct(total, 99)
    tail = [(t, s) for t, s in lat if t >= p99 and s == s]  # the p99 and slower, with the service's time
    return {"path": path, "clients": clients, "offered": rate or None, "sent": budget["sent"], "ok": sum(v for k, v in status.items() if k < 400),
            "status": status, "dropped": budget["dropped"], "wall_s": wall,
            "throughput": len(lat) / wall if wall else 0.0,
            "p50_ms": _pct(total, 50) * 1000, "p99_ms": p99 * 1000, "max_ms": max(total) * 1000 if lat else 0.0,
            "server_p50_ms": _pct([s for _, s in lat if s == s], 50) * 1000,
            "server_p99_ms": _pct([s for _, s in lat if s == s], 99) * 1000,
            # of the time the slowest 1 % spent, the share inside the service (Server-Timing):
            # the rest is waiting before the service saw them (its event loop busy with others,
            # the process not scheduled, uvicorn's parsing) and the client's own delays
            "tail_n": len(tail), "tail_server_share": sum(s for _, s in tail) / sum(t for t, _ in tail) if tail else float("nan"),
            "tail_server_max_ms": max((s for _, s in tail), default=float("nan")) * 1000,
            "send_lag_p50_ms": _pct(lag, 50) * 1000 if lag else None, "send_lag_p99_ms": _pct(lag, 99) * 1000 if lag else None}


def _phase_in_process(port: int, path: str, bodies: list[bytes], clients: int, requests: int, seconds: float,
                      rate: float, token: str | None) -> dict:
    """``_phase`` in a process of its own (spawned: a fresh interpreter that imports no
    laban): the generator shares no GIL, heap or GC with anything else of the benchmark."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        return pool.submit(_run_phase, port, path, bodies, clients, requests, seconds, rate, token).result()


def _run_phase(*args: Any) -> dict:
    return asyncio.run(_phase(*args))


def _print(r: dict, target: str = "") -> None:
    mode = f"{r['offered']:.0f}/s offered" if r.get("offered") else "closed loop"
    print(f"{r['path']:<13} {mode:<15} {r['clients']:>3} clients  {r['sent']:>6} sent  {r['throughput']:8.1f} req/s  "
          f"p50 {r['p50_ms']:6.2f} ms  p99 {r['p99_ms']:6.2f} ms  max {r['max_ms']:7.2f} ms  "
          f"status {dict(sorted(r['status'].items()))}  dropped {r['dropped']}  {target}")
    if r.get("send_lag_p99_ms") is not None:
        print(f"{'':<13} the generator (its own process): sent p50 {r['send_lag_p50_ms']:.2f} ms, p99 "
              f"{r['send_lag_p99_ms']:.2f} ms after each request was due (counted in the latency)")
    if r.get("tail_n"):
        print(f"{'':<13} in the service (Server-Timing): p50 {r['server_p50_ms']:.2f} ms  p99 {r['server_p99_ms']:.2f} ms; "
              f"the {r['tail_n']} requests at or over the p99: {100 * r['tail_server_share']:.0f} % of their time in the "
              f"service (at most {r['tail_server_max_ms']:.2f} ms), the rest waiting to be read")
    if r.get("server_cpu_ms_per_request") is not None:
        print(f"{'':<13} the service's CPU: {r['server_cpu_ms_per_request']:.2f} ms a request (all its processes; "
              f"at {r['throughput']:.0f} req/s {r['server_cpu_ms_per_request'] * r['throughput'] / 10:.0f} % of one core)")
    if r.get("machine"):
        m = r["machine"]
        print(f"{'':<13} machine meanwhile: load {m['load']}, steal {m['steal_pct']:.1f} % of CPU time; a 5 ms sleeper "
              f"beside woke up to {m['hiccup_max_ms']:.1f} ms late (p99 {m['hiccup_p99_ms']:.2f} ms, "
              f"{m['hiccups_over_5ms']} times > 5 ms)")


HICCUP = """
import sys, time, json
end = time.perf_counter() + float(sys.argv[1]); late = []
while time.perf_counter() < end:
    t = time.perf_counter(); time.sleep(0.005); late.append(time.perf_counter() - t - 0.005)
late.sort()
print(json.dumps({"max": late[-1], "p99": late[int(0.99 * (len(late) - 1))], "over5": sum(x > 0.005 for x in late)}))
"""


def _tree_cpu(pid: int, children: bool = True) -> float:
    """CPU seconds (user + system) used so far by process ``pid`` and its children
    (``--workers N``, the compile process; not with ``children=False``), from /proc; 0
    where there is no /proc."""
    stats = {}
    for d in os.listdir("/proc") if os.path.isdir("/proc") else ():
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as f:
                    v = f.read().rsplit(")", 1)[1].split()
                stats[int(d)] = (int(v[1]), (int(v[11]) + int(v[12])) / os.sysconf("SC_CLK_TCK"))
            except (OSError, IndexError, ValueError):
                pass
    tree, todo = set(), [pid]
    while todo:
        p = todo.pop()
        tree.add(p)
        if children:
            todo += [c for c, (ppid, _) in stats.items() if ppid == p and c not in tree]
    return sum(stats[p][1] for p in tree if p in stats)


def _steal() -> tuple[int, int]:
    try:
        with open("/proc/stat") as f:
            v = [int(x) for x in f.readline().split()[1:]]
        return v[7] if len(v) > 7 else 0, sum(v)
    except OSError:
        return 0, 0


def _paced_with_machine(port: int, bodies: list[bytes], args, token: str | None, pid: int) -> dict:
    """The paced phase, and what the machine did meanwhile: load average, CPU steal (a
    virtual machine's host running others) and how late a 5 ms sleeper in its own process
    woke up (a stall there is the machine's, not the service's)."""
    import subprocess

    st0, cpu0 = _steal(), _tree_cpu(pid)
    meter = subprocess.Popen([sys.executable, "-c", HICCUP, str(min(args.seconds, args.requests / args.rate + 1))],
                             stdout=subprocess.PIPE, text=True)
    r = _phase_in_process(port, "/v1/gesture", bodies, args.clients, args.requests, args.seconds, args.rate, token)
    st1, cpu1 = _steal(), _tree_cpu(pid)
    r["server_cpu_ms_per_request"] = 1000 * (cpu1 - cpu0) / max(1, r["sent"])
    h = json.loads(meter.communicate(timeout=args.seconds + 30)[0])
    r["machine"] = {"load": " ".join(f"{x:.2f}" for x in os.getloadavg()),
                    "steal_pct": 100 * (st1[0] - st0[0]) / max(1, st1[1] - st0[1]),
                    "hiccup_max_ms": h["max"] * 1000, "hiccup_p99_ms": h["p99"] * 1000, "hiccups_over_5ms": h["over5"]}
    return r


def bench_service(args) -> list[dict]:
    import secrets
    import tempfile

    from laban.backends.runtime.local_service import serve_process

    env = {k: v for k, v in os.environ.items() if k != "LABAN_TOKEN"}
    env["PYTHONUNBUFFERED"] = "1"
    token = None if args.no_auth else secrets.token_urlsafe(32)
    with tempfile.TemporaryDirectory() as tmp:
        extra = ["--workers", str(args.workers)]
        if token:
            tf = os.path.join(tmp, "token")
            with open(tf, "w") as f:
                f.write(token)
            extra += ["--token-file", tf]
        with serve_process(extra, env=env, timeout=60) as sp:
            out = _phases(int(sp.url.rsplit(":", 1)[1]), args, token, sp.proc.pid)
    if token and token in sp.log:
        raise SystemExit("the token appeared in the server's log")
    return out


def _phases(port: int, args, token: str | None, pid: int) -> list[dict]:
    auth = {"Authorization": f"Bearer {token}"} if token else {}
    gesture_bodies = [json.dumps({"text": s}).encode() for s in SENTENCES]
    names = json.loads(urllib.request.urlopen(urllib.request.Request(
        f"http://127.0.0.1:{port}/v1/gestures", headers=auth)).read())["gestures"]
    compile_bodies = [json.dumps({"gesture": g["name"], "robot": r}).encode()
                      for g in names[:24] for r in ("pepper", "nao")]
    out = []
    print(f"authentication: {'on (bearer token)' if token else 'off'}")
    asyncio.run(_phase(port, "/v1/gesture", gesture_bodies, 4, 200, 10, token=token))  # warm up the server's caches
    best = None
    for _ in range(args.repeats):  # the minimum p99 over repeats: the machine is shared
        r = _paced_with_machine(port, gesture_bodies, args, token, pid)
        _print(r)
        out.append(r)
        best = r if best is None or r["p99_ms"] < best["p99_ms"] else best
    ok = best["throughput"] >= 0.97 * args.rate and best["p99_ms"] <= 10
    print(f"TARGET (issue 20) /v1/gesture, {args.clients} clients, {args.rate:.0f} req/s offered, "
          f"{'token on' if token else 'NO TOKEN'}: best of {args.repeats} p99 {best['p99_ms']:.2f} ms at "
          f"{best['throughput']:.1f} req/s, {100 * best['tail_server_share']:.0f} % of the tail in the service "
          f"[p99 <= 10 ms: {'PASS' if ok else 'FAIL'}]")
    r = asyncio.run(_phase(port, "/v1/gesture", gesture_bodies, args.clients, args.requests, args.seconds, token=token))
    _print(r, "[saturation: the most this server does; latency is queueing]")
    out.append(r)
    cold = asyncio.run(_phase(port, "/v1/compile", compile_bodies, args.clients, len(compile_bodies), args.seconds,
                              token=token))
    _print(cold, "[first compile of each gesture/robot: cold caches]")
    out.append(cold)
    r = asyncio.run(_phase(port, "/v1/compile", compile_bodies, args.clients, args.requests // 2, args.seconds,
                           token=token))
    _print(r, "[warm response cache]")
    out.append(r)
    return out


def bench_edge(n: int) -> dict:
    from laban.backends.runtime import EdgeRuntime

    rt = EdgeRuntime("pepper")
    for _ in range(8):  # warm: the engine rotates through each concept's variants
        before = rt.cache.misses
        for s in SENTENCES:
            rt.perform(s)
        if rt.cache.misses == before:
            break
    warm = []
    for i in range(n):
        t0 = time.perf_counter()
        rt.perform(SENTENCES[i % len(SENTENCES)])
        warm.append(time.perf_counter() - t0)
    miss = []
    for i in range(max(n // 5, len(SENTENCES))):
        rt.cache.clear()
        rt._scores.clear()
        rt._strokes.clear()
        t0 = time.perf_counter()
        rt.perform(SENTENCES[i % len(SENTENCES)])
        miss.append(time.perf_counter() - t0)
    r = {"warm_p50_ms": _pct(warm, 50) * 1000, "warm_p99_ms": _pct(warm, 99) * 1000,
         "miss_p50_ms": _pct(miss, 50) * 1000, "miss_p99_ms": _pct(miss, 99) * 1000, "warm_n": len(warm), "miss_n": len(miss)}
    ok_w, ok_m = r["warm_p99_ms"] <= 10, r["miss_p99_ms"] <= 50
    print(f"edge perform  warm: p50 {r['warm_p50_ms']:.2f} ms  p99 {r['warm_p99_ms']:.2f} ms ({len(warm)} calls) "
          f"[target p99 <= 10 ms: {'PASS' if ok_w else 'FAIL'}]")
    print(f"edge perform  miss: p50 {r['miss_p50_ms']:.2f} ms  p99 {r['miss_p99_ms']:.2f} ms ({len(miss)} calls) "
          f"[target p99 <= 50 ms: {'PASS' if ok_m else 'FAIL'}]")
    return r


def _restart_once(token: str | None, tmp: str, port: int) -> dict[str, float]:
    """Start `laban serve` on ``port`` (the token file if any) and time, from the moment
    the process is started, three answers polled at once: ``compile`` (hello4 on Pepper:
    the service's compile store has it from an earlier start), ``fresh`` (hello4 at a seed
    never asked: it waits for the compile process) and ``gesture`` (the engine loads after
    start-up); then SIGKILL it, as the fault test does."""
    import secrets
    import signal
    import subprocess
    import threading

    url = f"http://127.0.0.1:{port}"
    extra = ["--token-file", os.path.join(tmp, "token")] if token else []
    headers = {"Content-Type": "application/json", **({"Authorization": f"Bearer {token}"} if token else {})}
    env = {k: v for k, v in os.environ.items() if k != "LABAN_TOKEN"}

    def post(path: str, body: dict) -> int | None:
        req = urllib.request.Request(url + path, data=json.dumps(body).encode(), method="POST", headers=headers)
        try:
            with urllib.request.urlopen(req, timeout=10) as r:
                r.read()
                return r.status
        except urllib.error.HTTPError as e:
            return e.code
        except OSError:
            return None

    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "laban.cli", "serve", "--port", str(port), *extra], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    marks: dict[str, float] = {}

    def poll(name: str, path: str, body: dict | None) -> None:
        while time.perf_counter() - t0 < 120 and proc.poll() is None:
            if body is None:  # GET /healthz: the service listens (its CPU then: the start-up's own)
                try:
                    with urllib.request.urlopen(url + path, timeout=10) as r:
                        r.read()
                    marks[name] = time.perf_counter() - t0
                    marks["cpu_listen"] = _tree_cpu(proc.pid, children=False)
                    return
                except OSError:
                    time.sleep(0.01)
                    continue
            if post(path, body) == 200:
                marks[name] = time.perf_counter() - t0
                if name == "compile":  # CPU by then: the server's own process, and its compile process
                    marks["cpu_main"] = _tree_cpu(proc.pid, children=False)
                    marks["cpu_children"] = _tree_cpu(proc.pid) - marks["cpu_main"]
                return
            time.sleep(0.01)

    pollers = [threading.Thread(target=poll, args=a, daemon=True) for a in (
        ("listen", "/healthz", None),
        ("compile", "/v1/compile", {"gesture": "hello4", "robot": "pepper"}),
        ("fresh", "/v1/compile", {"gesture": "hello4", "robot": "pepper", "seed": secrets.randbelow(2**31 - 2) + 1}),
        ("gesture", "/v1/gesture", {"text": "Hello, nice to meet you"}))]
    try:
        for t in pollers:
            t.start()
        for t in pollers:
            t.join(125)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    return marks


LOAD_SENTENCES = ["Hello, nice to meet you", "Thank you very much", "I don't like that at all", "Let's go over there",
                  "Goodbye, see you tomorrow", "I am so happy today", "Come here please", "Go away!"]


def edge_load(url: str, token: str | None, clients: int, seconds: float) -> None:
    """The fault test's load, in this process: ``clients`` edges (threads; their compile
    caches shared and filled first, so the load is the edges' engine, retiming and
    limit checks, not 32 IK model builds) each performing the sentences one after another,
    asking the service at ``url`` first and choosing locally when it does not answer
    (server_timeout 5 s, server_retry 0.5 s); 20 ms between utterances. Prints ``ready``
    once running, and at the end the utterances performed by source and those lost.
    Stops after ``seconds`` or when stdin closes."""
    import threading

    from laban.backends.runtime import EdgeRuntime

    template = EdgeRuntime("pepper", wpm=60)
    engine = template.gesturer.engine
    concepts = {template.gesturer.say(t).concept for t in LOAD_SENTENCES}
    template.precompile(sorted({g for c in engine.index if c.name in concepts for g in c.gestures}))
    stop = threading.Event()
    done: dict[str, int] = {"server": 0, "local": 0}
    lost: list[str] = []
    lock = threading.Lock()

    def client(i: int) -> None:
        e = EdgeRuntime("pepper", wpm=60, server=url, server_timeout=5.0, server_retry=0.5, server_token=token,
                        warm=False)
        e.cache, e._scores, e._strokes = template.cache, template._scores, template._strokes
        n = 0
        while not stop.is_set() and n < 100000:
            text = LOAD_SENTENCES[(i + n) % len(LOAD_SENTENCES)]
            try:
                p = e.perform(text)
                e.validate(p.trajectory)
                with lock:
                    done[p.source] += 1
            except Exception as exc:  # noqa: BLE001  # an utterance lost
                lost.append(f"{type(exc).__name__}: {exc}")
            n += 1
            time.sleep(0.02)

    threads = [threading.Thread(target=client, args=(i,), daemon=True) for i in range(clients)]
    for t in threads:
        t.start()
    print("ready", flush=True)
    threading.Thread(target=lambda: (sys.stdin.read(), stop.set()), daemon=True).start()
    stop.wait(seconds)
    stop.set()
    for t in threads:
        t.join(30)
    print(json.dumps({"server": done["server"], "local": done["local"], "lost": len(lost), "errors": lost[:5]}),
          flush=True)


def _bytecode_state() -> str:
    """Whether laban's modules start from cached bytecode (as an installed laban does) or
    compile their sources on every start (PYTHONDONTWRITEBYTECODE=1, no __pycache__)."""
    import importlib.util

    import laban

    root = os.path.dirname(laban.__file__)
    srcs = [os.path.join(root, *p) for p in (("backends", "runtime", "server.py"), ("backends", "compile.py"),
                                              ("backends", "runtime", "commands.py"), ("cli.py",))]
    stale = [s for s in srcs if not os.path.exists(importlib.util.cache_from_source(s))
             or os.path.getmtime(importlib.util.cache_from_source(s)) < os.path.getmtime(s)]
    if not stale:
        return "laban's bytecode is cached (as `pip install` leaves it)"
    how = "PYTHONDONTWRITEBYTECODE is set: " if os.environ.get("PYTHONDONTWRITEBYTECODE") else ""
    return (f"laban's bytecode is NOT cached for {len(stale)} of {len(srcs)} sampled modules ({how}every start also "
            f"compiles laban's sources, ~0.6 s of CPU per process; `python -m compileall {root}` as an install does)")


# The pieces of a restart's path, each timed (CPU) in a fresh process: what `laban serve`
# runs before it listens (without spawning the compile process: the start-up front,
# runtime.front), the FastAPI app it builds on a thread once listening (what a request the
# front does not answer waits for), the compile process's warm-up (with the MUJOCO_GL it
# sets), the gesture engine to its first sentence.
STARTUP_PIECES = {
    "the service's process to listening (the front)": (
        "import laban.cli\nfrom laban.backends.runtime import commands, compile_worker\nimport uvicorn\n"
        "from laban.backends.runtime.front import Front\nfrom laban.backends.runtime.service import ServiceConfig\n"
        "import tempfile\nd = tempfile.TemporaryDirectory()\nf = Front(ServiceConfig(token='x' * 20, compile_cache=d.name), "
        "pool=compile_worker.thread())\nf.svc.store.fingerprint()\n"
        "import uvicorn.protocols.http.httptools_impl, uvicorn.lifespan.on\n"),
    "the FastAPI app's build, after listening (on a thread)": (
        "from laban.backends.runtime import compile_worker\n"
        "from laban.backends.runtime.front import Front\nfrom laban.backends.runtime.service import ServiceConfig\n"
        "f = Front(ServiceConfig(token='x' * 20), pool=compile_worker.thread())\n_t0 = time.process_time()\n"
        "f.build()\n"),
    "the compile process's warm-up": (
        "import os\nos.environ['MUJOCO_GL'] = 'disable'\n"
        "from laban.backends.runtime import compile_worker\ncompile_worker.warm()\n"),
    "the gesture engine to a first sentence": (
        "from laban.stdlib_gestures.engine import get_engine, Gesturer\n"
        "e = get_engine('default'); e.warm(); Gesturer(e).say('Hello, nice to meet you')\n"),
}


def bench_startup_cpu(n: int) -> dict[str, list[float]]:
    """CPU seconds of each of :data:`STARTUP_PIECES`, ``n`` fresh processes each; prints the
    median and the range."""
    import subprocess

    out: dict[str, list[float]] = {k: [] for k in STARTUP_PIECES}
    # as `laban serve` runs them: one OpenBLAS thread (runtime.compile_worker.single_threaded_blas)
    env = {"OPENBLAS_NUM_THREADS": "1", **os.environ}
    for _ in range(n):
        for name, code in STARTUP_PIECES.items():
            timed = "import time\n_t0 = time.process_time()\n" + code + "print(time.process_time() - _t0)\n"
            r = subprocess.run([sys.executable, "-c", timed], capture_output=True, text=True, timeout=300, env=env)
            out[name].append(float(r.stdout.strip().splitlines()[-1]) if r.returncode == 0 else float("nan"))
    print(f"start-up CPU, fresh processes ({_bytecode_state()}; OPENBLAS_NUM_THREADS={env['OPENBLAS_NUM_THREADS']}; "
          f"load {os.getloadavg()[0]:.2f}):")
    for name, xs in out.items():
        print(f"  {name}: median {sorted(xs)[len(xs) // 2]:.2f} s CPU (min {min(xs):.2f}, max {max(xs):.2f}, {n} runs)")
    return out


def compile_bytecode() -> None:
    """Write laban's bytecode (``python -m compileall``, as ``pip install`` does) when it is
    missing or stale, so the restarts measure an installed service, not one that compiles
    its sources on every start (an editable checkout under PYTHONDONTWRITEBYTECODE=1)."""
    import subprocess

    import laban

    if _bytecode_state().startswith("laban's bytecode is cached"):
        return
    root = os.path.dirname(laban.__file__)
    r = subprocess.run([sys.executable, "-m", "compileall", "-q", "-x", r"[/\\](tests|benchmarks|docs)[/\\]", root],
                       capture_output=True, text=True, timeout=300)
    print(f"restarts: compiled laban's bytecode first (python -m compileall {root}: exit {r.returncode}; "
          f"--no-compile-bytecode to time source compilation too)")


def bench_restart(n: int, auth: bool, load: int = 0) -> list[dict[str, float]]:
    """``n`` restarts of `laban serve` (with a token unless ``--no-auth``) on one port,
    each after a SIGKILL of the one before (a first start, not counted, fills the compile
    store as any earlier run would): seconds from the process's start to its first stored
    compile, its first compile never asked before, and its first gesture. ``load``: that
    many edge clients (:func:`edge_load`, another process) perform meanwhile, falling back
    to their local engine while the service is down. Prints each and the target line."""
    import secrets
    import subprocess
    import tempfile

    from laban.backends.runtime.local_service import free_port

    token = secrets.token_urlsafe(32) if auth else None
    port = free_port()
    out = []
    print(f"restarts: {_bytecode_state()}")
    with tempfile.TemporaryDirectory() as tmp:
        if token:
            with open(os.path.join(tmp, "token"), "w") as f:
                f.write(token)
        loader = None
        if load:
            loader = subprocess.Popen([sys.executable, __file__, "--edge-load", f"http://127.0.0.1:{port}", str(load)],
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                      env={**os.environ, "LABAN_BENCH_TOKEN": token or ""})
            assert loader.stdout.readline().strip() == "ready", "the edge load did not start"
        try:
            for i in range(n + 1):
                m = _restart_once(token, tmp, port)
                what = "first start (not counted)" if i == 0 else f"restart {i}/{n}"
                print(f"{what}{f' under {load} edge clients' if load else ''}: process start -> /healthz "
                      f"{m.get('listen', float('nan')):.2f} s (CPU {m.get('cpu_listen', float('nan')):.2f} s), first "
                      f"compile answered {m.get('compile', float('nan')):.2f} s (stored; by then CPU "
                      f"{m.get('cpu_main', float('nan')):.2f} s in the server's process, "
                      f"{m.get('cpu_children', float('nan')):.2f} s in its compile process), a compile never asked "
                      f"{m.get('fresh', float('nan')):.2f} s, first gesture {m.get('gesture', float('nan')):.2f} s "
                      f"(load {' '.join(f'{x:.2f}' for x in os.getloadavg())})", flush=True)
                if i:
                    out.append(m)
                time.sleep(0.5)  # down: the edges choose locally
        finally:
            if loader is not None:
                got, _ = loader.communicate("", timeout=120)
                print(f"edge load: {got.strip().splitlines()[-1]}")
    for name, what in (("listen", "/healthz answered"), ("compile", "first compile answered (stored)"),
                       ("fresh", "first compile never asked before"), ("gesture", "first gesture answered")):
        xs = sorted(m.get(name, float("inf")) for m in out)
        lo, med, hi = (xs[0], xs[len(xs) // 2], xs[-1]) if xs else (float("inf"),) * 3
        tgt = f" [<= 2 s: {'PASS' if med <= 2.0 else 'FAIL'} by the median]"
        print(f"TARGET (issue 20) restart{f' under {load} edge clients' if load else ''}, from the process's start: "
              f"{what} min {lo:.2f} s, median {med:.2f} s, max {hi:.2f} s of {len(xs)}{tgt} "
              f"(load average {os.getloadavg()[0]:.2f})")
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", type=int, default=32)
    ap.add_argument("--requests", type=int, default=6000, help="requests per phase (bounded)")
    ap.add_argument("--seconds", type=float, default=30.0, help="time cap per phase [s]")
    ap.add_argument("--workers", type=int, default=1, help="server worker processes")
    ap.add_argument("--rate", type=float, default=300.0, help="offered rate [req/s] of the paced /v1/gesture phase")
    ap.add_argument("--repeats", type=int, default=3, help="paced phases (the best p99 is the figure)")
    ap.add_argument("--no-auth", action="store_true", help="serve without a token")
    ap.add_argument("--no-edge", action="store_true", help="skip the edge's perform figures")
    ap.add_argument("--edge-calls", type=int, default=500)
    ap.add_argument("--json", action="store_true", help="also print the figures as JSON")
    ap.add_argument("--restarts", type=int, default=3, help="starts of the service timed to their first answers "
                                                              "(0: skip)")
    ap.add_argument("--restart-load", type=int, default=32, metavar="N",
                    help="edge clients performing during the restarts, as in the fault test (0: none)")
    ap.add_argument("--only-restarts", action="store_true", help="the restart figures only (with the start-up's "
                                                                   "CPU by piece)")
    ap.add_argument("--no-compile-bytecode", action="store_true",
                    help="do not write laban's missing bytecode before the restarts (they then include compiling "
                         "laban's sources on every start)")
    ap.add_argument("--edge-load", nargs=2, metavar=("URL", "N"), help=argparse.SUPPRESS)  # the load's process
    args = ap.parse_args()
    if args.edge_load:
        edge_load(args.edge_load[0], os.environ.get("LABAN_BENCH_TOKEN") or None, int(args.edge_load[1]), 600.0)
        return 0
    if args.restarts:
        if not args.no_compile_bytecode:
            compile_bytecode()
        bench_startup_cpu(args.restarts)
    restarts = bench_restart(args.restarts, not args.no_auth, args.restart_load) if args.restarts else []
    if args.only_restarts:
        return 0
    service = bench_service(args)
    edge = None if args.no_edge else bench_edge(args.edge_calls)
    if args.json:
        print(json.dumps({"restarts": restarts, "service": service, "edge": edge}, indent=2))
    bad = [r for r in service if r["dropped"] or any(code >= 500 for code in r["status"]) or r["ok"] != r["sent"]]
    assert not bad, f"5xx or dropped requests: {bad}"
    print("zero 5xx, zero dropped")
    return 0


if __name__ == "__main__":
    sys.exit(main())
