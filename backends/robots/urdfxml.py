"""Read a URDF's XML as the robot tools do.

urdfdom (pinocchio) and MuJoCo read URDF with tinyxml2, which does not process XML
namespaces: a URDF may carry attributes or elements of a tool's own prefix without
declaring it (airo-models' UR5e: ``<limit drake:acceleration="2.5" .../>``, no
``xmlns:drake``). Python's ElementTree refuses such a file ("unbound prefix"); here every
prefix used and not declared is declared on the root element first, so laban reads every
file those tools read.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

__all__ = ["declare_prefixes", "parse_urdf"]

_USED = re.compile(r"(?:<|</|\s)([A-Za-z_][\w.\-]*):[A-Za-z_][\w.\-]*(?=[\s=/>])")
_DECLARED = re.compile(r"xmlns:([A-Za-z_][\w.\-]*)\s*=")
_ROOT = re.compile(r"<(?![?!])([A-Za-z_][\w.\-:]*)")


def declare_prefixes(text: str) -> str:
    """``text`` with each namespace prefix it uses but does not declare declared on its
    root element (``urn:laban:undeclared:PREFIX``); unchanged when there is none."""
    missing = sorted(set(_USED.findall(text)) - set(_DECLARED.findall(text)) - {"xml", "xmlns"})
    m = _ROOT.search(text)
    if not missing or m is None:
        return text
    decls = "".join(f' xmlns:{p}="urn:laban:undeclared:{p}"' for p in missing)
    return text[:m.end()] + decls + text[m.end():]


def parse_urdf(path: str | Path) -> ET.Element:
    """The root element of the URDF at ``path`` (OSError, ET.ParseError as ET.parse). A
    file ElementTree reads is read as before (its declared encoding too); only one it
    refuses for an unbound prefix is read again with the prefixes declared."""
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as e:
        if "unbound prefix" not in str(e):
            raise
    return ET.fromstring(declare_prefixes(Path(path).read_bytes().decode("utf-8", errors="replace")))
