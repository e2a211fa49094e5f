"""Size limits for scores from the network (the service and the edge), and concurrent
use of one EdgeRuntime (the /v1/say server performs from several threads)."""

from __future__ import annotations

import threading

import pytest

from laban.backends.runtime.limits import MAX_SYMBOLS, check_score, check_source, expanded_symbols
from laban.lang.errors import LabanError
from laban.lang.parser import parse

P = "phrase w { pose 1 { left_arm: left high, right_arm: right high } }\n"

SIZES = [
    ("score x { pose 1 { left_arm: left high } }", 1),
    ("score x {\n" + P + "repeat 10 { play w }\n}", 20),
    ("score x {\n" + P + "phrase v { repeat 10 { play w } }\nrepeat 10 { play v }\n}", 200),
    ("score x {\n" + P + "choose { play w } or { repeat 5 { play w } }\n}", 10),
    ("score x {\n" + P + "mirror { variation jitter 10% { repeat 3 { play w } } }\n}", 6),
    ("score x {\n  staff {\n    head: forward middle 500, hold 500\n    left_arm: left high 1000\n  }\n}", 3),
    ("score x {\n  phrase a { play b }\n  phrase b { play a }\n  play a\n}", 0),  # a cycle: resolve reports it
    ("score x {\n  use wave\n  hold 500\n}", 501),  # a library gesture counts as its bound; a hold as one
    ("score x {\n  repeat 3 { use y }\n}\nscore y { pose 1 { head: forward middle } }", 3),
]


@pytest.mark.parametrize("text,n", SIZES)
def test_expanded_symbols(text, n):
    assert expanded_symbols(parse(text))[0] == n


def test_check_source_refuses_a_bomb_at_its_repeat():
    text = "score x {\n" + P + "phrase v { repeat 1000 { play w } }\n  repeat 1000 { play v }\n}\n"
    with pytest.raises(LabanError) as e:
        check_source(text)
    d = e.value.diagnostics[0]
    assert d.code == "RUN-E020" and (d.span.line, d.span.col) == (4, 3) and str(MAX_SYMBOLS) in d.message


def test_check_score_bounds_duration_and_samples():
    from laban.compiler.pipeline import score_from_source

    long = score_from_source("score x { pose 200000 { left_arm: left high } }")
    with pytest.raises(LabanError, match="RUN-E021"):
        check_score(long)
    ok = score_from_source("score x { pose 100000 { left_arm: left high } }")
    check_score(ok, rate=50)
    with pytest.raises(LabanError, match="RUN-E022"):
        check_score(ok, rate=1000)


def test_one_runtime_from_many_threads():
    from laban.backends.runtime import EdgeRuntime
    from laban.backends.trajectory import check_limits

    rt = EdgeRuntime("pepper", warm=False)
    texts = ["Hello, nice to meet you", "Thank you very much", "I don't like that", "Let's go over there",
             "I cannot do that", "Come here please"] * 3
    out, errors = [], []

    def work(t):
        try:
            out.append(rt.perform(t))
        except Exception as e:  # pragma: no cover - the assertion reports it
            errors.append(e)

    threads = [threading.Thread(target=work, args=(t,)) for t in texts]
    for th in threads:
        th.start()
    for th in threads:
        th.join(60)
    assert not errors and len(out) == len(texts)
    assert all(check_limits(p.trajectory, rt.robot) == [] for p in out)
