"""The NAOqi service objects: ALMotion, ALTextToSpeech, ALRobotPosture, ALMemory, LabanSim.

Plain Python objects over a :class:`~.body.SimBody`; :mod:`.server` registers them on a qi
session. Method names and argument forms are NAOqi's (camelCase on purpose). Every public
method turns a bad call into a :class:`~.joints.NaoqiError`, which qi carries back to the
caller as a RuntimeError; nothing a caller sends can stop the simulator."""

from __future__ import annotations

import functools
import threading
import time
from typing import Any, Callable

from .body import SimBody
from .interpolation import interpolation_paths, speed_paths
from .joints import NaoqiError
from .speech import parse_tagged, speech_timing

__all__ = ["ALMotion", "ALTextToSpeech", "ALRobotPosture", "ALMemory", "LabanSim", "POSTURES"]


def _naoqi_errors(module: str) -> Callable:
    """Class decorator: any exception of a public method becomes a NaoqiError."""

    def wrap(cls):
        for name, fn in list(vars(cls).items()):
            if name.startswith("_") or not callable(fn):
                continue

            def guarded(self, *a, __fn=fn, __name=name, **kw):
                try:
                    return __fn(self, *a, **kw)
                except NaoqiError:
                    raise
                except Exception as e:  # a malformed call: say so, keep running
                    raise NaoqiError(module, __name, f"{type(e).__name__}: {e}") from None

            functools.update_wrapper(guarded, fn)
            setattr(cls, name, guarded)
        return cls

    return wrap


# -- ALMemory -----------------------------------------------------------------------------------


class _Subscriber:
    """``ALMemory.subscriber(key)``: an object whose ``signal`` fires with each new value."""

    def __init__(self, signal_factory: Callable[[], Any]) -> None:
        self.signal = signal_factory()


@_naoqi_errors("ALMemory")
class ALMemory:
    def __init__(self, signal_factory: Callable[[], Any] | None = None) -> None:
        self._data: dict[str, Any] = {}
        self._subs: dict[str, _Subscriber] = {}
        self._lock = threading.Lock()
        self._signal_factory = signal_factory

    def getData(self, key: str) -> Any:
        with self._lock:
            if key not in self._data:
                raise NaoqiError("ALMemory", "getData", f"Data not found: {key}")
            return self._data[key]

    def insertData(self, key: str, value: Any) -> None:
        with self._lock:
            self._data[key] = value

    def raiseEvent(self, key: str, value: Any) -> None:
        with self._lock:
            self._data[key] = value
            sub = self._subs.get(key)
        if sub is not None:
            sub.signal(value)

    def getDataListName(self) -> list[str]:
        with self._lock:
            return sorted(self._data)

    def subscriber(self, key: str) -> _Subscriber:
        if self._signal_factory is None:
            raise NaoqiError("ALMemory", "subscriber", "this memory has no signals (not served over qi)")
        with self._lock:
            if key not in self._subs:
                self._subs[key] = _Subscriber(self._signal_factory)
            return self._subs[key]


# -- ALMotion -----------------------------------------------------------------------------------


