"""The one registry of diagnostic codes (lang/codes.toml) covers every code the source emits."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from laban.lang.codes import CODE_RE, families, lookup, registry, render_markdown, render_text

ROOT = Path(__file__).resolve().parents[1]
# A code literal: the string "LAB-E101" (any quote), as the call sites write them.
LITERAL_RE = re.compile(r"""["'](%s)["']""" % CODE_RE.pattern.replace(r"\b", ""))
# A code built at run time from a stem: f"RUN-H{status}".
STEM_RE = re.compile(r"""f["']((?:LAB|ROB|RUN|VER|ENG)-[A-Z])\{""")


def _sources() -> list[Path]:
    skip = {"tests", "benchmarks", "build", ".venv", "docs"}
    return [p for p in sorted(ROOT.rglob("*.py"))
            if not (set(p.relative_to(ROOT).parts[:-1]) & skip) and not any(s.startswith(".") for s in p.relative_to(ROOT).parts)]


def _emitted() -> dict[str, list[str]]:
    found: dict[str, list[str]] = {}
    for p in _sources():
        for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1):
            for m in LITERAL_RE.finditer(line):
                found.setdefault(m.group(1), []).append(f"{p.relative_to(ROOT)}:{i}")
    return found


def test_scan_finds_the_codes_it_should():
    """The scanner itself works: it sees literals we know are emitted (so an empty scan
    cannot pass the next test)."""
    found = _emitted()
    assert {"LAB-E001", "LAB-L008", "ROB-W001", "VER-E105", "ENG-E010", "RUN-E100"} <= set(found)
    assert len(found) > 150


def test_every_emitted_code_is_in_the_registry():
    missing = {c: where for c, where in _emitted().items() if lookup(c) is None}
    assert not missing, "add these codes to lang/codes.toml: " + "; ".join(f"{c} ({w[0]})" for c, w in sorted(missing.items()))


def test_every_code_stem_built_at_run_time_has_a_family():
    stems = {}
    for p in _sources():
        for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1):
            for m in STEM_RE.finditer(line):
                stems.setdefault(m.group(1), f"{p.relative_to(ROOT)}:{i}")
    missing = {s: w for s, w in stems.items() if s not in families()}
    assert not missing, f"add a family entry (e.g. '{next(iter(missing), '')}xxx') to lang/codes.toml: {missing}"


def test_registry_has_no_stale_entries():
    """Every entry is still emitted somewhere (a removed code keeps no orphan entry)."""
    emitted = set(_emitted())
    stems = {m.group(1) for p in _sources() for m in STEM_RE.finditer(p.read_text(encoding="utf-8"))}
    stale = [c for c, i in registry().items() if (c[:-3] not in stems if i.is_family else c not in emitted)]
    assert not stale, f"codes in lang/codes.toml that nothing emits: {stale}"


def test_entries_are_complete():
    for info in registry().values():
        assert info.summary and "\n" not in info.summary, info.code
        assert len(info.explanation) > 20 and info.example.strip(), info.code


def test_local_code_tables_agree_with_the_registry():
    """Modules that keep their own table of codes (rewrite rules, interop, engine) list only
    registered codes; lint rules have the registry's severity."""
    from laban.backends import rewrite
    from laban.lang import lint
    from laban.lang.interop import CODES as INTEROP
    from laban.stdlib_gestures.engine.errors import CODES as ENGINE

    for table in (rewrite.CODES, INTEROP, ENGINE):
        assert set(table) <= set(registry())
    for r in lint.RULES:
        assert registry()[r.code].severity == r.severity.value, r.code


def _language_examples():
    return [(c, i.example) for c, i in registry().items()
            if c.startswith(("LAB-E0", "LAB-E1", "LAB-W1", "LAB-L")) and i.example.lstrip().startswith("score ")]


@pytest.mark.parametrize("code,example", _language_examples())
def test_score_examples_produce_their_code(code, example):
    """An entry's example score, linted, reports that very code (the explanation is true)."""
    from laban.lang.errors import LabanError
    from laban.lang.lint import lint_source

    try:
        codes = [d.code for d in lint_source(example, "example.lab")]
    except LabanError as e:
        codes = [d.code for d in e.diagnostics]
    assert code in codes


def test_examples_are_checked():
    assert len(_language_examples()) >= 45


def test_lookup_and_text():
    assert lookup("lab-l008").code == "LAB-L008"
    assert lookup("RUN-H404").code == "RUN-Hxxx"
    assert lookup("LAB-E999") is None and lookup("nonsense") is None
    text = render_text(lookup("LAB-E101"))
    assert text.startswith("LAB-E101 (error): unknown column name") and "Example:" in text


def test_docs_page_is_current():
    page = ROOT / "docs" / "codes.md"
    assert page.exists(), "docs/codes.md is missing: laban explain --markdown > docs/codes.md"
    assert page.read_text(encoding="utf-8") == render_markdown(), \
        "docs/codes.md is stale: laban explain --markdown > docs/codes.md"


@pytest.mark.parametrize("code", ["LAB-L008", "ROB-W001"])
def test_explain_command(code, capsys):
    from laban.cli import main

    assert main(["explain", code]) == 0
    assert capsys.readouterr().out.startswith(f"{code} (")


def test_explain_unknown_code_is_a_usage_error(capsys):
    from laban.cli import main

    assert main(["explain", "LAB-E999"]) == 2
    err = capsys.readouterr().err
    assert "LAB-E999" in err and "Traceback" not in err


def test_explain_list_and_markdown(capsys):
    from laban.cli import main

    assert main(["explain", "--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == len(registry()) and lines[0].split()[0] in registry()
    assert main(["explain", "--markdown"]) == 0
    assert capsys.readouterr().out == render_markdown()
