"""The language server: pygls wiring of :mod:`laban.lsp.analysis` (diagnostics) and
:mod:`laban.lsp.features` (hover, completion, definition, symbols), formatting from
``laban fmt`` and code actions from :mod:`laban.lsp.fixes`.

Per document at most one analysis runs at a time: changes that arrive meanwhile are
coalesced into one more run on the latest text, so typing fast never queues stale work.
A score of usual size is analysed on the event loop (tens of ms, no hand-off between
threads); a large one in the one worker thread, so requests are answered meanwhile; two
analyses never run at once. Every handler catches its
own failures: a request that trips a bug answers empty, it never takes the server down.
"""

from __future__ import annotations

import asyncio
import gc
import sys
import traceback
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import partial
from urllib.parse import unquote, urlparse

from laban.lsp.codecache import import_lsprotocol_types

T = import_lsprotocol_types()  # before pygls imports it: attrs' generated code from the cache

from pygls.lsp.server import LanguageServer  # noqa: E402

from laban import __version__
from laban.lang.errors import Diagnostic, Severity
from laban.lsp.fixes import fixes_for
from laban.lsp import features
from laban.lsp.analysis import Analysis, analyze

__all__ = ["LabanLanguageServer", "server", "main"]

_SEVERITY = {Severity.ERROR: T.DiagnosticSeverity.Error, Severity.WARNING: T.DiagnosticSeverity.Warning,
             Severity.NOTE: T.DiagnosticSeverity.Information}
_ITEM_KIND = {"keyword": T.CompletionItemKind.Keyword, "column": T.CompletionItemKind.Field,
              "direction": T.CompletionItemKind.EnumMember, "gesture": T.CompletionItemKind.Module,
              "phrase": T.CompletionItemKind.Function, "value": T.CompletionItemKind.Value,
              "snippet": T.CompletionItemKind.Snippet}
_SYMBOL_KIND = {"score": T.SymbolKind.Class, "phrase": T.SymbolKind.Function}
INLINE_CHARS = 40_000  # about 800 lines


@dataclass
class _DocState:
    analysis: Analysis | None = None
    last_parsed: Analysis | None = None  # the last analysis whose text parsed (symbols survive typing)
    task: asyncio.Future | None = None
    dirty: bool = False


class LabanLanguageServer(LanguageServer):
    def __init__(self) -> None:
        super().__init__("laban", __version__)
        self.docs: dict[str, _DocState] = {}
        self.worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="laban-analysis")
        self.busy = 0  # analyses submitted to the worker and not finished


server = LabanLanguageServer()


def _path(uri: str) -> str:
    u = urlparse(uri)
    return unquote(u.path) if u.scheme == "file" else uri


def _log(msg: str) -> None:
    print(f"laban lsp: {msg}", file=sys.stderr, flush=True)


def _guard(default):
    """Answer ``default`` when a handler fails (and log the traceback on stderr)."""
    def deco(fn):
        async def run(ls, params):
            try:
                return await fn(ls, params)
            except Exception:
                _log(f"{fn.__name__} failed:\n{traceback.format_exc()}")
                return default
        run.__name__ = fn.__name__
        return run
    return deco


# ------------------------------------------------------------------ conversions

def _range(doc, line1: int, col1: int, end_line1: int, end_col1: int) -> T.Range:
    """1-based character span -> LSP range in the client's position encoding."""
    lines = doc.lines
    return T.Range(_pos(doc, lines, line1 - 1, col1 - 1), _pos(doc, lines, end_line1 - 1, end_col1 - 1))


def _pos(doc, lines, line: int, char: int) -> T.Position:
    if line >= len(lines):
        return T.Position(max(len(lines), 0), 0)
    row = lines[line].rstrip("\r\n")
    char = max(0, min(char, len(row)))
    return T.Position(line, doc.position_codec.client_num_units(row[:char]))


def _server_pos(doc, pos: T.Position) -> tuple[int, int]:
    p = doc.position_from_client_units(pos)
    return p.line, p.character


def _diagnostic(doc, d: Diagnostic) -> T.Diagnostic:
    if d.span is not None:
        s = d.span
        end_line, end_col = (s.end_line, s.end_col) if (s.end_line, s.end_col) > (s.line, s.col) else (s.line, s.col + 1)
        rng = _range(doc, s.line, s.col, end_line, end_col)
    else:
        rng = T.Range(T.Position(0, 0), T.Position(0, 0))
    msg = d.message + (f"\nhint: {d.hint}" if d.hint else "")
    return T.Diagnostic(rng, msg, severity=_SEVERITY.get(d.severity, T.DiagnosticSeverity.Error), code=d.code,
                        source="laban")


