"""The service's speech: ``POST /v1/speech`` (WAV + word times) and the word timings and
aligned timeline that ``POST /v1/gesture`` returns when asked. Kept out of server.py,
which only declares the routes and their models.

Synthesis is espeak-ng's library (one at a time per process, behind its lock); the
aligned timeline runs on the service's one compile thread (an
:class:`~laban.backends.runtime.edge.EdgeRuntime` per robot, its engine unused: the
service's own stateless choice is what gets timed)."""

from __future__ import annotations

import base64
import json
import threading
from typing import Any

from . import synth_worker

__all__ = ["speech_body", "timing_fields", "SpeechUnavailable"]


class SpeechUnavailable(Exception):
    """espeak-ng's library is not installed on the service (503)."""


def speech_body(text: str, voice: str, rate: int, pitch: int, fmt: str) -> tuple[bytes, str]:
    """(body, media type): the synthesis as JSON (``wav_base64`` + timings) or a WAV file.
    LabanError RUN-E04x for bad text or options; SpeechUnavailable without the library."""
    from . import espeak

    espeak.check_text(text)
    if not espeak.available():
        raise SpeechUnavailable(espeak.unavailable_reason())
    s = synth_worker.synthesize(text, voice=voice, rate=rate, pitch=pitch)  # a crash there is not ours
    if fmt == "wav":
        return s.to_wav(), "audio/wav"
    d = s.to_json()
    d["wav_base64"] = base64.b64encode(s.to_wav()).decode("ascii")
    return json.dumps(d).encode(), "application/json"


_RUNTIMES: dict[str, Any] = {}
_LOCK = threading.Lock()


def _runtime(robot: str) -> Any:
    with _LOCK:
        rt = _RUNTIMES.get(robot)
        if rt is None:
            from .edge import EdgeRuntime

            rt = _RUNTIMES[robot] = EdgeRuntime(robot, speak=True, warm=False)
            rt.synthesize = _isolated(rt)  # the service's speech runs in the child process
        return rt


def _isolated(rt: Any) -> Any:
    def synthesize(text: str, diags: Any = None, *, stress: bool = True) -> Any:
        from . import espeak

        espeak.check_text(text)
        if not espeak.available():
            raise SpeechUnavailable(espeak.unavailable_reason())
        return synth_worker.synthesize(text, voice=rt.voice, rate=int(min(max(round(rt.wpm), 80), 450)), pitch=rt.pitch,
                                       stress=stress)

    return synthesize


def timing_fields(text: str, sel: dict[str, Any], lab: str, robot: str | None, voice: str, rate: int,
                  pitch: int) -> dict[str, Any]:
    """``{"words": [...], "timeline": {...} | None}`` for ``/v1/gesture`` with
    ``timings: true``: espeak-ng's word times, and with a ``robot`` the performance
    timeline (schedule, strokes, trajectory) with the stroke on the trigger word."""
    from . import espeak

    espeak.check_text(text)
    if not espeak.available():
        raise SpeechUnavailable(espeak.unavailable_reason())
    if robot is None:
        s = synth_worker.synthesize(text, voice=voice, rate=rate, pitch=pitch)
        return {"words": [w.to_json() for w in s.words], "speech_duration": round(s.duration, 4), "timeline": None}
    rt = _runtime(robot)
    rt.voice, rt.pitch, rt.wpm = voice, pitch, float(rate)
    p = rt.perform_score(text, sel, lab, speak=True)
    tl = p.timeline()
    return {"words": tl["words"], "speech_duration": round(p.speech.duration, 4) if p.speech else None, "timeline": tl}
