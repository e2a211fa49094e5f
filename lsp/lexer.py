"""A forgiving tokenizer for editor features: works on half-typed text that does not
parse (completion happens exactly then). Strings and comments are skipped, except that
diagnostic codes inside comments (``# lint: ignore LAB-L001``) are kept for hover."""

from __future__ import annotations

import re
from dataclasses import dataclass

__all__ = ["Token", "tokens", "token_at"]

_TOKEN_RE = re.compile(r"""
    (?P<string>"(?:[^"\\\n]|\\.)*"?)
  | (?P<comment>\#[^\n]*)
  | (?P<code>\b(?:LAB|ROB|RUN|VER|ENG)-[A-Z][0-9]{3,4}\b)
  | (?P<word>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<number>-?\d+(?:\.\d+)?(?:/\d+)?%?)
  | (?P<punct>[{}:,@])
""", re.VERBOSE)
_CODE_RE = re.compile(r"\b(?:LAB|ROB|RUN|VER|ENG)-[A-Z][0-9]{3,4}\b")


@dataclass(frozen=True)
class Token:
    kind: str  # word | number | punct | code
    text: str
    offset: int  # start, in characters from the start of the text

    @property
    def end(self) -> int:
        return self.offset + len(self.text)


def tokens(text: str) -> list[Token]:
    out: list[Token] = []
    for m in _TOKEN_RE.finditer(text):
        kind = m.lastgroup or ""
        if kind == "string":
            continue
        if kind == "comment":
            out.extend(Token("code", c.group(0), m.start() + c.start()) for c in _CODE_RE.finditer(m.group(0)))
            continue
        out.append(Token(kind, m.group(0), m.start()))
    return out


def token_at(toks: list[Token], offset: int) -> int | None:
    """Index of the token that contains ``offset`` (or ends right at it)."""
    for i, t in enumerate(toks):
        if t.offset <= offset <= t.end and t.kind != "punct":
            return i
        if t.offset > offset:
            break
    return None
