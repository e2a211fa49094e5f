"""`laban lsp`: a Language Server for .lab scores (pygls, over stdio).

Diagnostics come from the one rule engine of ``laban lint`` (parser, validator, lint
rules); formatting from ``laban fmt``; explanations of codes from the registry
(:mod:`laban.lang.codes`). Like lint, nothing here imports robotics. Needs the optional
extra ``laban[lsp]`` (pygls, lsprotocol); docs/editors.md shows editor set-ups.
"""
