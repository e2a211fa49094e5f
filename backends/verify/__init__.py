"""MuJoCo verification: play a compiled trajectory in simulation and check it.

>>> from laban.backends.verify import verify_gesture      # doctest: +SKIP
>>> report = verify_gesture("hello", "pepper")            # doctest: +SKIP
>>> report.passed, report.tracking["rms_deg"]             # doctest: +SKIP

Importing this package is cheap (``laban verify --help`` must start fast): the names
below load their modules (numpy, placo, mujoco) on first use.
"""

from __future__ import annotations

__all__ = ["verify_gesture", "verify_trajectory", "verify_many", "VerifyReport", "build_model",
           "sim_model_for", "simulate", "ControllerConfig", "Tolerances", "render_motion"]

_WHERE = {
    "verify_gesture": "verifier", "verify_trajectory": "verifier", "verify_many": "verifier",
    "VerifyReport": "report", "build_model": "laban.backends.simmodel", "sim_model_for": "laban.backends.simmodel",
    "ControllerConfig": "laban.backends.simmodel",
    "simulate": "playback", "Tolerances": "checks", "render_motion": "render",
}


def __getattr__(name: str):
    mod = _WHERE.get(name)
    if mod is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(mod if "." in mod else f"{__name__}.{mod}"), name)
