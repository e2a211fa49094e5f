"""Interop with the published LabanotationSuite gesture library (two JSON formats).

``import_json(path_or_text, *, name=None, filename=None) -> (Score, [Diagnostic])``,
``export_json(score, fmt="keyframes"|"v1", *, diagnostics=None) -> str`` and
``convert_file(path, *, name=None, diagnostics=None) -> str`` (JSON file -> .lab text).
See docs/interop.md. Cheap to import (json and re only).
"""

from __future__ import annotations

import os
from pathlib import Path

from laban.lang.errors import Diagnostic
from laban.lang.interop.labanotation_json import (
    CODES,
    FORMATS,
    detect_format,
    export_json,
    import_json,
    score_name,
)

__all__ = ["CODES", "FORMATS", "detect_format", "import_json", "export_json", "convert_file", "attribution",
           "score_name"]

_PUBLISHED_DIRS = ("gesture-library", "gesture-library-v1")


def attribution(path: str | os.PathLike) -> tuple[str, str | None]:
    """(source, license) for a converted file: the published LabanotationSuite library
    (MIT) when the file sits in one of its folders, else just the file name."""
    p = Path(path)
    if p.parent.name in _PUBLISHED_DIRS:
        return f"LabanotationSuite {p.parent.name}/{p.name}", "MIT"
    return p.name, None


def convert_file(path: str | os.PathLike, *, name: str | None = None,
                 diagnostics: list[Diagnostic] | None = None) -> str:
    """Import a LabanotationSuite JSON file and return it as formatted .lab text, with
    ``source`` (and ``license`` for the published library) set. Import warnings are
    appended to ``diagnostics`` when a list is given. Raises LabanError on bad input."""
    from dataclasses import replace

    from laban.compiler.emit import score_to_lab

    score, warnings = import_json(path, name=name)
    if diagnostics is not None:
        diagnostics.extend(warnings)
    source, lic = attribution(path)
    meta = replace(score.meta, source=score.meta.source or source, license=score.meta.license or lic)
    return score_to_lab(replace(score, meta=meta))
