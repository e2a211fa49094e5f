"""The verifier's playback: :mod:`laban.backends.playback` (the documented controller).

It lives in the backends layer because the compiler's start pose rule judges its two
candidate compiles by the same simulation (backends/startpose.py); this module keeps the
verifier's import path."""

from laban.backends.playback import FRICTION_VEL, SimResult, friction_feedforward, reference, simulate

__all__ = ["SimResult", "simulate", "reference", "friction_feedforward", "FRICTION_VEL"]
