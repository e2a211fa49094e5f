"""The .lab language: grammar, parser, AST, diagnostics, formatter, linter, interop."""
