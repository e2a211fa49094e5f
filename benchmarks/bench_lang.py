"""Front-end speed: parse + lower + format of the whole bundled library, in-process,
and `laban fmt --check stdlib_gestures` as a fresh process.

Targets (issue 2): library in-process < 100 ms; fresh fmt --check < 0.5 s.
Run: python benchmarks/bench_lang.py
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

from laban.compiler.pipeline import build
from laban.lang.formatter import format_document
from laban.lang.parser import parse
from laban.stdlib_gestures import LIBRARY_DIR


def main() -> None:
    files = sorted(LIBRARY_DIR.glob("*.lab"))
    texts = [(str(f), f.read_text()) for f in files]
    n_scores = sum(t.count("\nscore ") + t.startswith("score ") for _, t in texts)
    n_bytes = sum(len(t) for _, t in texts)

    def once() -> None:
        for name, text in texts:
            doc = parse(text, name)
            for s in doc.scores:
                build(doc, s.name, seed=0, library=None)
            format_document(doc)

    once()  # warm (grammar load, imports)
    runs = []
    for _ in range(10):
        t0 = time.perf_counter()
        once()
        runs.append(time.perf_counter() - t0)
    med = statistics.median(runs)
    print(f"library: {len(files)} files, {n_scores} scores, {n_bytes / 1024:.0f} KiB")
    print(f"parse+lower+passes+fmt, in-process warm: median {med * 1000:.1f} ms, best {min(runs) * 1000:.1f} ms "
          f"({n_scores / med:.0f} scores/s, {n_bytes / med / 1e6:.2f} MB/s)  target < 100 ms")

    cli = [sys.executable, "-m", "laban.cli", "fmt", "--check", str(LIBRARY_DIR)]
    walls = []
    for _ in range(5):
        t0 = time.perf_counter()
        subprocess.run(cli, check=True, capture_output=True)
        walls.append(time.perf_counter() - t0)
    print(f"fresh process `laban fmt --check stdlib_gestures`: median {statistics.median(walls):.3f} s, "
          f"best {min(walls):.3f} s  target < 0.5 s")


if __name__ == "__main__":
    main()
