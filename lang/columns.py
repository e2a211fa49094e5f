"""The columns of a score and the joint groups of a robot they drive: the one map,
used by the formatter (staff order), the IR's validation, the rewrite rules, the compiler
and the verifier.

>>> group_of_column("left_forearm"), GROUP_COLUMNS["right_arm"]
('left_arm', ('right_arm', 'right_forearm'))
"""

from __future__ import annotations

from typing import Mapping

__all__ = ["COLUMNS", "LIMB_COLUMNS", "GROUPS", "GROUP_COLUMNS", "group_of_column"]

COLUMNS: tuple[str, ...] = (
    "head",
    "right_arm",
    "right_forearm",
    "left_arm",
    "left_forearm",
    "torso",
)
"""Known columns in canonical (staff) order. The grammar accepts any name; validation
rejects names not listed here, so adding a column (hands, support) is one line."""

LIMB_COLUMNS: tuple[str, ...] = ("head", "right_arm", "right_forearm", "left_arm", "left_forearm")
"""Columns whose symbols are directions; ``torso`` holds rotations (:class:`Turn`)."""

GROUP_COLUMNS: Mapping[str, tuple[str, ...]] = {
    "head": ("head",),
    "right_arm": ("right_arm", "right_forearm"),
    "left_arm": ("left_arm", "left_forearm"),
    "torso": ("torso",),
}
"""The columns that drive each joint group of a robot (a forearm column drives its arm)."""

GROUPS: tuple[str, ...] = tuple(GROUP_COLUMNS)

_GROUP_OF_COLUMN: Mapping[str, str] = {c: g for g, cs in GROUP_COLUMNS.items() for c in cs}


def group_of_column(column: str) -> str:
    """The joint group a column drives (an unknown column names its own group).

    >>> group_of_column("left_forearm"), group_of_column("head")
    ('left_arm', 'head')
    """
    return _GROUP_OF_COLUMN.get(column, column)


