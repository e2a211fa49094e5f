"""`laban lsp` driven as a real server process over stdio (pytest-lsp)."""

from __future__ import annotations

import asyncio
import subprocess
import sys
from pathlib import Path

import pytest

import pytest_lsp  # the dev extra: a hard dependency of the suite
from lsprotocol import types as T  # noqa: E402
from pytest_lsp import ClientServerConfig, LanguageClient, client_capabilities  # noqa: E402

from laban.lang.formatter import format_source  # noqa: E402
from laban.lang.lint import lint_source  # noqa: E402

FIX = Path(__file__).parent / "fixtures" / "lsp"
PUBLISH = T.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS
aio = pytest.mark.asyncio(loop_scope="module")


@pytest_lsp.fixture(scope="module", config=ClientServerConfig(server_command=[sys.executable, "-m", "laban.cli", "lsp"]))
async def client(lsp_client: LanguageClient):
    await lsp_client.initialize_session(T.InitializeParams(capabilities=client_capabilities("visual-studio-code"),
                                                           root_uri=FIX.resolve().as_uri()))
    yield
    await lsp_client.shutdown_session()


_n = 0


async def _open(client: LanguageClient, text: str, name: str | None = None) -> tuple[str, list[T.Diagnostic]]:
    """Open a new document and wait for its first diagnostics."""
    global _n
    _n += 1
    uri = (FIX / (name or f"doc{_n}.lab")).resolve().as_uri()
    client.diagnostics.pop(uri, None)
    client.text_document_did_open(T.DidOpenTextDocumentParams(T.TextDocumentItem(uri, "laban", 1, text)))
    return uri, await _diags(client, uri)


async def _diags(client: LanguageClient, uri: str) -> list[T.Diagnostic]:
    while uri not in client.diagnostics:
        await asyncio.wait_for(client.wait_for_notification(PUBLISH), 20)
    return list(client.diagnostics[uri])


def _located(ds) -> set[tuple[str, int, int]]:
    return {(d.code, d.range.start.line + 1, d.range.start.character + 1) for d in ds}


def _lint_located(ds) -> set[tuple[str, int, int]]:
    return {(d.code, d.span.line, d.span.col) for d in ds}


@aio
async def test_broken_score_gets_located_diagnostics(client):
    text = (FIX / "broken.lab").read_text()
    _, ds = await _open(client, text, "broken.lab")
    assert [(d.code, d.range.start.line, d.range.start.character, d.range.end.character) for d in ds] == \
        [("LAB-E008", 3, 19, 25)]
    assert ds[0].severity == T.DiagnosticSeverity.Error and "did you mean 'forward'" in ds[0].message


@aio
async def test_diagnostics_are_those_of_laban_lint_and_follow_edits(client):
    path = FIX / "lint.lab"
    text = path.read_text()
    uri, ds = await _open(client, text, "lint.lab")
    expected = _lint_located(lint_source(text, str(path.resolve())))
    assert _located(ds) == expected and {"LAB-L006", "LAB-L008", "LAB-L009"} <= {c for c, _, _ in expected}
    # an edit as you type: fix 'licence' (incremental change) -> LAB-L009 goes away
    client.diagnostics.pop(uri, None)
    client.text_document_did_change(T.DidChangeTextDocumentParams(
        T.VersionedTextDocumentIdentifier(version=2, uri=uri),
        [T.TextDocumentContentChangePartial(T.Range(T.Position(3, 2), T.Position(3, 9)), "license")]))
    ds2 = await _diags(client, uri)
    assert "LAB-L009" not in {d.code for d in ds2} and "LAB-L008" in {d.code for d in ds2}


@aio
async def test_formatting_is_laban_fmt(client):
    text = "score   s {timing ms\npose 500 {head: forward   middle}\n  }\n"
    uri, _ = await _open(client, text)
    edits = await client.text_document_formatting_async(T.DocumentFormattingParams(
        T.TextDocumentIdentifier(uri), T.FormattingOptions(tab_size=2, insert_spaces=True)))
    assert len(edits) == 1 and edits[0].new_text == format_source(text) != text
    assert edits[0].range.start == T.Position(0, 0)


async def _hover(client, uri, line, char) -> str:
    h = await client.text_document_hover_async(T.HoverParams(T.TextDocumentIdentifier(uri), T.Position(line, char)))
    return h.contents.value if h else ""


@aio
async def test_hover(client):
    uri, _ = await _open(client, (FIX / "lint.lab").read_text(), "lint-hover.lab")
    d = await _hover(client, uri, 10, 27)  # 'left_forward high'
    assert "**left_forward high**" in d and "(0.500, 0.500, 0.707)" in d
    g = await _hover(client, uri, 8, 7)  # 'use hello'
    assert "concept `hello`" in g and " s" in g and "gesture library" in g
    c = await _hover(client, uri, 9, 24)  # a code in a comment
    assert "**LAB-L001**" in c and "movement-too-short" in c
    w = await _hover(client, uri, 3, 4)  # on a diagnostic: its code's explanation
    assert "**LAB-L009**" in w and "unknown-metadata" in w


