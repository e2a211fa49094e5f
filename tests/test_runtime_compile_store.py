"""The service's compiled answers on disk (runtime.compile_store): keyed by the request
and a fingerprint of laban's files and the installed distributions, so any change misses;
a restarted service answers a stored compile without compiling, byte for byte what a
fresh compile answers; bounded; a damaged entry is a miss."""

from __future__ import annotations

import os
import warnings
from concurrent.futures import ThreadPoolExecutor

import pytest

import fastapi  # noqa: F401  # the dev extra: a hard dependency of the suite

from laban.backends.runtime.compile_store import CompileStore, code_fingerprint

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient


def _tree(root):
    (root / "sub").mkdir(parents=True)
    (root / "tests").mkdir()
    (root / "__pycache__").mkdir()
    (root / "a.py").write_text("x = 1\n")
    (root / "sub" / "robot.toml").write_text("name = 'r'\n")
    (root / "tests" / "test_a.py").write_text("def test(): pass\n")
    (root / "site").mkdir()
    (root / "site" / "placo-0.9.dist-info").mkdir()


def test_the_fingerprint_sees_every_file_a_compile_reads_and_every_version(tmp_path):
    root = tmp_path / "pkg"
    _tree(root)
    paths = [str(root / "site")]
    fp = code_fingerprint(root, paths)
    assert code_fingerprint(root, paths) == fp
    (root / "tests" / "test_a.py").write_text("def test(): assert 0\n")  # never read by a compile
    (root / "__pycache__" / "a.cpython-311.pyc").write_bytes(b"\0")
    assert code_fingerprint(root, paths) == fp
    (root / "sub" / "robot.toml").write_text("name = 'r2'\n")  # a robot's data
    fp2 = code_fingerprint(root, paths)
    assert fp2 != fp
    (root / "sub" / "new.lab").write_text("score s {}\n")  # a file added
    fp3 = code_fingerprint(root, paths)
    assert fp3 != fp2
    os.rename(root / "site" / "placo-0.9.dist-info", root / "site" / "placo-0.10.dist-info")  # a dependency upgraded
    assert code_fingerprint(root, paths) != fp3


def test_round_trip_misses_on_another_fingerprint_and_prunes_the_least_recent(tmp_path):
    store = CompileStore(tmp_path / "s", max_entries=3, fingerprint="a")
    for i in range(5):
        store.put(("g", i), (b"body%d" % i, "application/json"))
    assert store.get(("g", 4)) == (b"body4", "application/json")
    assert CompileStore(tmp_path / "s", fingerprint="b").get(("g", 4)) is None  # other code: a miss
    os.utime(store.root / store.key(("g", 0)), (1, 1))  # the oldest
    store.get(("g", 1))  # used: kept
    assert store.prune() == 2
    assert store.get(("g", 0)) is None and store.get(("g", 1)) is not None
    assert len(os.listdir(store.root)) == 3


def test_a_damaged_entry_is_a_miss_and_an_unwritable_folder_keeps_nothing(tmp_path):
    store = CompileStore(tmp_path / "s", fingerprint="a")
    store.put(("g",), (b"x", "text/csv"))
    (store.root / store.key(("g",))).write_bytes(b"no newline")
    assert store.get(("g",)) is None
    (tmp_path / "file").write_text("a file where the folder should be")
    ro = CompileStore(tmp_path / "file" / "s", fingerprint="a")
    ro.put(("g",), (b"x", "text/csv"))  # no exception
    assert ro.get(("g",)) is None


class _NoCompiles(ThreadPoolExecutor):
    """A compile executor that refuses work: what answers must come from the store."""

    def submit(self, *a, **k):
        raise AssertionError("compiled, though the answer was stored")


def test_a_restarted_service_answers_a_stored_compile_without_compiling(tmp_path):
    from laban.backends.runtime.compile_worker import compile_job
    from laban.backends.runtime.server import ServiceConfig, create_app

    config = ServiceConfig(compile_cache=str(tmp_path / "compiled"))
    req = {"gesture": "hello4", "robot": "pepper", "format": "naoqi"}
    with TestClient(create_app(config)) as c:
        first = c.post("/v1/compile", json=req)
        assert first.status_code == 200
        assert c.get("/healthz").json()["compiler"] == "ready"  # a thread: nothing to warm
    import time

    for _ in range(250):  # the entry is written on a thread after the answer
        if [n for n in os.listdir(tmp_path / "compiled") if not n.startswith(".")]:
            break
        time.sleep(0.02)
    app = create_app(config, pool=_NoCompiles(1))
    with TestClient(app, raise_server_exceptions=False) as c:
        store = app.api.state.service.store
        hits = store.hits  # the engine's first sentence's score may be a hit too
        again = c.post("/v1/compile", json=req)
        assert again.status_code == 200 and again.content == first.content
        assert store.hits == hits + 1
        other = c.post("/v1/compile", json={**req, "seed": 1})  # not stored: must compile
        assert other.status_code == 500 and other.json()["error"]["code"] == "RUN-E500"
    fresh, media = compile_job(None, "hello4", "pepper", "naoqi", 0, 50.0, None)
    assert (fresh, media) == (again.content, "application/json")  # the store answers what a compile does


def test_laban_serve_options():
    from laban.cli import main

    with pytest.raises(SystemExit) as e:
        main(["serve", "--help"])
    assert e.value.code == 0
    assert main(["serve", "--no-compile-cache", "--compile-cache", "x", "--port", "1"]) == 2


def test_a_gesture_score_comes_from_the_store_after_a_restart(tmp_path, monkeypatch):
    """/v1/gesture's score fragments are kept with the compiles: a restarted service's
    first gesture neither parses the library's score nor imports the language's parser
    for it, and answers byte for byte what a service without the store answers."""
    from laban.backends.runtime.service import Service, ServiceConfig

    text = "Thank you very much"
    body = Service(ServiceConfig(compile_cache=str(tmp_path))).gesture_body(text, None)
    assert body == Service(ServiceConfig()).gesture_body(text, None)  # no store: what a service answers
    again = Service(ServiceConfig(compile_cache=str(tmp_path)))

    def no_parse(*a, **k):
        raise AssertionError("parsed the score, though it was stored")

    monkeypatch.setattr(again.library, "get", no_parse)  # (the library is shared: after the others)
    assert again.gesture_body(text, None) == body
    assert again.store.hits == 1
