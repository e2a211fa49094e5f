"""laban studio in headless Chromium (Debian's, through Playwright): the figures of issue 19.

    python benchmarks/bench_studio.py [--runs 10]

Each figure is what a user sees, measured in the page (performance.now) and in Chromium's own
trace:
- keystroke to diagnostics on screen, 100-line score (target <= 150 ms): from the input event
  to the end of the first frame painted with the new diagnostics (the lint list, the underline,
  the gutter mark);
- edit to the robot moving, a library gesture on Pepper (target <= 300 ms): from the edit to
  the end of the first WebGL draw posed from the new compile's joint values;
- playback frame rate with Pepper (target >= 30 fps): over 3 s of playback, the smaller of
  the WebGL frames the page drew and the frames Chromium's display compositor swapped
  (its trace: a frame that is drawn but never reaches the screen does not count).

The service runs in-process on loopback. Software GL (SwiftShader, the lead's flags below):
page compositing and WebGL both run on the CPU, so on a loaded machine every figure is
inflated; the load average is printed with each figure."""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import tempfile
from pathlib import Path

COMMON = ["--no-sandbox", "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run"]
# Two software set-ups (this machine has no GPU):
# - "default": what Chromium does by itself without a GPU (chrome://gpu: compositing and raster
#   "Software only", WebGL on SwiftShader) -- what a user of this machine's Chromium sees;
# - "swiftshader-gpu": SwiftShader taken as a GPU (--use-angle=swiftshader): the page's
#   compositing and raster also go through the software GL, as the previous benchmark ran.
SETUPS = {"default": COMMON + ["--enable-unsafe-swiftshader"],
          "swiftshader-gpu": COMMON + ["--use-angle=swiftshader", "--enable-unsafe-swiftshader"]}
