"""`laban lsp`: run the language server over stdio (docs/editors.md)."""

from __future__ import annotations

import argparse

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("lsp", help="run the .lab language server over stdio (for editors; needs laban[lsp])")
    p.add_argument("--stdio", action="store_true", help="accepted for editors that pass it (stdio is the only transport)")
    p.set_defaults(handler=cmd_lsp)


def cmd_lsp(args: argparse.Namespace) -> int:
    from laban.lsp.server import main

    return main()
