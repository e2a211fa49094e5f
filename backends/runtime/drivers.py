"""Drivers: where a :class:`~laban.backends.runtime.Performance` goes.

One small interface, :class:`Driver`: ``play(performance)`` blocks until the gesture and
the speech are done; ``close()``. Three drivers:

- ``mujoco`` (the embedded default): the trajectory on the simulated robot, stepped in
  real time with the verification model and controller of ``laban.backends.verify``
  (position actuators, velocity feed-forward, gravity compensation); optional video.
- ``naoqi``: ``ALMotion.angleInterpolation`` and ``ALTextToSpeech.say`` through the
  ``qi`` SDK (imported only when the driver is created).
- ``jsonl``: one JSON object a line (header, ``say``, one ``sample`` per trajectory
  sample, ``end``) to stdout or a file, for any other robot stack.

The runtime re-checks every trajectory against the robot's limits before ``play``.
"""

from __future__ import annotations

import difflib
import json
import sys
import time
from typing import IO, Any, Callable

from laban.lang.errors import Diagnostic, LabanError, Severity

from .speech import NullSpeech, Speech

__all__ = ["Driver", "JsonlDriver", "NaoqiDriver", "MujocoDriver", "DRIVERS", "get_driver", "bookmarked_text"]


def _err(code: str, msg: str, hint: str | None = None) -> LabanError:
    return LabanError(Diagnostic(code, Severity.ERROR, msg, None, hint))


class Driver:
    """``play(performance)`` blocks until done. ``realtime=False`` runs as fast as it
    can (tests, files)."""

    name = "?"

    def play(self, performance: Any, **kw: Any) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _sleep_until(t0: float, t: float, clock: Callable[[], float] = time.perf_counter) -> None:
    dt = t0 + t - clock()
    if dt > 0:
        time.sleep(dt)


# -- JSON lines ----------------------------------------------------------------------------------


class JsonlDriver(Driver):
    """Lines, in time order on the performance clock [s]::

        {"type": "performance", "text", "robot", "gesture", "concept", "joints", "rate", "schedule"}
        {"type": "say", "t", "text", "words"?: [{"word", "t"}]}   (words: when timed)
        {"type": "sample", "t", "positions": [rad, ...]}      (one per trajectory sample)
        {"type": "end", "t"}

    ``out``: a path, a text stream, or None for stdout. ``realtime``: write each line at
    its time (a live stream) instead of all at once."""

    name = "jsonl"

    def __init__(self, out: "str | IO[str] | None" = None, *, realtime: bool = False, speech: Speech | None = None) -> None:
        self._own = isinstance(out, str)
        self.out: IO[str] = open(out, "w", encoding="utf-8") if isinstance(out, str) else (out or sys.stdout)
        self.realtime = realtime
        self.speech = speech or NullSpeech()

    def lines(self, p: Any) -> list[tuple[float, dict]]:
        tr, sc = p.trajectory, p.schedule
        head = {"type": "performance", "text": p.text, "robot": tr.robot, "gesture": p.gesture, "concept": p.concept,
                "joints": list(tr.joints), "rate": tr.rate, "schedule": sc.to_json()}
        say = {"type": "say", "t": round(sc.speech_start, 6), "text": p.text}
        if getattr(p, "word_marks", None):
            say["words"] = [{"word": m.word, "t": round(sc.speech_start + m.start, 6)} for m in p.word_marks]
        events: list[tuple[float, int, dict]] = [(-1.0, 0, head), (sc.speech_start, 1, say)]
        for t, q in zip(tr.times, tr.positions):
            at = sc.motion_start + t
            events.append((at, 2, {"type": "sample", "t": round(at, 6), "positions": [round(x, 6) for x in q]}))
        events.append((sc.end, 3, {"type": "end", "t": round(sc.end, 6)}))
        events.sort(key=lambda e: (e[0], e[1]))
        return [(max(t, 0.0), d) for t, _, d in events]

    def play(self, performance: Any, *, realtime: bool | None = None) -> None:
        rt = self.realtime if realtime is None else realtime
        t0 = time.perf_counter()
        for t, d in self.lines(performance):
            if rt:
                _sleep_until(t0, t)
            if d["type"] == "say":
                self.speech.start_performance(performance)
            self.out.write(json.dumps(d, separators=(",", ":")) + "\n")
            if rt:
                self.out.flush()
        self.out.flush()
        if rt:
            self.speech.wait()

    def close(self) -> None:
        if self._own:
            self.out.close()