ARGS = SETUPS["swiftshader-gpu"]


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
  // this frame paints the new diagnostics: a task queued from its callback runs after the paint
  await new Promise((r) => setTimeout(r, 0));
  return performance.now() - t0;
}"""

MOVE_JS = """async (text) => {
  const s = window.studio.state, n = s.compiles, t0 = performance.now();
  const src = document.getElementById('source');
  src.value = text; src.dispatchEvent(new Event('input'));
  while (!(s.compiles > n && s.drawnTraj === s.traj && s.firstFrameAt > s.compiledAt))
    await new Promise(requestAnimationFrame);
  return s.firstFrameAt - t0;  // the end of the first draw posed from the new trajectory
}"""


def load() -> str:
    return f"load {os.getloadavg()[0]:.1f}"


CEILING_PAGE = """<!doctype html><body style="margin:0;font:13px sans-serif"><span id="x"></span><script>
window.frames_ = 0; const x = document.getElementById('x');
const f = () => { x.textContent = String(window.frames_++ % 10); requestAnimationFrame(f); }; requestAnimationFrame(f);
</script></body>"""


def frame_rates(b, pg, counter: str, seconds: float = 3.0) -> tuple[float, float]:
    """(frames the page drew per second, as counted by the JS expression ``counter``; frames
    the display compositor swapped per second) over ``seconds``."""
    pg.wait_for_timeout(1000)
    b.start_tracing(page=pg, categories=["viz", "__metadata"])
    pg.wait_for_timeout(200)
    f0, c0 = pg.evaluate(f"[{counter}, performance.now()]")
    pg.wait_for_timeout(int(seconds * 1000))
    f1, c1 = pg.evaluate(f"[{counter}, performance.now()]")
    trace = b.stop_tracing()
    drawn = (f1 - f0) * 1000 / (c1 - c0)
    events = json.loads(trace)
    events = events["traceEvents"] if isinstance(events, dict) else events
    swaps: list[float] = []
    for name in ("SkiaOutputSurfaceImplOnGpu::SwapBuffers", "Display::DrawAndSwap"):  # GL output, then any output
        swaps = swaps or sorted(e["ts"] for e in events if e.get("name") == name and e.get("ph") in ("X", "B"))
    # the trace clock is not the page's: the rate over the swaps the trace saw
    if len(swaps) < 2:
        return drawn, 0.0
    span = (swaps[-1] - swaps[0]) / 1e6
    return drawn, (len(swaps) - 1) / span if span > 0 else 0.0


def main() -> None:
    from playwright.sync_api import sync_playwright

    from laban.backends.runtime.local_service import serve_in_thread
    from laban.backends.runtime.server import ServiceConfig, create_app

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--setup", choices=[*SETUPS, "both"], default="both", help="Chromium's software set-up (see above)")
    a = ap.parse_args()
    ws = Path(tempfile.mkdtemp())
    score = long_score()
    (ws / "long.lab").write_text(score, encoding="utf-8")
    with serve_in_thread(create_app(ServiceConfig(workspace=str(ws)))) as url, sync_playwright() as p:
        for setup in SETUPS if a.setup == "both" else [a.setup]:
            print(f"-- Chromium {setup}: {' '.join(SETUPS[setup])}")
            measure(p, setup, url, score, a.runs)


def measure(p, setup: str, url: str, score: str, runs: int) -> None:
    b = p.chromium.launch(executable_path=shutil.which("chromium"), args=SETUPS[setup])
    try:
        pg = b.new_page(viewport={"width": 1280, "height": 860})
        pg.goto(f"{url}/studio/?robot=pepper&file=long.lab")
        pg.wait_for_function("window.studio && Number(document.body.dataset.compiles || 0) >= 1", timeout=120000)
        lint, rtt = [], []
        for i in range(runs):  # an error that moves: every keystroke changes the diagnostics
            broken = score.replace("forward high", "forwrd high" if i % 2 else "froward high", 1)
            lint.append(pg.evaluate(LINT_JS, broken))
            rtt.append(pg.evaluate("window.studio.state.lintMs"))
        print(f"keystroke -> diagnostics on screen, {score.count(chr(10))}-line score: median {statistics.median(lint):.0f} ms, "
              f"max {max(lint):.0f} ms over {runs} (target <= 150 ms; of which the /v1/lint round trip: median "
              f"{statistics.median(rtt):.0f} ms; {load()})")
        lab = (Path(__file__).resolve().parents[1] / "stdlib_gestures" / "hello.lab").read_text(encoding="utf-8")
        pg.evaluate(MOVE_JS, lab)
        move, rtt = [], []
        for i in range(runs):  # a real edit each time: another duration of the first pose
            move.append(pg.evaluate(MOVE_JS, lab.replace("pose 500", f"pose {510 + 10 * i}", 1)))
            rtt.append(pg.evaluate("window.studio.state.compileMs"))
        print(f"edit -> robot moving, library gesture hello on pepper: median {statistics.median(move):.0f} ms, "
              f"max {max(move):.0f} ms over {runs} (target <= 300 ms; of which the /v1/compile round trip: median "
              f"{statistics.median(rtt):.0f} ms; {load()})")
        w, h = pg.evaluate("[window.studio.view.renderer.domElement.width, window.studio.view.renderer.domElement.height]")
        pg.evaluate("window.studio.player.loop = true; window.studio.player.playing = true")
        drawn, swapped = frame_rates(b, pg, "window.studio.state.frames")
        print(f"playback: {min(drawn, swapped):.1f} fps with pepper (WebGL frames drawn {drawn:.1f}/s, "
              f"frames swapped {swapped:.1f}/s), 1280x860 page, {w}x{h} canvas (target >= 30; {load()})")
        pg.close()
        # what this Chromium can show at all here: a 1280x860 page changing one character a frame
        blank = b.new_page(viewport={"width": 1280, "height": 860})
        blank.set_content(CEILING_PAGE)
        drawn, swapped = frame_rates(b, blank, "window.frames_")
        print(f"  (this set-up's ceiling: a blank 1280x860 page changing one character a frame runs at "
              f"{min(drawn, swapped):.1f} fps; {load()})")
    finally:
        b.close()


if __name__ == "__main__":
    main()
