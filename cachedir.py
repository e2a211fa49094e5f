"""Where laban keeps what it can rebuild: one folder, one rule.

``$LABAN_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/laban``, else ``~/.cache/laban``.
Every cache (converted word vectors, seed tables, convex pieces, the service's compiled
gestures, the language server's code objects) lives in a sub-folder of :func:`cache_root`,
so one variable moves them all and deleting the folder only costs rebuild time.

This module sits below every layer (tests/test_layers.py) and imports nothing of laban,
so the language, the backends and the tools can all ask it.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["cache_root"]


def cache_root() -> Path:
    """laban's cache folder: ``$LABAN_CACHE_DIR``, ``$XDG_CACHE_HOME/laban`` or ``~/.cache/laban``."""
    explicit = os.environ.get("LABAN_CACHE_DIR")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "laban"
