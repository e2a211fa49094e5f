"""The cloud/edge runtime: `laban serve` (the gesture service), `laban edge` and
`laban perform` (the compiler embedded beside a robot), the drivers.

Importing this package is cheap; numpy, placo and FastAPI load when used.
"""

from __future__ import annotations

__all__ = ["EdgeRuntime", "Performance", "Schedule", "CompiledGesture", "get_driver", "DRIVERS"]


def __getattr__(name: str):
    # lazily: `laban fmt` imports this package (the CLI registers `laban edge`), and
    # importing .edge costs a fresh process tens of milliseconds it does not use
    if name in ("get_driver", "DRIVERS"):
        from . import drivers

        return getattr(drivers, name)
    if name in ("EdgeRuntime", "Performance", "Schedule", "CompiledGesture"):
        from . import edge

        return getattr(edge, name)
    raise AttributeError(name)
