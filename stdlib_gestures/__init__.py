"""The bundled gesture library: ``.lab`` scores beside this file, one or more per file.

The index of names is built by a cheap scan of ``score NAME {`` lines, so listing and
looking up gestures does not parse every file.
"""

from __future__ import annotations

import difflib
import functools
import re
from pathlib import Path

__all__ = ["LIBRARY_DIR", "Library", "library", "concept_words"]

LIBRARY_DIR = Path(__file__).resolve().parent
_SCORE_RE = re.compile(r"^\s*score\s+([A-Za-z_][A-Za-z0-9_]*)\s*\{", re.MULTILINE)


class Library:
    """Gesture scores found in a folder of .lab files."""

    def __init__(self, folder: str | Path = LIBRARY_DIR):
        self.folder = Path(folder)
        self._index: dict[str, Path] = {}
        for path in sorted(self.folder.glob("*.lab")):
            for m in _SCORE_RE.finditer(path.read_text(encoding="utf-8")):
                self._index.setdefault(m.group(1), path)

    def names(self) -> list[str]:
        return sorted(self._index)

    def files(self) -> list[Path]:
        return sorted(set(self._index.values()))

    def path(self, name: str) -> Path:
        try:
            return self._index[name]
        except KeyError:
            raise self._unknown(name) from None

    def find(self, name: str) -> tuple[str, str] | None:
        p = self._index.get(name)
        return (_read(p), str(p)) if p is not None else None

    def get(self, name: str, *, seed: int | None = 0):
        """The flat IR of gesture ``name`` (a :class:`laban.compiler.ir.Score`)."""
        from laban.compiler.pipeline import score_from_source

        text, filename = self.find(name) or (None, None)
        if text is None:
            raise self._unknown(name)
        return score_from_source(text, filename, name, seed=seed, library=self)

    def _unknown(self, name: str):
        from laban.lang.errors import Diagnostic, LabanError, Severity

        close = difflib.get_close_matches(name, self.names(), n=3)
        hint = ("did you mean " + ", ".join(close) + "?") if close else "run `laban library` to list the gestures"
        return LabanError(Diagnostic("LAB-E022", Severity.ERROR, f"no gesture '{name}' in the library", None, hint))


@functools.lru_cache(maxsize=None)
def _read(path: Path) -> str:
    return path.read_text(encoding="utf-8")


@functools.lru_cache(maxsize=1)
def library() -> Library:
    """The bundled library (cached)."""
    return Library()


@functools.lru_cache(maxsize=1)
def concept_words() -> dict[str, tuple[str, ...]]:
    """concept -> its words and phrases, from ``concepts.toml`` (plain TOML, no engine)."""
    import tomllib

    path = LIBRARY_DIR / "concepts.toml"
    if not path.exists():
        return {}
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    return {name: tuple(c.get("words", [])) + tuple(c.get("phrases", [])) for name, c in data.get("concept", {}).items()}