@_naoqi_errors("ALMotion")
class ALMotion:
    TASK_DONE = "ALMotion/TaskDone"  # laban-sim: [task id, joints, ran to its end]

    def __init__(self, body: SimBody, memory: ALMemory) -> None:
        self.body, self.memory = body, memory
        self.cat = body.catalog

    def _run(self, paths, blocking: bool, kind: str) -> None:
        if not paths:
            return
        joints = [p.joint for p in paths]
        limp = [j for j in joints if self.body.stiffness[j] <= 0.0]
        task = self.body.command(paths, kind=kind)
        end = max(p.end for p in paths)

        def finish() -> None:
            done = self.body.wait_task(task, joints, end)
            self.memory.raiseEvent(self.TASK_DONE, [task, joints, done])

        if blocking:
            finish()
        else:
            threading.Thread(target=finish, daemon=True).start()
        del limp  # a joint without stiffness is commanded but does not move (as on the robot)

    def angleInterpolation(self, names, angleLists, timeLists, isAbsolute) -> None:
        paths = interpolation_paths(self.cat, "angleInterpolation", names, angleLists, timeLists, isAbsolute,
                                    self.body.now(), self.body.commanded())
        self._run(paths, True, "angleInterpolation")

    def angleInterpolationWithSpeed(self, names, targetAngles, maxSpeedFraction) -> None:
        paths = speed_paths(self.cat, "angleInterpolationWithSpeed", names, targetAngles, maxSpeedFraction,
                            self.body.now(), self.body.commanded())
        self._run(paths, True, "angleInterpolationWithSpeed")

    def setAngles(self, names, angles, fractionMaxSpeed) -> None:
        paths = speed_paths(self.cat, "setAngles", names, angles, fractionMaxSpeed, self.body.now(), self.body.commanded())
        self._run(paths, False, "setAngles")

    def changeAngles(self, names, changes, fractionMaxSpeed) -> None:
        paths = speed_paths(self.cat, "changeAngles", names, changes, fractionMaxSpeed, self.body.now(),
                            self.body.commanded(), relative=True)
        self._run(paths, False, "changeAngles")

    def getAngles(self, names, useSensors) -> list[float]:
        return self.body.angles(self.cat.expand("ALMotion", "getAngles", names), bool(useSensors))

    def getJointNames(self, name) -> list[str]:
        return self.cat.expand("ALMotion", "getJointNames", name)

    def getBodyNames(self, name) -> list[str]:
        return self.cat.expand("ALMotion", "getBodyNames", name)

    def getLimits(self, name) -> list[list[float]]:
        """[[min, max, max velocity, max torque]] per joint (torque: the URDF effort)."""
        out = []
        for j in self.cat.expand("ALMotion", "getLimits", name):
            i = self.cat.index(j)
            effort = float(self.body.sm.effort[i])
            out.append([self.cat.lower[i], self.cat.upper[i], self.cat.velocity[i], effort if effort < 1e300 else 0.0])
        return out

    def setStiffnesses(self, names, stiffnesses) -> None:
        joints = self.cat.expand("ALMotion", "setStiffnesses", names)
        values = stiffnesses if isinstance(stiffnesses, (list, tuple)) else [stiffnesses] * len(joints)
        if len(values) != len(joints):
            raise NaoqiError("ALMotion", "setStiffnesses", f"{len(values)} stiffnesses for {len(joints)} joints")
        for j, s in zip(joints, values):
            if isinstance(s, bool) or not isinstance(s, (int, float)):
                raise NaoqiError("ALMotion", "setStiffnesses", f"stiffness must be a number in [0, 1], got {s!r}")
            self.body.set_stiffness(j, s)

    def getStiffnesses(self, names) -> list[float]:
        return [self.body.stiffness[j] for j in self.cat.expand("ALMotion", "getStiffnesses", names)]

    def wakeUp(self) -> None:
        self.setStiffnesses("Body", 1.0)
        paths = speed_paths(self.cat, "wakeUp", list(self.cat.names), [POSTURES.angles(self.body, "Stand")[j]
                            for j in self.cat.names], 0.3, self.body.now(), self.body.commanded())
        self._run(paths, True, "wakeUp")
        self.memory.raiseEvent("robotIsWakeUp", True)

    def rest(self) -> None:
        target = POSTURES.angles(self.body, "Crouch" if POSTURES.has(self.body, "Crouch") else "Stand")
        paths = speed_paths(self.cat, "rest", list(self.cat.names), [target[j] for j in self.cat.names], 0.3,
                            self.body.now(), self.body.commanded())
        self._run(paths, True, "rest")
        self.setStiffnesses("Body", 0.0)
        self.memory.raiseEvent("robotIsWakeUp", False)

    def robotIsWakeUp(self) -> bool:
        return any(s > 0 for s in self.body.stiffness.values())

    def moveIsActive(self) -> bool:
        """A base move (moveTo/move): the simulated robot has a fixed base, so never."""
        return False

    def stopMove(self) -> None:
        """Stops a base move: there is none on the fixed-base simulation."""

    def killAll(self) -> None:
        self.body.hold(list(self.cat.names))

    def areResourcesAvailable(self, names) -> bool:
        return not self.body.is_active(self.cat.expand("ALMotion", "areResourcesAvailable", names))


# -- ALRobotPosture -----------------------------------------------------------------------------


class _Postures:
    """Named postures from the robot's own rest posture: Stand/StandInit (laban's rest),
    StandZero (all zero), Crouch (legs folded: robots with knees)."""

    _CROUCH = {"HipPitch": -1.04, "KneePitch": 0.51, "LHipPitch": -0.87, "RHipPitch": -0.87, "LKneePitch": 2.11,
               "RKneePitch": 2.11, "LAnklePitch": -1.18, "RAnklePitch": -1.18, "HeadPitch": 0.2}

    def names(self, body: SimBody) -> list[str]:
        return ["Stand", "StandInit", "StandZero"] + (["Crouch"] if self.has(body, "Crouch") else [])

    def has(self, body: SimBody, name: str) -> bool:
        if name == "Crouch":
            return any("Knee" in j for j in body.catalog.names)
        return name in ("Stand", "StandInit", "StandZero")

    def angles(self, body: SimBody, name: str) -> dict[str, float]:
        if not self.has(body, name):
            raise NaoqiError("ALRobotPosture", "goToPosture",
                             f"Posture '{name}' is not known; postures: {', '.join(self.names(body))}")
        cat = body.catalog
        if name == "StandZero":
            return {j: cat.clip(j, 0.0) for j in cat.names}
        rest = dict(body.rest)
        if name == "Crouch":
            rest.update({j: cat.clip(j, v) for j, v in self._CROUCH.items() if j in rest})
        return rest


POSTURES = _Postures()


