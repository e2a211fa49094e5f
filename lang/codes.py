"""The one registry of diagnostic codes: every code laban can emit, with its severity,
a one-line summary and an explanation with an example.

Codes stay string literals at the call sites (``Diagnostic("LAB-E101", ...)``); this
module is the table they are looked up in. ``tests/test_codes_registry.py`` scans the
source tree for every code literal and fails on any that is missing here, so adding a
code means adding its entry to ``codes.toml`` beside this file. ``laban explain CODE``
prints an entry, the language server's hover shows it, and ``docs/codes.md`` is generated
from it (``laban explain --markdown``; a test checks the page is current).

Families: ``RUN-H`` followed by an HTTP status (``RUN-H404``) is one entry, ``RUN-Hxxx``,
because the service builds those codes from the status of the response.

Standard library only (``tomllib``): the language server and ``laban lint`` import it.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

__all__ = ["CodeInfo", "CODE_RE", "PREFIXES", "registry", "lookup", "families", "render_text", "render_markdown"]

TABLE_PATH = Path(__file__).with_name("codes.toml")

#: A code as it appears in source and messages: prefix, dash, a class letter, 3-4 digits.
CODE_RE = re.compile(r"\b(?:LAB|ROB|RUN|VER|ENG)-[A-Z][0-9]{3,4}\b")

#: What each prefix covers (the order of the docs page).
PREFIXES: dict[str, str] = {
    "LAB": "the language: syntax (E0xx), validation (E1xx, W1xx), lint rules (Lxxx), import, export and notation (Ixxx)",
    "ROB": "robot descriptions and the compiler's robot backends",
    "RUN": "the edge runtime and the gesture service",
    "VER": "MuJoCo verification and rendering",
    "ENG": "the gesture engine and its concept index",
}

_SEVERITIES = ("error", "warning", "note")
_FAMILY_RE = re.compile(r"^(?P<stem>[A-Z]{3}-[A-Z])xxx$")


@dataclass(frozen=True)
class CodeInfo:
    """One entry of the registry. ``severity`` is ``error``, ``warning`` or ``note``
    (a few codes are emitted at more than one severity; ``severity`` is the usual one and
    ``explanation`` says when it differs)."""

    code: str
    severity: str
    summary: str
    explanation: str
    example: str

    @property
    def prefix(self) -> str:
        return self.code.split("-", 1)[0]

    @property
    def is_family(self) -> bool:
        return self.code.endswith("xxx")


@lru_cache(maxsize=1)
def registry() -> dict[str, CodeInfo]:
    """Every entry of ``codes.toml``, by code (validated: a malformed table is a bug)."""
    with open(TABLE_PATH, "rb") as f:
        raw = tomllib.load(f)
    out: dict[str, CodeInfo] = {}
    for code, e in raw.items():
        if not (CODE_RE.fullmatch(code) or _FAMILY_RE.match(code)):
            raise ValueError(f"{TABLE_PATH.name}: {code!r} is not a code")
        missing = {"severity", "summary", "explanation", "example"} - set(e)
        if missing:
            raise ValueError(f"{TABLE_PATH.name}: {code} lacks {', '.join(sorted(missing))}")
        if e["severity"] not in _SEVERITIES:
            raise ValueError(f"{TABLE_PATH.name}: {code} severity {e['severity']!r} (one of {_SEVERITIES})")
        out[code] = CodeInfo(code, e["severity"], e["summary"].strip(), e["explanation"].strip(), e["example"].rstrip())
    return out


def families() -> dict[str, CodeInfo]:
    """Family entries (``RUN-Hxxx``) by stem (``RUN-H``)."""
    return {c[:-3]: info for c, info in registry().items() if info.is_family}


def lookup(code: str) -> CodeInfo | None:
    """The entry of ``code`` (case-insensitive; ``RUN-H404`` finds the ``RUN-Hxxx`` family),
    or None."""
    code = code.strip().upper()
    reg = registry()
    if code in reg:
        return reg[code]
    if CODE_RE.fullmatch(code):
        return families().get(code[:5])
    return None


def render_text(info: CodeInfo) -> str:
    """The entry as ``laban explain`` prints it."""
    example = "\n".join("    " + line if line else "" for line in info.example.splitlines())
    return f"{info.code} ({info.severity}): {info.summary}\n\n{info.explanation}\n\nExample:\n\n{example}\n"


def render_markdown() -> str:
    """docs/codes.md: every entry, grouped by prefix."""
    reg = registry()
    lines = ["# Diagnostic codes", "",
             "<!-- Generated from lang/codes.toml by `laban explain --markdown > docs/codes.md`; "
             "tests/test_codes_registry.py checks it is current. Do not edit by hand. -->", "",
             "Every diagnostic laban prints carries a permanent code. `laban explain CODE` prints "
             "the entry below for one code; an editor running `laban lsp` shows it on hover.", "",
             f"{len(reg)} codes:", ""]
    for prefix, what in PREFIXES.items():
        lines.append(f"- `{prefix}`: {what}")
    for prefix in PREFIXES:
        lines += ["", f"## {prefix}", "", "| code | severity | summary |", "| --- | --- | --- |"]
        entries = [i for i in reg.values() if i.prefix == prefix]
        for i in entries:
            lines.append(f"| [{i.code}](#{i.code.lower()}) | {i.severity} | {i.summary.replace('|', '&#124;')} |")
        for i in entries:
            lines += ["", f"### {i.code}", "", f"*{i.severity}*: {i.summary}", "", i.explanation, "",
                      "```" + ("lab" if _looks_like_lab(i.example) else "text"), i.example, "```"]
    return "\n".join(lines) + "\n"


def _looks_like_lab(example: str) -> bool:
    return example.lstrip().startswith(("score ", "# "))