def _location(uri: str, doc, loc: features.Location) -> T.Location:
    if loc.path is None:
        return T.Location(uri, _range(doc, loc.line + 1, loc.start + 1, loc.end_line + 1, loc.end + 1))
    from pathlib import Path

    # another file (the library): positions are characters of ASCII .lab text
    return T.Location(Path(loc.path).resolve().as_uri(),
                      T.Range(T.Position(loc.line, loc.start), T.Position(loc.end_line, loc.end)))


# ------------------------------------------------------------------ diagnostics

def _schedule(ls: LabanLanguageServer, uri: str) -> None:
    st = ls.docs.setdefault(uri, _DocState())
    if st.task is not None and not st.task.done():
        st.dirty = True
        return
    st.task = asyncio.ensure_future(_analyse_loop(ls, uri, st))


async def _analyse_loop(ls: LabanLanguageServer, uri: str, st: _DocState) -> None:
    while True:
        st.dirty = False
        try:
            doc = ls.workspace.get_text_document(uri)
            text, version = doc.source, doc.version
        except Exception:
            return  # closed meanwhile
        try:
            run = partial(analyze, text, _path(uri), previous=st.last_parsed)
            # a score of usual size is analysed right here (tens of ms; no hand-off between
            # threads, which a loaded machine makes slow); a large one in the worker thread,
            # so requests keep being answered meanwhile
            # (inline only while the worker is idle: analyses never run two at a time)
            result = run() if len(text) <= INLINE_CHARS and not ls.busy else await _in_worker(ls, run)
        except Exception:
            _log(f"analysis failed:\n{traceback.format_exc()}")
            return
        if ls.docs.get(uri) is not st:
            return  # closed (or closed and opened again) while analysing
        st.analysis = result
        if result.doc is not None:
            st.last_parsed = result
        try:
            diags = [_diagnostic(doc, d) for d in result.local()]
            ls.text_document_publish_diagnostics(T.PublishDiagnosticsParams(uri, diags, version=version))
        except Exception:
            _log(f"publishing diagnostics failed:\n{traceback.format_exc()}")
        if not st.dirty:
            return


@server.feature(T.TEXT_DOCUMENT_DID_OPEN)
async def did_open(ls: LabanLanguageServer, params: T.DidOpenTextDocumentParams) -> None:
    ls.docs[params.text_document.uri] = _DocState()
    _schedule(ls, params.text_document.uri)


@server.feature(T.TEXT_DOCUMENT_DID_CHANGE)
async def did_change(ls: LabanLanguageServer, params: T.DidChangeTextDocumentParams) -> None:
    _schedule(ls, params.text_document.uri)


@server.feature(T.TEXT_DOCUMENT_DID_SAVE)
async def did_save(ls: LabanLanguageServer, params: T.DidSaveTextDocumentParams) -> None:
    _schedule(ls, params.text_document.uri)


@server.feature(T.TEXT_DOCUMENT_DID_CLOSE)
async def did_close(ls: LabanLanguageServer, params: T.DidCloseTextDocumentParams) -> None:
    ls.docs.pop(params.text_document.uri, None)
    ls.text_document_publish_diagnostics(T.PublishDiagnosticsParams(params.text_document.uri, []))


async def _in_worker(ls: LabanLanguageServer, fn):
    ls.busy += 1
    try:
        return await asyncio.get_running_loop().run_in_executor(ls.worker, fn)
    finally:
        ls.busy -= 1


async def _current(ls: LabanLanguageServer, uri: str, *, fresh: bool = False) -> tuple[object, Analysis]:
    """The document and its latest analysis. Hover, completion and definition read the
    current text lexically and take the AST and findings of the latest analysis even if
    an edit is still being analysed (they never wait behind it); ``fresh`` (code actions,
    whose edits must match the text) analyses the current text when the latest is stale."""
    doc = ls.workspace.get_text_document(uri)
    st = ls.docs.setdefault(uri, _DocState())
    a = st.analysis
    if a is None or (fresh and a.text != doc.source):
        a = await _in_worker(ls, partial(analyze, doc.source, _path(uri)))
    return doc, a


# ------------------------------------------------------------------ features

@server.feature(T.TEXT_DOCUMENT_FORMATTING)
@_guard(None)
async def formatting(ls: LabanLanguageServer, params: T.DocumentFormattingParams):
    from laban.lang.errors import LabanError
    from laban.lang.formatter import format_source

    doc = ls.workspace.get_text_document(params.text_document.uri)
    text = doc.source
    try:  # in the worker: formatting a huge document must not stall the other requests
        out = await _in_worker(ls, partial(format_source, text, _path(params.text_document.uri)))
    except LabanError:
        return None  # does not parse: the diagnostics already say where
    if out == text:
        return []
    lines = doc.lines
    end = T.Position(len(lines), 0)
    return [T.TextEdit(T.Range(T.Position(0, 0), end), out)]