# -- NAOqi ------------------------------------------------------------------------------------


def bookmarked_text(text: str, words: "list[str] | None" = None) -> str:
    """``text`` for ALTextToSpeech with ``\\mrk=N\\`` before its N-th word (1-based):
    ``words`` found in order in the text (a TTS's word marks), else its whitespace words.
    Backslashes in ``text`` are dropped: NAOqi reads ``\\...\\`` as a control tag."""
    import re

    clean = text.replace("\\", " ")
    spans: list[int] = []
    if words:
        cur = 0
        for w in words:
            i = clean.find(w.replace("\\", " "), cur)
            if i < 0:
                continue
            spans.append(i)
            cur = i + len(w)
    else:
        spans = [m.start() for m in re.finditer(r"\S+", clean)]
    out, prev = [], 0
    for n, i in enumerate(spans, 1):
        out.append(clean[prev:i])
        out.append(f"\\mrk={n}\\ ")
        prev = i
    out.append(clean[prev:])
    return "".join(out)



def _reachable(url: str, timeout: float = 3.0) -> None:
    """RUN-E011 unless something accepts TCP connections at ``tcp://HOST:PORT``."""
    import socket
    from urllib.parse import urlsplit

    parts = urlsplit(url)
    if parts.scheme != "tcp" or not parts.hostname or parts.port is None:
        raise _err("RUN-E011", f"cannot connect to NAOqi at {url}: expected tcp://HOST:PORT")
    try:
        socket.create_connection((parts.hostname, parts.port), timeout=timeout).close()
    except OSError as e:
        raise _err("RUN-E011", f"cannot connect to NAOqi at {url}: {e.strerror or e}",
                   "is the robot (or `laban naoqi-sim`) running and reachable on that port?") from None


