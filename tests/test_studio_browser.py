"""laban studio in a real headless browser: Debian's chromium driven by Playwright (the
system browser, never a downloaded one), against the service on loopback with a workspace.

Type a broken score: the error appears at its line; fix it: the robot moves (joint values
read back from the page change over time); switch robot; save (the file on disk changes,
atomically, only on request); a reload keeps unsaved changes; a screenshot is kept as a
test artifact (out/test-artifacts/studio.png) and checked to be non-blank."""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import pytest

import playwright.sync_api as playwright  # the dev extra installs playwright
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed (.ci/run installs it)")

ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = ROOT / "out" / "test-artifacts"
ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-gpu-sandbox"]

GOOD = """score wave_test {
  concept hello
  timing ms
  start { head: forward middle, right_arm: place low, left_arm: place low }

  pose 600 { right_arm: right high, right_forearm: place high }
  pose 600 { right_arm: right middle, right_forearm: right high }
  pose 600 { right_arm: place low, right_forearm: place low }
}
"""


@pytest.fixture(scope="module")
def service(tmp_path_factory):
    from laban.backends.runtime.local_service import serve_in_thread
    from laban.backends.runtime.server import ServiceConfig, create_app

    ws = tmp_path_factory.mktemp("workspace")
    (ws / "wave_test.lab").write_text(GOOD, encoding="utf-8")
    with serve_in_thread(create_app(ServiceConfig(workspace=str(ws)))) as url:
        yield url, ws


@pytest.fixture(scope="module")
def browser():
    with playwright.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


@pytest.fixture(scope="module")
def page(service, browser):
    pg = browser.new_page(viewport={"width": 1280, "height": 860})
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(f"{service[0]}/studio/?robot=pepper&file=wave_test.lab")
    pg.wait_for_function("window.studio && Number(document.body.dataset.compiles || 0) >= 1", timeout=60000)
    pg.errors = errors  # type: ignore[attr-defined]
    yield pg
    pg.close()


def _type_score(pg, text: str) -> None:
    pg.fill("#source", text)
    pg.dispatch_event("#source", "input")


def _joints_change(pg) -> bool:
    """The joint values the page shows move within a few frames (a slow software GL may
    draw only a few frames a second)."""
    pg.evaluate("window.__q0 = window.studio.jointValues()")
    try:
        pg.wait_for_function("(() => { const a = window.__q0, b = window.studio.jointValues();"
                             " return a.length > 0 && b.length === a.length && a.some((x, i) => Math.abs(x - b[i]) > 1e-3); })()",
                             timeout=30000)
    except playwright.TimeoutError:
        return False
    return True


def test_a_broken_score_shows_its_error_at_its_line(page):
    lint0 = int(page.evaluate("document.body.dataset.lint"))
    _type_score(page, GOOD.replace("right_arm: right middle", "right_arm: rihgt middle"))
    page.wait_for_function(f"Number(document.body.dataset.lint) > {lint0}", timeout=20000)
    item = page.locator("#lint-list li.error").first
    item.wait_for(timeout=10000)
    assert item.get_attribute("data-line") == "7" and "LAB-E008" in item.text_content()
    assert page.locator('#gutter span.err[data-line="7"]').count() == 1
    marked = page.locator("#backdrop mark.error").first.text_content()
    assert marked == "rihgt"  # underlined exactly where the mistake is


def test_fixing_it_makes_the_robot_move(page):
    n0 = int(page.evaluate("document.body.dataset.compiles"))
    _type_score(page, GOOD)
    page.wait_for_function(f"Number(document.body.dataset.compiles) > {n0}", timeout=30000)
    assert page.locator("#lint-list li.error").count() == 0
    page.evaluate("window.studio.player.seek(0); window.studio.player.playing = true")
    assert _joints_change(page)
    assert page.locator("#staff svg g.symbol").count() >= 6  # the staff of the score, symbols by source position