@_naoqi_errors("ALRobotPosture")
class ALRobotPosture:
    def __init__(self, motion: ALMotion) -> None:
        self.motion = motion
        self.body = motion.body
        self._current = "Stand"

    def getPostureList(self) -> list[str]:
        return POSTURES.names(self.body)

    def getPosture(self) -> str:
        return self._current

    def goToPosture(self, postureName, maxSpeedFraction) -> bool:
        target = POSTURES.angles(self.body, postureName)
        names = list(self.body.catalog.names)
        paths = speed_paths(self.body.catalog, "goToPosture", names, [target[j] for j in names], maxSpeedFraction,
                            self.body.now(), self.body.commanded())
        self.motion._run(paths, True, "goToPosture")
        self._current = postureName
        return True

    def applyPosture(self, postureName, maxSpeedFraction) -> bool:
        return self.goToPosture(postureName, maxSpeedFraction)


# -- ALTextToSpeech -----------------------------------------------------------------------------


@_naoqi_errors("ALTextToSpeech")
class ALTextToSpeech:
    """``say(text)`` blocks for the utterance's length on the simulation clock and raises
    TextStarted, CurrentBookMark (each ``\\mrk=N\\``, at its time) and TextDone."""

    MAX_TEXT = 10_000  # characters

    def __init__(self, body: SimBody, memory: ALMemory, *, synthesise: bool = True) -> None:
        self.body, self.memory, self.synthesise = body, memory, synthesise
        self._language, self._volume, self._speed = "English", 1.0, 100.0
        self._say_lock = threading.Lock()  # one utterance at a time, as on the robot
        self.spoken: list[dict[str, Any]] = []

    def say(self, stringToSay, *language) -> None:
        if not isinstance(stringToSay, str):
            raise NaoqiError("ALTextToSpeech", "say", f"the text must be a string, got {type(stringToSay).__name__}")
        if len(stringToSay) > self.MAX_TEXT:
            raise NaoqiError("ALTextToSpeech", "say", f"text of {len(stringToSay)} characters; at most {self.MAX_TEXT}")
        tagged = parse_tagged(stringToSay if self._speed == 100.0 else f"\\rspd={self._speed:g}\\" + stringToSay)
        timing = speech_timing(tagged, synthesise=self.synthesise)
        with self._say_lock:
            t0 = self.body.note("say", {"text": tagged.text, "source": timing.source})
            self.memory.raiseEvent("ALTextToSpeech/TextStarted", 1)
            for name, at in sorted(timing.marks, key=lambda m: m[1]):
                self.body.wait_until(t0 + at)
                self.body.note("bookmark", name)
                self.memory.raiseEvent("ALTextToSpeech/CurrentBookMark", int(name) if name.isdigit() else name)
            self.body.wait_until(t0 + timing.duration)
            self.spoken.append({"text": tagged.text, "start": t0, "duration": timing.duration,
                                "marks": list(timing.marks), "source": timing.source})
            self.body.note("say_done", tagged.text)
            self.memory.raiseEvent("ALTextToSpeech/TextDone", 1)

    def stopAll(self) -> None:
        """Nothing to cut on the simulation: say() ends at its computed time."""

    def setLanguage(self, language) -> None:
        if language not in self.getAvailableLanguages():
            raise NaoqiError("ALTextToSpeech", "setLanguage", f"language '{language}' is not installed; "
                             f"installed: {', '.join(self.getAvailableLanguages())}")
        self._language = language

    def getLanguage(self) -> str:
        return self._language

    def getAvailableLanguages(self) -> list[str]:
        return ["English"]

    def setVolume(self, volume) -> None:
        self._volume = min(max(float(volume), 0.0), 1.0)

    def getVolume(self) -> float:
        return self._volume

    def setParameter(self, parameter, value) -> None:
        if parameter == "speed":
            self._speed = min(max(float(value), 50.0), 400.0)
        elif parameter not in ("pitchShift", "doubleVoice", "doubleVoiceLevel", "doubleVoiceTimeShift", "volume"):
            raise NaoqiError("ALTextToSpeech", "setParameter", f"unknown parameter '{parameter}'")

    def getParameter(self, parameter) -> float:
        if parameter == "speed":
            return self._speed
        raise NaoqiError("ALTextToSpeech", "getParameter", f"unknown parameter '{parameter}'")


# -- LabanSim: the recorder ---------------------------------------------------------------------


@_naoqi_errors("LabanSim")
class LabanSim:
    """What the simulated robot did: ``getLog()`` and the clock."""

    def __init__(self, body: SimBody, tts: ALTextToSpeech) -> None:
        self.body, self.tts = body, tts

    def getTime(self) -> float:
        return self.body.now()

    def getLog(self) -> dict:
        lg = self.body.log()
        return {"joints": lg["joints"], "times": lg["times"].tolist(), "q": lg["q"].tolist(),
                "q_ref": lg["q_ref"].tolist(),
                "events": [[e.t, e.kind, repr(e.detail)] for e in lg["events"]]}

    def getSpoken(self) -> list:
        return [[s["text"], s["start"], s["duration"]] for s in self.tts.spoken]

    def getRealtimeFactor(self) -> float:
        return float(self.body.realtime_factor())

    def waitIdle(self, timeout) -> bool:
        """Until no joint moves (or ``timeout`` [s] of wall time)."""
        end = time.monotonic() + float(timeout)
        while self.body.is_active() and time.monotonic() < end:
            time.sleep(0.01)
        return not self.body.is_active()