class NaoqiDriver(Driver):
    """The robot's own motion and speech services through the ``qi`` SDK.

    ``url``: ``tcp://ROBOT:9559``. ``qi_module``/``session``: inject the SDK or a
    connected session (tests pass a recorded-call fake). Calls, per performance::

        ALMotion.angleInterpolation(names, angleLists, [0.5]*, True)   # go to the start pose
        ALMotion.angleInterpolation(names, angleLists, timeLists, True, _async=True)
        ALTextToSpeech.say(tts_text, _async=True)
        (future.value() on both)

    ``tts_text`` is the text with a NAOqi bookmark ``\\mrk=N\\`` before word N (1-based,
    the performance's word marks when it has them, else the text's words), so an
    application watching ``ALTextToSpeech/CurrentBookMark`` sees each word as the robot
    says it; backslashes of the user's text are removed (they would be NAOqi tags).

    The one that starts later is issued after a sleep; the other's start is folded into
    the call (motion: times shifted by ``motion_start``)."""

    name = "naoqi"
    START_POSE_TIME = 0.5  # [s] to reach the gesture's first pose before the clock starts

    def __init__(self, url: str = "tcp://127.0.0.1:9559", *, qi_module: Any = None, session: Any = None) -> None:
        if session is None:
            if qi_module is None:
                try:
                    import qi as qi_module  # type: ignore[import-not-found]
                except ImportError:
                    raise _err("RUN-E010", "the naoqi driver needs the NAOqi Python SDK (module `qi`)",
                               "pip install qi (on the robot's network), or use --driver jsonl / mujoco") from None
            _reachable(url)  # before qi: its connect to a closed port can abort the process
            session = qi_module.Session()
            try:
                session.connect(url)
            except Exception as e:  # the SDK raises RuntimeError for an unreachable robot
                raise _err("RUN-E011", f"cannot connect to NAOqi at {url}: {e}") from None
        self.session = session
        self.motion = session.service("ALMotion")
        self.tts = session.service("ALTextToSpeech")

    def calls(self, p: Any) -> dict[str, Any]:
        """The ``angleInterpolation`` arguments: each joint's trajectory samples after t = 0
        as keys (on the performance clock), not only the key frames, less the samples
        inside a hold (a joint that does not move needs only the hold's two ends). NAOqi's
        own interpolation between sparse key frames would take another path than the one
        the compiler checked against the joint, velocity and self-collision limits."""
        tr = p.trajectory
        shift = p.schedule.motion_start
        times = [t for t in tr.times if t > 1e-9]
        first = len(tr.times) - len(times)
        names, angle_lists, time_lists = [], [], []
        for j, name in enumerate(tr.joints):
            q = [row[j] for row in tr.positions]
            keep = [i for i in range(first, len(q))
                    if i == len(q) - 1 or i == first or not (abs(q[i] - q[i - 1]) < 1e-9 and abs(q[i + 1] - q[i]) < 1e-9)]
            if not keep:  # a trajectory of one sample: hold it
                keep, stamp = [len(q) - 1], [round(max(tr.duration, 0.02) + shift, 6)]
            else:
                stamp = [round(tr.times[i] + shift, 6) for i in keep]
            names.append(name)
            angle_lists.append([round(q[i], 6) for i in keep])
            time_lists.append(stamp)
        start = [[round(float(x), 6)] for x in tr.positions[0]] if tr.positions else []
        return {"names": names, "angleLists": angle_lists, "timeLists": time_lists, "start": start,
                "tts_text": bookmarked_text(p.text, [m.word for m in getattr(p, "word_marks", None) or []])}

    def play(self, performance: Any, **_: Any) -> None:
        c = self.calls(performance)
        sc = performance.schedule
        self.motion.angleInterpolation(c["names"], c["start"], [[self.START_POSE_TIME]] * len(c["names"]), True)
        if sc.speech_start > 0:
            motion = self.motion.angleInterpolation(c["names"], c["angleLists"], c["timeLists"], True, _async=True)
            t0 = time.perf_counter()  # the call is sent: the clock starts (marshalling is not on it)
            _sleep_until(t0, sc.speech_start)
            speech = self.tts.say(c["tts_text"], _async=True)
        else:
            speech = self.tts.say(c["tts_text"], _async=True)
            motion = self.motion.angleInterpolation(c["names"], c["angleLists"], c["timeLists"], True, _async=True)
        for fut in (motion, speech):
            if hasattr(fut, "value"):
                fut.value()

    def close(self) -> None:
        close = getattr(self.session, "close", None)
        if callable(close):
            close()


# -- MuJoCo ----------------------------------------------------------------------------------


