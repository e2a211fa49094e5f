"""The cloud/edge runtime: `laban serve` (the gesture service), `laban edge` and
`laban perform` (the compiler embedded beside a robot), the drivers.

Importing this package is cheap; numpy, placo and FastAPI load when used.
"""

from __future__ import annotations

from .edge import CompiledGesture, EdgeRuntime, Performance, Schedule

__all__ = ["EdgeRuntime", "Performance", "Schedule", "CompiledGesture", "get_driver", "DRIVERS"]


def __getattr__(name: str):
    if name in ("get_driver", "DRIVERS"):
        from . import drivers

        return getattr(drivers, name)
    raise AttributeError(name)
