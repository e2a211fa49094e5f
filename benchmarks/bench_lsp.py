"""`laban lsp` latency, measured from the outside: a real server process over stdio,
driven by a minimal JSON-RPC client (no pygls on the client side).

Prints
  1. server start to first diagnostics: from spawning `laban lsp` to receiving
     textDocument/publishDiagnostics for a 200-line score opened right after
     `initialize` (target <= 1 s);
  2. change to diagnostics: from sending one textDocument/didChange (an incremental edit
     of one duration in that score) to receiving the diagnostics of that version
     (target <= 50 ms).
Each as the minimum over runs of the per-run median (wall clock), and the server's own
CPU time for the same span (from /proc: what the figure would be on an idle core).

The server runs as an installed package does: Python may keep bytecode (a
``PYTHONDONTWRITEBYTECODE`` in the caller's environment is removed for the server, since
pip writes ``.pyc`` files at install time), and one untimed start before the timed ones
fills the caches a first start leaves behind (the ``.pyc`` files and
:mod:`laban.lsp.codecache`'s file). ``--cold`` times the very first start as well.

    python benchmarks/bench_lsp.py [--runs 3] [--changes 20] [--cpu N]

--cpu pins the server to one core with taskset. On a shared machine say "under load".
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import random
import shutil
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT.parent) not in sys.path and (ROOT.parent / "laban").exists():
    sys.path.insert(0, str(ROOT.parent))

from laban.lang.directions import WELL_DEFINED_DIRECTIONS  # noqa: E402


def score_200_lines(seed: int = 0) -> str:
    """A realistic 200-line score: header, a phrase, a repeat, key poses on 1-3 columns."""
    r = random.Random(seed)
    dirs = [str(d) for d in WELL_DEFINED_DIRECTIONS]
    cols = ["head", "right_arm", "right_forearm", "left_arm", "left_forearm"]
    lines = ["score bench {", "  concept hello", '  words "hello", "hi"', "  timing ms",
             "  start { head: forward middle, right_arm: place low, left_arm: place low }", "",
             "  phrase wave {"]
    lines += [f"    pose {r.choice((300, 400, 500))} {{ right_arm: {r.choice(dirs)}, right_forearm: {r.choice(dirs)} }}"
              for _ in range(20)]
    lines += ["  }", "", "  repeat 2 {"] + [f"    pose 400 {{ left_arm: {r.choice(dirs)} }}" for _ in range(20)] + ["  }"]
    while len(lines) < 198:
        cs = r.sample(cols, r.randint(1, 3))
        lines.append(f"  pose {r.choice((300, 400, 500, 600))} {{ " + ", ".join(f"{c}: {r.choice(dirs)}" for c in cs) + " }")
    lines += ["  play wave", "}"]
    return "\n".join(lines) + "\n"


class Client:
    def __init__(self, cmd: list[str]):
        self.t_spawn = time.perf_counter()
        env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                     env=env)
        self.inbox: queue.Queue = queue.Queue()
        self.next_id = 0
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        out = self.proc.stdout
        assert out is not None
        while True:
            length = None
            while True:
                line = out.readline()
                if not line:
                    return
                if line in (b"\r\n", b"\n"):
                    break
                if line.lower().startswith(b"content-length:"):
                    length = int(line.split(b":")[1])
            body = out.read(length or 0)
            self.inbox.put((time.perf_counter(), json.loads(body)))

    def send(self, method: str, params, *, request: bool = False) -> int | None:
        msg = {"jsonrpc": "2.0", "method": method, "params": params}
        rid = None
        if request:
            self.next_id += 1
            rid = msg["id"] = self.next_id
        data = json.dumps(msg).encode()
        assert self.proc.stdin is not None
        self.proc.stdin.write(b"Content-Length: %d\r\n\r\n" % len(data) + data)
        self.proc.stdin.flush()
        return rid

    def wait(self, pred, timeout: float = 60.0):
        end = time.perf_counter() + timeout
        while True:
            t, msg = self.inbox.get(timeout=max(0.01, end - time.perf_counter()))
            if pred(msg):
                return t, msg

    def cpu(self) -> float:
        """utime + stime of the server [s] (Linux /proc)."""
        fields = Path(f"/proc/{self.proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")

    def close(self) -> None:
        try:
            rid = self.send("shutdown", None, request=True)
            self.wait(lambda m: m.get("id") == rid, timeout=10)
            self.send("exit", None)
            self.proc.wait(timeout=10)
        except Exception:
            self.proc.kill()


def one_run(cmd: list[str], text: str, n_changes: int) -> tuple[float, float, list[float], list[float]]:
    c = Client(cmd)
    uri = "file:///tmp/bench_lsp_score.lab"
    try:
        rid = c.send("initialize", {"processId": os.getpid(), "rootUri": None, "capabilities": {}}, request=True)
        c.wait(lambda m: m.get("id") == rid)
        c.send("initialized", {})
        c.send("textDocument/didOpen", {"textDocument": {"uri": uri, "languageId": "laban", "version": 1, "text": text}})
        is_diag = lambda v: (lambda m: m.get("method") == "textDocument/publishDiagnostics"  # noqa: E731
                             and m["params"]["uri"] == uri and m["params"].get("version") == v)
        t_first, _ = c.wait(is_diag(1))
        start_wall, start_cpu = t_first - c.t_spawn, c.cpu()
        lines = text.splitlines()
        row = next(i for i, ln in enumerate(lines) if ln.startswith("  pose "))
        walls, cpus = [], []
        for k in range(n_changes):
            time.sleep(0.05)  # a keystroke, not a flood: each change is measured alone
            new = "350" if k % 2 == 0 else "300"
            old_len = len(lines[row].split()[1])
            edit = {"range": {"start": {"line": row, "character": 7}, "end": {"line": row, "character": 7 + old_len}},
                    "text": new}
            lines[row] = lines[row][:7] + new + lines[row][7 + old_len:]
            cpu0 = c.cpu()
            t0 = time.perf_counter()
            c.send("textDocument/didChange", {"textDocument": {"uri": uri, "version": k + 2}, "contentChanges": [edit]})
            t1, _ = c.wait(is_diag(k + 2))
            walls.append(t1 - t0)
            cpus.append(c.cpu() - cpu0)
        return start_wall, start_cpu, walls, cpus
    finally:
        c.close()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--changes", type=int, default=20)
    ap.add_argument("--cpu", type=int, default=None, help="pin the server to this core (taskset)")
    ap.add_argument("--cold", action="store_true", help="no untimed first start (time the caches' filling too)")
    args = ap.parse_args()
    cmd = [sys.executable, "-m", "laban.cli", "lsp"]
    if args.cpu is not None and shutil.which("taskset"):
        cmd = ["taskset", "-c", str(args.cpu), *cmd]
    text = score_200_lines()
    assert len(text.splitlines()) == 200
    starts, start_cpus, med_change, med_change_cpu, p95 = [], [], [], [], []
    if not args.cold:
        one_run(cmd, text, 1)  # what an installed package has after its first start
    for _ in range(args.runs):
        sw, sc, walls, cpus = one_run(cmd, text, args.changes)
        starts.append(sw)
        start_cpus.append(sc)
        med_change.append(statistics.median(walls))
        med_change_cpu.append(statistics.median(cpus))
        p95.append(sorted(walls)[max(0, int(len(walls) * 0.95) - 1)])
    load = os.getloadavg()[0]
    print(f"laban lsp, 200-line score, {args.runs} runs x {args.changes} changes "
          f"(load average {load:.1f} on {os.cpu_count()} cores: under load)")
    print(f"server start to first diagnostics: {min(starts):.2f} s (server CPU {min(start_cpus):.2f} s)   target <= 1 s")
    print(f"change to diagnostics: median {min(med_change) * 1000:.0f} ms, p95 {min(p95) * 1000:.0f} ms "
          f"(server CPU per change {min(med_change_cpu) * 1000:.0f} ms)   target <= 50 ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
