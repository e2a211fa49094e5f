"""laban studio in headless Chromium (Debian's, through Playwright): the figures of issue 19.

    python benchmarks/bench_studio.py [--runs 10]

- keystroke to diagnostics on screen, 100-line score (target <= 150 ms): from the input
  event to the lint list and underline drawn, measured in the page (performance.now);
- edit to the robot moving, a library gesture on Pepper (target <= 300 ms): from the edit
  to the first frame whose joint values come from the new compile;
- playback frame rate with Pepper (target >= 30 fps; requestAnimationFrame frames counted
  over 3 s).

The service runs in-process on loopback. Software GL (SwiftShader): the frame rate is the
CPU's, and on a loaded machine every figure is inflated; say so when reporting."""

from __future__ import annotations

import argparse
import shutil
import statistics
import tempfile
from pathlib import Path

ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run"]


def long_score(lines: int = 100) -> str:
    body = []
    dirs = ["forward high", "right middle", "place low", "right_forward high", "forward middle"]
    while len(body) < lines - 6:
        body.append(f"  pose 300 {{ right_arm: {dirs[len(body) % 5]}, head: forward middle }}")
    return "score long_one {\n  concept hello\n  timing ms\n  start { right_arm: place low }\n\n" + "\n".join(body) + "\n}\n"


LINT_JS = """async (text) => {
  const n = Number(document.body.dataset.lint || 0), t0 = performance.now();
  const src = document.getElementById('source');
  src.value = text; src.dispatchEvent(new Event('input'));
  while (Number(document.body.dataset.lint || 0) <= n) await new Promise(requestAnimationFrame);
  return performance.now() - t0;
}"""

MOVE_JS = """async (text) => {
  const n = Number(document.body.dataset.compiles || 0), t0 = performance.now();
  const src = document.getElementById('source');
  src.value = text; src.dispatchEvent(new Event('input'));
  while (Number(document.body.dataset.compiles || 0) <= n) await new Promise(requestAnimationFrame);
  await new Promise(requestAnimationFrame);  // the first frame posed from the new trajectory
  return performance.now() - t0;
}"""


def main() -> None:
    from playwright.sync_api import sync_playwright

    from laban.backends.runtime.local_service import serve_in_thread
    from laban.backends.runtime.server import ServiceConfig, create_app

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=10)
    a = ap.parse_args()
    ws = Path(tempfile.mkdtemp())
    score = long_score()
    (ws / "long.lab").write_text(score, encoding="utf-8")
    chromium = shutil.which("chromium")
    with serve_in_thread(create_app(ServiceConfig(workspace=str(ws)))) as url, sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium, args=ARGS)
        pg = b.new_page(viewport={"width": 1280, "height": 860})
        pg.goto(f"{url}/studio/?robot=pepper&file=long.lab")
        pg.wait_for_function("window.studio && Number(document.body.dataset.compiles || 0) >= 1", timeout=120000)
        lint = []
        for i in range(a.runs):  # an error that moves: every keystroke changes the diagnostics
            broken = score.replace("forward high", "forwrd high" if i % 2 else "froward high", 1)
            lint.append(pg.evaluate(LINT_JS, broken))
        print(f"keystroke -> diagnostics on screen, {score.count(chr(10))}-line score: median {statistics.median(lint):.0f} ms, "
              f"max {max(lint):.0f} ms over {a.runs} (target <= 150 ms)")
        src = Path(__file__).resolve().parents[1] / "stdlib_gestures" / "hello.lab"
        lab = src.read_text(encoding="utf-8")
        pg.evaluate(MOVE_JS, lab)
        move = []
        for i in range(a.runs):  # a real edit each time: another duration of the first pose
            move.append(pg.evaluate(MOVE_JS, lab.replace("pose 500", f"pose {510 + 10 * i}", 1)))
        print(f"edit -> robot moving, library gesture hello on pepper: median {statistics.median(move):.0f} ms, "
              f"max {max(move):.0f} ms over {a.runs} (target <= 300 ms)")
        pg.evaluate("window.studio.player.playing = true")
        pg.wait_for_timeout(3500)
        print(f"playback: {pg.evaluate('window.studio.fps'):.1f} fps with pepper, 1280x860 page, SwiftShader (target >= 30)")
        b.close()


if __name__ == "__main__":
    main()
