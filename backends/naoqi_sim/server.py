"""The qi session of the simulator: ``NaoqiSim(robot).url`` is where a client connects."""

from __future__ import annotations

import os
from typing import Any

from .body import SimBody
from .joints import NaoqiError
from .services import ALMemory, ALMotion, ALRobotPosture, ALTextToSpeech, LabanSim

__all__ = ["NaoqiSim", "DEFAULT_LISTEN"]

DEFAULT_LISTEN = "tcp://127.0.0.1:9559"


def _qi():
    try:
        import qi  # type: ignore[import-not-found]
    except ImportError:
        raise NaoqiError("laban", "naoqi-sim", "needs the NAOqi Python SDK: pip install 'laban[naoqi]' (PyPI qi)") from None
    return qi


def _quiet(qi: Any) -> None:
    """qi logs every registration at info level to stderr: keep warnings and errors only."""
    if not os.environ.get("LABAN_QI_VERBOSE"):
        try:
            qi.logging.setLevel(qi.logging.WARNING)
        except Exception:
            pass


class NaoqiSim:
    """A standalone qi session on ``listen`` serving the simulated robot.

    ``NaoqiSim("pepper", listen="tcp://127.0.0.1:0")`` picks a free port (``.url``).
    ``synthesise``: time speech with espeak-ng when laban's binding is available."""

    def __init__(self, robot: Any = "pepper", *, listen: str = DEFAULT_LISTEN, realtime: bool = True,
                 synthesise: bool = True) -> None:
        qi = _qi()
        _quiet(qi)
        if not listen.startswith("tcp://"):
            raise NaoqiError("laban", "naoqi-sim", f"--listen must be tcp://HOST:PORT, got {listen!r}")
        self.body = SimBody(robot, realtime=realtime)
        self.session = qi.Session()
        try:
            self.session.listenStandalone(listen)
        except RuntimeError as e:
            self.body.close()
            raise NaoqiError("laban", "naoqi-sim", f"cannot listen on {listen}: {e}") from None
        self.memory = ALMemory(lambda: qi.Signal("(m)"))
        self.motion = ALMotion(self.body, self.memory)
        self.tts = ALTextToSpeech(self.body, self.memory, synthesise=synthesise)
        self.posture = ALRobotPosture(self.motion)
        self.recorder = LabanSim(self.body, self.tts)
        for name, obj in (("ALMemory", self.memory), ("ALMotion", self.motion), ("ALTextToSpeech", self.tts),
                          ("ALRobotPosture", self.posture), ("LabanSim", self.recorder)):
            # multi-threaded: a blocking angleInterpolation must not hold up getAngles or say
            qi.multiThreaded()(type(obj))
            self.session.registerService(name, obj)
        self.url = next((e for e in self.session.endpoints() if e.startswith("tcp://127.0.0.1")),
                        self.session.endpoints()[0])

    def close(self) -> None:
        try:
            self.session.close()
        finally:
            self.body.close()

    def __enter__(self) -> "NaoqiSim":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