def test_switching_robot_recompiles_the_same_score(page):
    n0 = int(page.evaluate("document.body.dataset.compiles"))
    page.select_option("#robot-select", "nao")
    page.wait_for_function(f"document.body.dataset.robot === 'nao' && Number(document.body.dataset.compiles) > {n0}",
                           timeout=60000)
    joints = page.evaluate("window.studio.state.traj.joints")
    assert "LHand" in joints and "HipRoll" not in joints  # NAO's joints, not Pepper's
    page.evaluate("window.studio.player.seek(0); window.studio.player.playing = true")
    assert _joints_change(page)


def test_save_writes_the_file_only_on_request_and_drafts_survive_a_reload(page, service):
    url, ws = service
    path = ws / "wave_test.lab"
    edited = GOOD.replace("pose 600 { right_arm: place low", "pose 700 { right_arm: place low")
    _type_score(page, edited)
    time.sleep(0.3)
    assert path.read_text(encoding="utf-8") == GOOD  # typing never writes the file
    page.reload()
    page.wait_for_function("window.studio && Number(document.body.dataset.compiles || 0) >= 1", timeout=60000)
    assert page.input_value("#source") == edited  # the unsaved change came back from the browser's storage
    assert "restored unsaved changes" in page.text_content("#notice")
    page.click("#save")
    page.wait_for_function("document.getElementById('status').textContent.startsWith('saved')", timeout=10000)
    assert path.read_text(encoding="utf-8") == edited
    assert not list(ws.glob(".*.tmp"))  # the atomic write left no temporary file


def test_screenshot_is_kept_and_not_blank(page):
    import numpy as np
    from PIL import Image

    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    out = ARTIFACTS / "studio.png"
    page.wait_for_timeout(300)
    page.screenshot(path=str(out))
    img = np.asarray(Image.open(out).convert("RGB")).astype(int)
    assert img.std() > 20  # not one colour
    canvas = page.locator("#viewport canvas").screenshot()
    view = np.asarray(Image.open(__import__("io").BytesIO(canvas)).convert("RGB")).astype(int)
    assert (np.abs(view - view[0, 0]).sum(axis=2) > 60).mean() > 0.02  # the robot is drawn on the background
    assert not page.errors  # type: ignore[attr-defined]


def test_a_sentence_is_performed_with_its_speech(page):
    from laban.backends.runtime import espeak

    n0 = int(page.evaluate("document.body.dataset.compiles"))
    page.fill("#sentence", "Would you like some coffee?")
    page.click("#say-form button")
    page.wait_for_function(f"Number(document.body.dataset.compiles) > {n0}", timeout=60000)
    explain = page.text_content("#explain")
    assert "concept" in explain and "gesture" in explain
    assert "score " in page.input_value("#source")  # the chosen gesture's score is in the editor
    if espeak.available():
        page.wait_for_function("window.studio.player.audio && window.studio.player.audio.el.src.startsWith('data:audio/wav')",
                               timeout=30000)
        start = page.evaluate("window.studio.player.audio.start")
        assert start >= 0 and page.evaluate("window.studio.player.duration") >= start
    assert _joints_change(page)


def test_with_a_token_the_page_asks_for_it_once(tmp_path, browser):
    """`laban studio --token-file F`: the pages load without it, every API call needs it; the
    page asks once (a prompt) and sends `Authorization: Bearer` from then on."""
    from laban.backends.runtime.local_service import serve_in_thread
    from laban.backends.runtime.server import ServiceConfig, create_app

    token = "studio-test-token-0123456789"
    (tmp_path / "wave_test.lab").write_text(GOOD, encoding="utf-8")
    asked = []
    with serve_in_thread(create_app(ServiceConfig(workspace=str(tmp_path), token=token))) as url:
        pg = browser.new_page()

        def answer(dialog):
            asked.append(dialog.message)
            dialog.accept(token)

        pg.on("dialog", answer)
        pg.goto(f"{url}/studio/?robot=pepper&file=wave_test.lab")
        pg.wait_for_function("window.studio && Number(document.body.dataset.compiles || 0) >= 1", timeout=60000)
        assert len(asked) == 1 and "token" in asked[0]
        pg.close()
