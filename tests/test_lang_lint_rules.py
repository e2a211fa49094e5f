"""The lint rules no other test exercised: LAB-L003 (no concept), LAB-L005 (one score
name in two files), LAB-L013 (no timing declared). Each fires on the case it is for, is
silent on the fixed case, and points at the score's name."""

from __future__ import annotations

from laban.lang.lint import lint_files, lint_source

FULL = 'score {name} {{\n  concept greet\n  words "hello"\n  timing ms\n  pose 500 {{ head: left high }}\n}}\n'


def codes(diags, code):
    return [d for d in diags if d.code == code]


def test_l003_missing_concept():
    bad = lint_source('score s {\n  timing ms\n  pose 500 { head: left high }\n}\n', "s.lab", library=None)
    found = codes(bad, "LAB-L003")
    assert len(found) == 1 and (found[0].span.line, found[0].span.col) == (1, 7)
    assert "'s'" in found[0].message
    assert codes(lint_source(FULL.format(name="s"), "s.lab", library=None), "LAB-L003") == []


def test_l013_no_timing():
    bad = lint_source('score t {\n  concept greet\n  words "hi"\n  pose 500 { head: left high }\n}\n', "t.lab",
                      library=None)
    found = codes(bad, "LAB-L013")
    assert len(found) == 1 and found[0].severity.value == "note" and found[0].span.line == 1
    assert codes(lint_source(FULL.format(name="t"), "t.lab", library=None), "LAB-L013") == []


def test_l005_duplicate_name_across_files(tmp_path):
    a, b, c = tmp_path / "a.lab", tmp_path / "b.lab", tmp_path / "c.lab"
    a.write_text(FULL.format(name="twice"))
    b.write_text(FULL.format(name="twice"))
    c.write_text(FULL.format(name="once"))
    res = lint_files([a, b, c])
    for f, other in ((a, "b.lab"), (b, "a.lab")):
        found = codes(res[str(f)], "LAB-L005")
        assert len(found) == 1 and other in found[0].message and found[0].span.line == 1
    assert codes(res[str(c)], "LAB-L005") == []
    # one file alone: no duplicate
    assert codes(lint_files([a])[str(a)], "LAB-L005") == []
    # the rule can be switched off
    assert codes(lint_files([a, b], ignore={"LAB-L005"})[str(a)], "LAB-L005") == []
