"""`laban lsp`: run the language server over stdio (docs/editors.md)."""

from __future__ import annotations

import argparse
import gc

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("lsp", help="run the .lab language server over stdio (for editors; needs laban[lsp])")
    p.add_argument("--stdio", action="store_true", help="accepted for editors that pass it (stdio is the only transport)")
    p.set_defaults(handler=cmd_lsp)


def cmd_lsp(args: argparse.Namespace) -> int:
    # The start-up builds ~550 lsprotocol classes and the parser's tables: hundreds of
    # thousands of long-lived objects, over which the cyclic GC would run its full
    # collections again and again (~20 % of the start). It is off until the warm-up is
    # done; `main` then freezes what the start built and turns it back on.
    gc.disable()
    from laban.lsp.server import main

    return main()
