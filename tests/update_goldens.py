"""Rewrite the golden files of the tests from the current output: the one explicit way
to update them (no test writes a golden; a missing golden fails its test).

    python tests/update_goldens.py            # all: IR dumps, malformed-input table, backend goldens
    python tests/update_goldens.py lang_ir    # only the modules whose name contains "lang_ir"
    python tests/update_goldens.py --check    # list the files that would change; exit 1 if any

Check the differences by eye (``git diff tests/fixtures``) before committing them. The
compiled-library snapshot has its own command: ``benchmarks/snapshot_library.py``."""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
MODULES = ("test_lang_ir_golden", "test_lang_diagnostics", "test_backends_library")


def _module(name: str):
    spec = importlib.util.spec_from_file_location(name, HERE / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("only", nargs="*", help="substrings of the module names to update")
    ap.add_argument("--check", action="store_true", help="write nothing; list what would change")
    a = ap.parse_args(argv)
    changed = 0
    for name in MODULES:
        if a.only and not any(o in name for o in a.only):
            continue
        for path, text in _module(name).golden_files().items():
            if path.exists() and path.read_text() == text:
                continue
            changed += 1
            print(f"{'would write' if a.check else 'wrote'} {path.relative_to(HERE.parent)}")
            if not a.check:
                path.write_text(text)
    print(f"{changed} golden file(s) {'differ' if a.check else 'written'}")
    return 1 if a.check and changed else 0


if __name__ == "__main__":
    sys.exit(main())
