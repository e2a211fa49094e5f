"""laban: write a gesture once in Labanotation, perform it on any humanoid.

The data flow is visible in the folders: ``lang`` (text -> AST), ``compiler`` (AST ->
IR -> passes), ``backends`` (robot targets -> IK -> trajectory -> checks).
Heavy robotics imports load lazily, so ``import laban`` stays fast.
"""

from __future__ import annotations

from typing import Any

from laban.compiler import sources as _sources

__version__ = "0.1.0"
__all__ = ["__version__", "compile"]


def _gesture_library() -> Any:
    from laban.stdlib_gestures import library

    return library()


# The composition root: the compiler looks library gestures up through this registration
# (the library sits above the compiler in the layers; the compiler never imports it).
_sources.register_default_library(_gesture_library)


def compile(source_or_path: Any, robot: str = "pepper", **options: Any) -> Any:  # noqa: A001
    """Compile a score (``.lab`` text, a path, or a library gesture name) for a robot.

    Returns a :class:`laban.backends.trajectory.Trajectory`. See
    :func:`laban.backends.compile.compile_gesture` for the options."""
    from laban.backends.compile import compile_gesture

    return compile_gesture(source_or_path, robot=robot, **options)