async def _complete(client, uri, line, char) -> list[str]:
    r = await client.text_document_completion_async(T.CompletionParams(T.TextDocumentIdentifier(uri), T.Position(line, char)))
    return [i.label for i in (r.items if isinstance(r, T.CompletionList) else r)]


@aio
async def test_completion(client):
    text = "score s {\n  timing ms\n  pose 500 { left_arm:  }\n  use \n  pose 500 {  }\n  \n}\n"
    uri, _ = await _open(client, text)
    directions = await _complete(client, uri, 2, 23)
    assert len([x for x in directions if " " in x]) == 27 and "left_forward high" in directions and "hold" in directions
    gestures = await _complete(client, uri, 3, 6)
    assert {"hello", "hello4", "s"} <= set(gestures) and len(gestures) > 80
    columns = await _complete(client, uri, 4, 13)
    assert set(columns) == {"head", "right_arm", "right_forearm", "left_arm", "left_forearm", "torso"}
    keywords = await _complete(client, uri, 5, 2)
    assert {"pose", "staff", "repeat", "mirror", "use", "play", "concept"} <= set(keywords)


@aio
async def test_definition(client):
    text = (FIX / "lint.lab").read_text()
    uri, _ = await _open(client, text, "lint-def.lab")
    loc = await client.text_document_definition_async(T.DefinitionParams(T.TextDocumentIdentifier(uri), T.Position(7, 8)))
    assert loc.uri == uri and (loc.range.start.line, loc.range.start.character) == (4, 9)  # phrase wave
    loc = await client.text_document_definition_async(T.DefinitionParams(T.TextDocumentIdentifier(uri), T.Position(8, 7)))
    target = Path(loc.uri.removeprefix("file://"))
    assert target.name.endswith(".lab") and target.read_text().splitlines()[loc.range.start.line].lstrip().startswith("score hello ")


@aio
async def test_symbols_and_code_actions(client):
    text = (FIX / "lint.lab").read_text()
    uri, ds = await _open(client, text, "lint-act.lab")
    syms = await client.text_document_document_symbol_async(T.DocumentSymbolParams(T.TextDocumentIdentifier(uri)))
    assert [(s.name, [c.name for c in s.children]) for s in syms] == [("waves", ["wave", "unused"])]
    pm = next(d for d in ds if d.code == "LAB-L008")
    acts = await client.text_document_code_action_async(T.CodeActionParams(
        T.TextDocumentIdentifier(uri), pm.range, T.CodeActionContext([pm])))
    edit = acts[0].edit.changes[uri][0]
    assert acts[0].is_preferred and edit.new_text == "place low" and edit.range == pm.range


@aio
async def test_malformed_and_huge_documents_do_not_kill_the_server(client):
    _, ds = await _open(client, "score s { " + "repeat 2 { " * 5000 + "}" * 5000 + " }\n")
    assert ds  # nested too deeply or a located syntax error: either way a diagnostic
    _, ds = await _open(client, "\x00\x01score {{{ ::: \ufffd \"unterminated\n" * 200)
    assert ds and all(d.range.start.line >= 0 for d in ds)
    big, ds = await _open(client, "score big {\n" + "  pose 500 { head: left middle }\n" * 70_000 + "}\n")
    assert [d.code for d in ds] == ["LAB-W091"]
    assert "**left middle**" in await _hover(client, big, 50_000, 20)  # hover still works on it
    uri, ds = await _open(client, (FIX / "broken.lab").read_text())
    assert [d.code for d in ds] == ["LAB-E008"]  # still serving
    assert "the head: where the face points" in await _hover(client, uri, 3, 14)


def test_server_imports_no_robotics():
    code = ("import sys; from laban.lsp import server; from laban.lsp.analysis import analyze; "
            "from laban.lsp import features; a = analyze(open(sys.argv[1]).read(), sys.argv[1]); "
            "features.hover(a, a.text, 8, 7); features.complete(a, a.text, 8, 6); "
            "bad = [m for m in ('placo', 'pinocchio', 'mujoco', 'gensim', 'numpy') if m in sys.modules]; "
            "print(bad); sys.exit(1 if bad or not a.diagnostics else 0)")
    r = subprocess.run([sys.executable, "-c", code, str(FIX / "lint.lab")], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


@aio
async def test_a_burst_of_edits_ends_with_the_diagnostics_of_the_last_text(client):
    uri, _ = await _open(client, "score s {\n  timing ms\n  pose 500 { head: left middle }\n}\n")
    for v in range(2, 12):  # ten keystrokes without waiting; only the last text has 'lefz'
        word = "lefz" if v == 11 else ("lefx" if v % 2 else "left")
        client.text_document_did_change(T.DidChangeTextDocumentParams(
            T.VersionedTextDocumentIdentifier(version=v, uri=uri),
            [T.TextDocumentContentChangePartial(T.Range(T.Position(2, 19), T.Position(2, 23)), word)]))
    for _ in range(400):  # the server may skip versions, but it publishes the last one
        ds = client.diagnostics.get(uri, [])
        if any("'lefz'" in d.message for d in ds):
            break
        await asyncio.sleep(0.05)
    assert [(d.code, d.range.start.line) for d in ds] == [("LAB-E008", 2)] and "'lefz'" in ds[0].message
