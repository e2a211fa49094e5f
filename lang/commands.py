"""CLI subcommands of the language layer: fmt, lint, check, import, export, explain."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

# difflib, json and tempfile are imported where they are used: `laban fmt --check` starts
# as a fresh process and needs none of them.

__all__ = ["register", "collect_lab_files", "write_atomic"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("fmt", help="format .lab scores (prints; --write to change files)")
    p.add_argument("paths", nargs="+", metavar="FILE|DIR")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--check", action="store_true", help="exit 1 if any file is not formatted")
    g.add_argument("--diff", action="store_true", help="print a unified diff of the changes")
    g.add_argument("-w", "--write", action="store_true", help="rewrite the files in place (atomically)")
    p.set_defaults(handler=cmd_fmt)

    p = sub.add_parser("lint", help="check scores against the lint rules")
    p.add_argument("paths", nargs="*", metavar="FILE|DIR")
    p.add_argument("--format", choices=("text", "json"), default="text")
    p.add_argument("--select", action="append", default=[], metavar="CODE", help="only these codes (prefixes ok; repeatable, or comma separated)")
    p.add_argument("--ignore", action="append", default=[], metavar="CODE", help="skip these codes (prefixes ok)")
    p.add_argument("--list-rules", action="store_true", help="print the rules with their rationale and exit")
    p.set_defaults(handler=cmd_lint)

    p = sub.add_parser("check", help="parse and validate scores (errors and warnings only)")
    p.add_argument("paths", nargs="+", metavar="FILE|DIR")
    p.add_argument("--ir", action="store_true", help="also print the flat IR of each score (exact times)")
    p.add_argument("--seed", type=int, default=None, help="with --ir: apply variation with this seed")
    p.set_defaults(handler=cmd_check)

    p = sub.add_parser("import", help="convert a published Labanotation JSON score to .lab")
    p.add_argument("path", metavar="FILE.json")
    p.add_argument("-o", "--output", metavar="FILE.lab", help="write here (refuses to overwrite unless --force)")
    p.add_argument("--name", help="score name (default: from the file)")
    p.add_argument("--force", action="store_true", help="overwrite an existing output file")
    p.set_defaults(handler=cmd_import)

    p = sub.add_parser("export", help="convert a .lab score to the published JSON formats")
    p.add_argument("path", metavar="FILE.lab|GESTURE")
    p.add_argument("--to", choices=("labanotation-json", "labanotation-json-v1"), default="labanotation-json")
    p.add_argument("--name", help="which score of the file (default: the first)")
    p.add_argument("-o", "--output", metavar="FILE.json")
    p.add_argument("--force", action="store_true", help="overwrite an existing output file")
    p.set_defaults(handler=cmd_export)

    p = sub.add_parser("explain", help="explain a diagnostic code (LAB-E101, ROB-W001, ...) from the one registry")
    p.add_argument("codes", nargs="*", metavar="CODE")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--list", action="store_true", help="one line per code: code, severity, summary")
    g.add_argument("--markdown", action="store_true", help="print the docs page of every code (docs/codes.md)")
    p.set_defaults(handler=cmd_explain)


def collect_lab_files(paths: list[str]) -> list[Path]:
    """Expand folders into their .lab files (sorted); a missing path is an error."""
    from laban.lang.errors import Diagnostic, LabanError, Severity

    out: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            out.extend(sorted(p.rglob("*.lab")))
        elif p.exists():
            out.append(p)
        else:
            raise LabanError(Diagnostic("LAB-E020", Severity.ERROR, f"no such file or folder: {p}"))
    return out


def write_atomic(path: Path, text: str) -> None:
    """Write via a temporary file in the same folder and rename: never a half file."""
    import tempfile

    fd, tmp = tempfile.mkstemp(dir=str(path.parent), prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        if path.exists():
            os.chmod(tmp, path.stat().st_mode & 0o7777)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _refuse_overwrite(path: Path, force: bool) -> None:
    from laban.lang.errors import Diagnostic, LabanError, Severity

    if path.exists() and not force:
        raise LabanError(Diagnostic("LAB-E023", Severity.ERROR, f"{path} exists; not overwriting it", None,
                                    "pass --force to replace it, or choose another -o path"))


def _emit(text: str, output: str | None, force: bool) -> None:
    """Write ``text`` to ``output`` (atomically, never over an existing file unless
    ``force``), or to stdout."""
    text = text if text.endswith("\n") else text + "\n"
    if output:
        out = Path(output)
        _refuse_overwrite(out, force)
        write_atomic(out, text)
        print(f"wrote {out}", file=sys.stderr)
    else:
        sys.stdout.write(text)


def cmd_fmt(args) -> int:
    from laban.lang.errors import LabanError, render_all
    from laban.lang.formatter import format_source
    from laban.lang.sources import read_text

    files = collect_lab_files(args.paths)
    changed, errors = [], 0
    for f in files:
        text = ""
        try:
            text = read_text(f)
            out = format_source(text, str(f))
        except LabanError as e:
            print(render_all(e.diagnostics, {str(f): text}), file=sys.stderr)
            errors += 1
            continue
        if out != text:
            changed.append(f)
        if args.check:
            if out != text:
                print(f"would reformat {f}", file=sys.stderr)
        elif args.diff:
            import difflib

            sys.stdout.writelines(difflib.unified_diff(text.splitlines(True), out.splitlines(True), f"{f}", f"{f} (formatted)"))
        elif args.write:
            if out != text:
                write_atomic(f, out)
                print(f"reformatted {f}", file=sys.stderr)
        else:
            sys.stdout.write(out)
    if args.check or args.write:
        verb = "would be reformatted" if args.check else "reformatted"
        print(f"{len(changed)} file(s) {verb}, {len(files) - len(changed) - errors} unchanged"
              + (f", {errors} with errors" if errors else ""), file=sys.stderr)
    if errors:
        return 2
    return 1 if args.check and changed else 0


def _codes(values: list[str]) -> list[str]:
    return [c.strip() for v in values for c in v.split(",") if c.strip()]


def cmd_lint(args) -> int:
    from laban.lang.errors import render
    from laban.lang.lint import RULES, lint_files

    if args.list_rules:
        for r in RULES:
            print(f"{r.code}  {r.name:24s} {r.severity.value:8s} {r.rationale}")
        return 0
    if not args.paths:
        print("laban lint: give a FILE or DIR (or --list-rules)", file=sys.stderr)
        return 2
    files = collect_lab_files(args.paths)
    results = lint_files(files, select=_codes(args.select), ignore=_codes(args.ignore))
    n_findings = sum(1 for ds in results.values() for d in ds if d.severity.value != "note")
    syntax = any(d.code.startswith("LAB-E0") for ds in results.values() for d in ds)
    if args.format == "json":
        import json

        print(json.dumps([{"file": f, **d.to_json()} for f, ds in results.items() for d in ds], indent=2))
    else:
        for f, ds in results.items():
            text = Path(f).read_text(encoding="utf-8", errors="replace") if ds else ""
            for d in ds:
                print(render(d, text))
        print(f"{n_findings} finding(s) in {len(files)} file(s)", file=sys.stderr)
    if syntax:
        return 2
    return 1 if n_findings else 0


def cmd_check(args) -> int:
    from laban.compiler.pipeline import check_document
    from laban.lang.errors import LabanError, render_all
    from laban.lang.parser import parse
    from laban.lang.sources import read_text

    status = 0
    for f in collect_lab_files(args.paths):
        text = ""
        try:
            text = read_text(f)
            diags = check_document(parse(text, str(f)))
        except LabanError as e:
            print(render_all(e.diagnostics, {str(f): text}), file=sys.stderr)
            status = 2
            continue
        if diags:
            print(render_all(diags, {str(f): text}))
        if any(d.is_error for d in diags):
            status = max(status, 1)
        elif args.ir:
            from laban.compiler.dump import dump_score
            from laban.compiler.pipeline import score_from_document

            doc = parse(text, str(f))
            for s in doc.scores:
                sys.stdout.write(dump_score(score_from_document(doc, s.name, seed=args.seed)))
    return status


def cmd_import(args) -> int:
    from laban.lang.errors import render_all
    from laban.lang.interop import convert_file

    path = Path(args.path)
    diags: list = []
    text = convert_file(path, name=args.name, diagnostics=diags)
    if diags:
        src = path.read_text(encoding="utf-8", errors="replace")
        print(render_all(diags, {str(path): src, path.name: src}), file=sys.stderr)
    _emit(f"# Imported by `laban import` from {path.name}.\n" + text, args.output, args.force)
    return 0


def cmd_export(args) -> int:
    from laban.compiler.pipeline import read_source, score_from_source
    from laban.lang.interop import export_json

    text, filename, lib_name = read_source(args.path)
    score = score_from_source(text, filename, args.name or lib_name, seed=None)
    _emit(export_json(score, fmt="v1" if args.to.endswith("v1") else "keyframes"), args.output, args.force)
    return 0


def cmd_explain(args) -> int:
    import difflib

    from laban.lang.codes import lookup, registry, render_markdown, render_text
    from laban.lang.errors import Diagnostic, LabanError, Severity

    if args.markdown:
        sys.stdout.write(render_markdown())
        return 0
    if args.list or not args.codes:
        if not args.list:
            print("laban explain: give a CODE (or --list, --markdown)", file=sys.stderr)
            return 2
        for info in registry().values():
            print(f"{info.code:9s} {info.severity:8s} {info.summary}")
        return 0
    out = []
    for code in args.codes:
        info = lookup(code)
        if info is None:
            import difflib

            close = difflib.get_close_matches(code.upper(), list(registry()), n=3)
            raise LabanError(Diagnostic("LAB-E024", Severity.ERROR, f"unknown diagnostic code {code!r}", None,
                                        f"did you mean {', '.join(close)}?" if close else "laban explain --list prints every code"))
        out.append(render_text(info))
    sys.stdout.write("\n".join(out))
    return 0
