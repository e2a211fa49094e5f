"""Notation in and out: motion capture -> score (``notate``), score pictures
(``render_svg``), score distance and clustering.

Submodules import numpy; this package file imports nothing so that ``laban --help``
stays fast. Use ``from laban.lang.notation.notate import notate`` and so on.
"""

__all__: list[str] = []
