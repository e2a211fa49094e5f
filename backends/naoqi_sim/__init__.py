"""A virtual Pepper or NAO that speaks NAOqi over real ``qi`` messaging.

``laban naoqi-sim --robot pepper`` listens on loopback (``tcp://127.0.0.1:9559`` by
default) and registers ``ALMotion``, ``ALTextToSpeech``, ``ALRobotPosture`` and
``ALMemory`` (plus ``LabanSim``, the recorder) on a standalone qi session. The body is the
MuJoCo model laban's verifier builds (position actuators, velocity feed-forward, gravity
compensation), stepped in real time; every call arrives over qi's own marshalling, so a
script written for a real robot runs unchanged against it.

Layers, bottom up: :mod:`.joints` (names, chains, limits), :mod:`.interpolation` (NAOqi's
argument forms -> per-joint timed keys -> smooth references), :mod:`.body` (the physics
thread and the joint log), :mod:`.services` (the NAOqi service objects), :mod:`.server`
(the qi session). Only :mod:`.server` imports ``qi``.
"""

from __future__ import annotations

__all__ = ["NaoqiError", "SimBody", "NaoqiSim"]


def __getattr__(name: str):  # lazy: importing the package loads neither mujoco nor qi
    if name == "NaoqiError":
        from .joints import NaoqiError

        return NaoqiError
    if name == "SimBody":
        from .body import SimBody

        return SimBody
    if name == "NaoqiSim":
        from .server import NaoqiSim

        return NaoqiSim
    raise AttributeError(name)
