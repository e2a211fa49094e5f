"""The robot registry: bundled robot descriptions (``<name>/robot.toml``) and user files.

>>> from laban.backends.robots import get_robot, list_robots
>>> "pepper" in list_robots()
True
>>> get_robot("pepper").dof
17
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from laban.backends.robots.description import (
    REWRITE_RULES,
    JointLimits,
    Robot,
    Segment,
    load_robot,
)
from laban.lang.errors import Diagnostic, LabanError, Severity
from laban.lang.sources import looks_like_path

__all__ = ["Robot", "Segment", "JointLimits", "REWRITE_RULES", "get_robot", "list_robots", "robot_dir", "load_robot"]

_HERE = Path(__file__).resolve().parent


def list_robots() -> list[str]:
    """Names of the bundled robots, sorted."""
    return sorted(p.parent.name for p in _HERE.glob("*/robot.toml"))


def robot_dir(name: str) -> Path:
    return _HERE / name


@lru_cache(maxsize=64)
def _load_cached(path: str, mtime: float) -> Robot:
    return load_robot(path)


def get_robot(name_or_path: "str | Path | Robot") -> Robot:
    """A bundled robot by name (``"pepper"``), or a description file (``my/robot.toml``).

    Unknown names raise LabanError listing the bundled robots."""
    if isinstance(name_or_path, Robot):
        return name_or_path
    s = str(name_or_path)
    p = Path(s)
    if looks_like_path(s, ".toml"):
        if p.is_dir():
            p = p / "robot.toml"
        if not p.is_file():
            raise LabanError(Diagnostic("ROB-E001", Severity.ERROR, f"robot description not found: {s}",
                                        hint="pass a bundled robot name or a path to a robot.toml"))
        return _load_cached(str(p.resolve()), p.stat().st_mtime)
    key = s.strip().lower()
    toml = _HERE / key / "robot.toml"
    if not toml.is_file():
        raise LabanError(Diagnostic("ROB-E001", Severity.ERROR, f"unknown robot {s!r}",
                                    hint=f"bundled robots: {', '.join(list_robots())}; or pass a path to a robot.toml"))
    return _load_cached(str(toml), toml.stat().st_mtime)
