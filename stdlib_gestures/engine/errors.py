"""The gesture engine's diagnostic codes (permanent, one table) and one helper."""

from __future__ import annotations

from laban.lang.errors import Diagnostic, LabanError, Severity
from laban.lang.spans import Span

__all__ = ["CODES", "engine_error"]

CODES: dict[str, str] = {
    "ENG-E001": "the concept index is not valid TOML",
    "ENG-E002": "unknown key in the concept index",
    "ENG-E003": "a value of the wrong type or form in the concept index",
    "ENG-E004": "a label (concept name or alias) is defined twice",
    "ENG-E005": "the concept index names a gesture the library lacks",
    "ENG-E006": "the concept index needs exactly one beat concept",
    "ENG-E010": "unknown concept label",
    "ENG-E011": "a malformed line in a sentence,,concept dataset",
    "ENG-E012": "unknown engine",
    "ENG-E013": "word vectors cannot be read",
    "ENG-E014": "no sentence given",
    "ENG-E015": "a bad engine option",
}


def engine_error(code: str, message: str, *, span: Span | None = None, hint: str | None = None,
                 exit_code: int | None = None) -> LabanError:
    """A LabanError carrying one ENG diagnostic (``code`` must be in :data:`CODES`)."""
    assert code in CODES, code
    err = LabanError(Diagnostic(code, Severity.ERROR, message, span=span, hint=hint))
    if exit_code is not None:
        err.exit_code = exit_code  # type: ignore[attr-defined]
    return err