class MujocoDriver(Driver):
    """The trajectory on the MuJoCo model of the robot, stepped in real time.

    Reuses ``laban.backends.verify`` (model building, controller, reference
    interpolation). ``realtime``: pace the stepping to the wall clock (False: as fast as
    possible). ``render``: an .mp4/.gif path to record (offscreen, EGL). After ``play``,
    ``last`` holds ``{"times", "q", "q_ref", "joints", "realtime_lag_max"}``."""

    name = "mujoco"
    FRAME = 0.02  # [s] stepping chunk between wall-clock checks

    def __init__(self, robot: Any, *, realtime: bool = True, speech: Speech | None = None, render: str | None = None,
                 size: tuple[int, int] = (480, 640), fps: int = 25) -> None:
        from laban.backends.robots import get_robot

        self.robot = get_robot(robot)
        self.realtime, self.render_path, self.size, self.fps = realtime, render, size, fps
        self.speech = speech or NullSpeech()
        from laban.backends.simmodel import select_gl, sim_model_for

        select_gl()  # offscreen GL is chosen when mujoco is first imported: EGL unless set
        self.sm = sim_model_for(self.robot)
        self.last: dict[str, Any] = {}

    def play(self, performance: Any, *, realtime: bool | None = None) -> None:
        import mujoco
        import numpy as np

        from laban.backends.playback import reference

        rt = self.realtime if realtime is None else realtime
        sm, tr, sc = self.sm, performance.trajectory, performance.schedule
        m = sm.model
        d = mujoco.MjData(m)
        dt = sm.timestep
        end = sc.end
        n = int(np.ceil(end / dt))
        # reference on the performance clock: hold the first pose until motion_start
        t_motion = np.clip(np.arange(n) * dt - sc.motion_start, 0.0, None)
        q_ref, qd_ref = reference(sm, tr, t_motion)
        ff = sm.controller.velocity_feedforward
        ctrl = q_ref + ((sm.kv + sm.damping) / sm.kp) * qd_ref if ff else q_ref
        d.qpos[sm.qpos_adr] = q_ref[0]
        mujoco.mj_forward(m, d)
        per = max(1, int(round(self.FRAME / dt)))
        times, qs, lag = [0.0], [d.qpos[sm.qpos_adr].copy()], 0.0
        speech_started = False
        t0 = time.perf_counter()
        for k0 in range(0, n, per):
            if not speech_started and k0 * dt >= sc.speech_start:
                self.speech.start_performance(performance)
                speech_started = True
            for k in range(k0, min(n, k0 + per)):
                d.ctrl[:] = ctrl[k]
                mujoco.mj_step(m, d)
            times.append(d.time)
            qs.append(d.qpos[sm.qpos_adr].copy())
            if rt:
                lag = max(lag, time.perf_counter() - t0 - d.time)
                _sleep_until(t0, d.time)
        if not speech_started:
            self.speech.start_performance(performance)
        if rt:
            self.speech.wait()
        T, Qs = np.asarray(times), np.asarray(qs)
        q_ref_at, _ = reference(sm, tr, np.clip(T - sc.motion_start, 0.0, None))
        self.last = {"times": T, "q": Qs, "q_ref": q_ref_at, "joints": list(sm.joints),
                     "realtime_lag_max": lag, "wall": time.perf_counter() - t0}
        if self.render_path:
            self._render(performance, T, Qs, q_ref_at)

    def _render(self, p: Any, T: Any, Q: Any, Q_ref: Any) -> None:
        """The recorded states through the verification renderer (its camera, colours and
        symbol captions), on the performance clock."""
        from dataclasses import replace

        import numpy as np

        from laban.backends.trajectory import Keyframe
        from laban.backends.playback import SimResult
        from laban.backends.verify.render import render_frames

        shift = p.schedule.motion_start
        tr = p.trajectory
        if shift:
            tr = replace(tr, keyframes=[Keyframe(k.time + shift, k.positions, k.symbols) for k in tr.keyframes])
        zeros = np.zeros_like(Q)
        sim = SimResult(T, Q_ref, zeros, Q, zeros, zeros, 0.0)
        h, w = self.size
        frames = render_frames(self.sm, tr, sim, list(np.arange(0.0, float(T[-1]), 1.0 / self.fps)), width=w, height=h)
        self._write_video(frames)
        if getattr(p, "speech", None) is not None and not self.render_path.endswith(".gif"):
            from .media import mux_audio

            mux_audio(self.render_path, p.wav(), self.render_path)  # the speech on the video's clock

    def _write_video(self, frames: list) -> None:
        try:
            import imageio.v2 as imageio
        except ImportError:
            raise _err("RUN-E013", "--render needs imageio and imageio-ffmpeg", "pip install 'laban[media]'") from None
        if self.render_path.endswith(".gif"):
            imageio.mimsave(self.render_path, frames, duration=1.0 / self.fps)
            return
        with imageio.get_writer(self.render_path, fps=self.fps, macro_block_size=1) as w:
            for f in frames:
                w.append_data(f)


DRIVERS: dict[str, type[Driver]] = {"mujoco": MujocoDriver, "naoqi": NaoqiDriver, "jsonl": JsonlDriver}


def get_driver(name: str, robot: Any = "pepper", **options: Any) -> Driver:
    """The driver called ``name``; LabanError listing the drivers otherwise.

    Options: mujoco ``realtime, speech, render``; naoqi ``url, qi_module, session``;
    jsonl ``out, realtime, speech``."""
    if name == "mujoco":
        return MujocoDriver(robot, **options)
    if name == "naoqi":
        return NaoqiDriver(**options)
    if name == "jsonl":
        return JsonlDriver(**options)
    close = difflib.get_close_matches(name, list(DRIVERS), n=1)
    raise _err("RUN-E009", f"unknown driver {name!r}; drivers are {', '.join(DRIVERS)}",
               f"did you mean {close[0]!r}?" if close else None)