@server.feature(T.TEXT_DOCUMENT_HOVER)
@_guard(None)
async def on_hover(ls: LabanLanguageServer, params: T.HoverParams):
    doc, a = await _current(ls, params.text_document.uri)
    line, char = _server_pos(doc, params.position)
    h = features.hover(a, doc.source, line, char)
    if h is None:
        return None
    return T.Hover(T.MarkupContent(T.MarkupKind.Markdown, h.markdown), _range(doc, h.line + 1, h.start + 1, h.line + 1, h.end + 1))


@server.feature(T.TEXT_DOCUMENT_COMPLETION, T.CompletionOptions(trigger_characters=[":", " ", ","]))
@_guard(None)
async def on_complete(ls: LabanLanguageServer, params: T.CompletionParams):
    doc = ls.workspace.get_text_document(params.text_document.uri)
    st = ls.docs.get(params.text_document.uri)
    a = (st.last_parsed or st.analysis) if st else None
    a = a or Analysis(doc.source, _path(params.text_document.uri), None)
    line, char = _server_pos(doc, params.position)
    items = features.complete(Analysis(doc.source, a.filename, a.doc, a.diagnostics), doc.source, line, char)
    return T.CompletionList(is_incomplete=False, items=[
        T.CompletionItem(i.label, kind=_ITEM_KIND.get(i.kind), detail=i.detail or None,
                         documentation=T.MarkupContent(T.MarkupKind.Markdown, i.documentation) if i.documentation else None,
                         insert_text=i.insert_text, sort_text=f"{n:04d}")
        for n, i in enumerate(items)])


@server.feature(T.TEXT_DOCUMENT_DEFINITION)
@_guard(None)
async def on_definition(ls: LabanLanguageServer, params: T.DefinitionParams):
    doc, a = await _current(ls, params.text_document.uri)
    line, char = _server_pos(doc, params.position)
    loc = features.definition(a, doc.source, line, char)
    return _location(params.text_document.uri, doc, loc) if loc else None


@server.feature(T.TEXT_DOCUMENT_DOCUMENT_SYMBOL)
@_guard([])
async def on_symbols(ls: LabanLanguageServer, params: T.DocumentSymbolParams):
    doc, a = await _current(ls, params.text_document.uri)
    st = ls.docs.get(params.text_document.uri)
    tree = a.doc if a.doc is not None else (st.last_parsed.doc if st and st.last_parsed else None)

    def conv(s: features.Symbol) -> T.DocumentSymbol:
        r, sel = s.range, s.selection
        return T.DocumentSymbol(s.name, _SYMBOL_KIND[s.kind],
                                _range(doc, r.line + 1, r.start + 1, r.end_line + 1, r.end + 1),
                                _range(doc, sel.line + 1, sel.start + 1, sel.end_line + 1, sel.end + 1),
                                detail=s.detail, children=[conv(c) for c in s.children])
    return [conv(s) for s in features.symbols(tree)]


@server.feature(T.TEXT_DOCUMENT_CODE_ACTION, T.CodeActionOptions(code_action_kinds=[T.CodeActionKind.QuickFix]))
@_guard([])
async def on_code_action(ls: LabanLanguageServer, params: T.CodeActionParams):
    uri = params.text_document.uri
    doc, a = await _current(ls, uri, fresh=True)
    want = {(d.code, d.range.start.line) for d in params.context.diagnostics if d.code}
    r0, r1 = params.range.start.line + 1, params.range.end.line + 1
    out = []
    for d in a.local():
        if d.span is None or not (d.span.line <= r1 and d.span.end_line >= r0):
            continue
        if want and (d.code, d.span.line - 1) not in want:
            continue
        for fix in fixes_for(d, a.text):
            edits = [T.TextEdit(_range(doc, e.line, e.col, e.end_line, e.end_col), e.text) for e in fix.edits]
            out.append(T.CodeAction(f"{fix.title} ({d.code})", kind=T.CodeActionKind.QuickFix,
                                    diagnostics=[_diagnostic(doc, d)], is_preferred=fix.preferred or None,
                                    edit=T.WorkspaceEdit(changes={uri: edits})))
    return out


def main() -> int:
    """Serve over stdin/stdout until the client says exit."""
    # build what the first diagnostics need (the parser, the library's index) while the
    # client's first messages wait in the pipe
    _warm()
    # what the start built (protocol classes, parser tables, the library index) lives as
    # long as the server: out of the GC's generations, so later collections skip it
    gc.freeze()
    gc.enable()
    server.start_io()
    return 0


def _warm() -> None:
    try:
        analyze("score warm { timing ms\n pose 500 { head: forward middle } }\n", "<warm-up>")
        features.library_names()
    except Exception:
        _log(f"warm-up failed:\n{traceback.format_exc()}")
