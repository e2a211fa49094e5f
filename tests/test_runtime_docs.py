"""`/docs` and `/redoc` from the package's own files: every vendored file and its license
is there and packaged, the pages reference nothing outside the service, and (where
Chromium is installed) both pages render the operations with every other host unreachable."""

from __future__ import annotations

import fnmatch
import re
import shutil
import subprocess
import tomllib
from pathlib import Path

import pytest

import fastapi  # noqa: F401  # the dev extra: a hard dependency of the suite

import warnings  # noqa: E402

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
STATIC = ROOT / "backends" / "runtime" / "static"
FILES = ["swagger-ui/swagger-ui-bundle.js", "swagger-ui/swagger-ui.css", "swagger-ui/favicon-32x32.png",
         "swagger-ui/LICENSE", "swagger-ui/NOTICE", "redoc/redoc.standalone.js", "redoc/LICENSE", "VENDORED.md"]


@pytest.fixture(scope="module")
def app():
    from laban.backends.runtime.server import ServiceConfig, create_app

    return create_app(ServiceConfig())


def test_vendored_files_and_licenses_are_packaged():
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    patterns = data["laban.backends.runtime"]
    for f in FILES:
        assert (STATIC / f).is_file(), f
    for f in STATIC.rglob("*"):
        if f.is_file():
            rel = str(f.relative_to(STATIC.parent))
            assert any(fnmatch.fnmatch(rel, p) for p in patterns), f"{rel} is not matched by package-data"
    assert "Apache License" in (STATIC / "swagger-ui/LICENSE").read_text()
    assert "MIT" in (STATIC / "redoc/LICENSE").read_text()


def test_pages_and_assets_are_local_and_need_no_token(app):
    with TestClient(app) as c:
        for page, asset in (("/docs", "/docs/assets/swagger-ui/swagger-ui-bundle.js"),
                            ("/redoc", "/docs/assets/redoc/redoc.standalone.js")):
            r = c.get(page)
            assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
            refs = re.findall(r'(?:src|href)="([^"]+)"', r.text)
            assert refs and all(u.startswith("/docs/assets/") for u in refs), refs
            assert "http://" not in r.text and "https://" not in r.text
            a = c.get(asset)
            assert a.status_code == 200 and "javascript" in a.headers["content-type"] and len(a.content) > 100_000
        for escape in ("/docs/assets/../server.py", "/docs/assets/%2e%2e/server.py", "/docs/assets/..%2fserver.py"):
            r = c.get(escape)  # nothing but the vendored files leaves the folder
            assert r.status_code == 404 and "import" not in r.text, (escape, r.status_code)


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")


@pytest.mark.skipif(CHROMIUM is None, reason="no Chromium to render the pages")
def test_pages_render_offline(app):
    from laban.backends.runtime.local_service import serve_in_thread

    with serve_in_thread(app, log_level="error") as url:
        for page, marker in (("docs", 'class="opblock-summary-path"'), ("redoc", "choose the gesture for a sentence")):
            # every host but the service's is unresolvable: a CDN reference would leave the page blank
            run = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                                  "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1",
                                  "--virtual-time-budget=10000", "--dump-dom", f"{url}/{page}"],
                                 capture_output=True, text=True, timeout=90)
            assert marker in run.stdout, (page, run.stdout[-2000:], run.stderr[-2000:])
            assert "/v1/compile" in run.stdout
