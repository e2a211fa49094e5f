"""The edge runtime: text in, a timed robot performance out.

    >>> from laban.backends.runtime import EdgeRuntime
    >>> rt = EdgeRuntime(robot="pepper")                       # doctest: +SKIP
    >>> p = rt.perform("Hello, nice to meet you")              # doctest: +SKIP
    >>> p.gesture, round(p.schedule.stroke_time, 2)            # doctest: +SKIP
    ('hello', 1.1)

Stages of :meth:`EdgeRuntime.perform`, each a small function:

    choose (local engine, or the server with a local fallback) -> score (cached by
    gesture and seed, or by the hash of the server's text) -> compile (LRU keyed by score
    hash, robot, seed and rate) -> time (open-loop from words per minute, or synchronized
    on word marks) -> scale the trajectory, never past a velocity limit -> check_limits.

Only the edge knows the robot: whatever the server sends is recompiled here, and every
trajectory is checked against the robot's limits again right before a driver gets it.
"""

from __future__ import annotations

import hashlib
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Sequence

from laban.lang.errors import Diagnostic, LabanError, Severity

from .cache import LRUCache
from .timing import (
    DEFAULT_WPM,
    WordMark,
    estimate_utterance,
    find_trigger,
    min_scale,
    parse_word_marks,
    scale_trajectory,
    stroke_keyframe,
    stroke_pose,
    utterance_end,
)

__all__ = ["EdgeRuntime", "Performance", "Schedule", "CompiledGesture", "score_hash"]


def score_hash(lab_text: str) -> str:
    return hashlib.sha256(lab_text.encode()).hexdigest()[:32]


@dataclass(frozen=True)
class Schedule:
    """When things happen [s] on the performance clock (0 = the moment ``play`` starts).

    ``stroke_time``: when the key pose of greatest extent is reached; ``trigger_time``:
    when the trigger word is spoken (synchronized mode; None in open-loop mode).
    ``scale``: the gesture's time scale relative to its compiled timing (> 1 slower)."""

    mode: str
    speech_start: float
    motion_start: float
    stroke_time: float
    speech_duration: float
    motion_duration: float
    scale: float
    trigger_word: str | None = None
    trigger_time: float | None = None

    @property
    def end(self) -> float:
        return max(self.speech_start + self.speech_duration, self.motion_start + self.motion_duration)

    def to_json(self) -> dict[str, Any]:
        r = lambda v: None if v is None else round(v, 4)  # noqa: E731
        return {"mode": self.mode, "speech_start": r(self.speech_start), "motion_start": r(self.motion_start),
                "stroke_time": r(self.stroke_time), "speech_duration": r(self.speech_duration),
                "motion_duration": r(self.motion_duration), "scale": r(self.scale),
                "trigger_word": self.trigger_word, "trigger_time": r(self.trigger_time)}


@dataclass
class Performance:
    """One sentence, ready for a driver."""

    text: str
    concept: str
    gesture: str
    trigger_word: str | None
    rule: str
    trajectory: Any  # laban.backends.trajectory.Trajectory
    schedule: Schedule
    word_marks: list[WordMark] = field(default_factory=list)
    diagnostics: list[Diagnostic] = field(default_factory=list)
    source: str = "local"  # "local" engine or "server"
    cache_hit: bool = False
    timings_ms: dict[str, float] = field(default_factory=dict)
    speech: Any = None  # laban.backends.runtime.espeak.Synthesis when the edge synthesized the speech
    strokes: list[dict[str, Any]] = field(default_factory=list)  # [{"time", "word", "word_time", "keyframe"}]

    def timeline(self) -> dict[str, Any]:
        """The performance on one clock [s] (0 = ``play`` starts): the words with their
        times, the strokes, the schedule and the joint trajectory (its times from
        ``motion_start``)."""
        s = self.schedule
        words = []
        for i, m in enumerate(self.word_marks):
            w: dict[str, Any] = {"word": m.word, "start": round(s.speech_start + m.start, 4),
                                 "end": None if m.end is None else round(s.speech_start + m.end, 4)}
            if self.speech is not None and i < len(self.speech.words) and self.speech.words[i].stressed is not None:
                w["stressed"] = self.speech.words[i].stressed
            words.append(w)
        d = self.to_json(trajectory=True)
        d["words"] = words
        d["strokes"] = self.strokes
        d["audio"] = None if self.speech is None else {
            "start": round(s.speech_start, 4), "duration": round(self.speech.duration, 4),
            "sample_rate": self.speech.sample_rate, "voice": self.speech.voice, "rate_wpm": self.speech.rate_wpm}
        return d

    def wav(self) -> bytes:
        """The speech as a WAV file on the performance clock (silence until ``speech_start``)."""
        if self.speech is None:
            raise LabanError(_diag("RUN-E030", Severity.ERROR, "this performance has no synthesized speech",
                                   "perform with speak=True (espeak-ng installed)"))
        return self.speech.to_wav(lead=self.schedule.speech_start)

    def to_json(self, *, trajectory: bool = False) -> dict[str, Any]:
        d: dict[str, Any] = {
            "text": self.text, "concept": self.concept, "gesture": self.gesture,
            "trigger_word": self.trigger_word, "rule": self.rule, "robot": self.trajectory.robot,
            "schedule": self.schedule.to_json(), "source": self.source, "cache_hit": self.cache_hit,
            "diagnostics": [{"code": x.code, "severity": x.severity.value, "message": x.message} for x in self.diagnostics],
            "timings_ms": {k: round(v, 3) for k, v in self.timings_ms.items()},
        }
        if trajectory:
            d["trajectory"] = self.trajectory.to_dict()
        return d


@dataclass(frozen=True)
class CompiledGesture:
    """A compiled trajectory at its own timing plus what retiming needs (numpy samples,
    the fastest allowed scale, the stroke key frame)."""

    trajectory: Any
    T: Any
    Q: Any
    V: Any
    k_min: float
    k_min_joint: str | None
    stroke_index: int  # key frame index in the trajectory
    stroke_time: float  # [s] in the trajectory's own timing
    compile_ms: float


def _diag(code: str, sev: Severity, msg: str, hint: str | None = None) -> Diagnostic:
    return Diagnostic(code, sev, msg, None, hint)


class EdgeRuntime:
    """The compiler embedded beside one robot.

    robot: bundled name, robot.toml path or Robot. engine: ``default`` or ``paper``.
    seed: None = deterministic choices, else reproducible draws (also the seed of the
    scores' variation blocks). wpm: [words/min] for open-loop timing. rate: [Hz] of the
    trajectories. cache_size: compiled gestures kept (LRU). precompile: compile the whole
    library at start-up (True) or lazily (False). server: URL of `laban serve` to ask
    first; server_timeout [s] before falling back to the local engine; server_retry [s]:
    after a failed ask, the edge chooses locally until ``server_retry`` after the moment
    that ask went out, then its next utterance asks again (so a dead server costs one
    timeout, not one per sentence, and a server that is back is used by every utterance
    that starts ``server_retry`` after it answers: an ask that went out before it was
    back was refused at once); server_token: the server's
    bearer token (``laban serve --token-file``). max_stretch: cap on
    how much slower than compiled a gesture may be stretched (None = fit the utterance in
    open loop; each part at most ``align.DEFAULT_MAX_STRETCH`` when aligned to words).
    speak: synthesize every sentence with espeak-ng (voice, ``wpm``, pitch) and align the
    gesture to its real word times; without the library, open loop (said once, RUN-N006).
    """

    def __init__(self, robot: Any = "pepper", *, engine: str = "default", seed: int | None = None,
                 wpm: float = DEFAULT_WPM, rate: float = 50.0, cache_size: int = 256,
                 precompile: bool | Sequence[str] = False, server: str | None = None,
                 server_timeout: float = 0.3, server_retry: float = 5.0, max_stretch: float | None = None,
                 warm: bool = True, speak: bool = False, voice: str = "en", pitch: int = 50,
                 server_token: str | None = None) -> None:
        from laban.backends.robots import get_robot

        if not (wpm > 0 and wpm < 2000):
            raise LabanError(_diag("RUN-E003", Severity.ERROR, f"wpm must be in (0, 2000), got {wpm}"))
        if max_stretch is not None and max_stretch < 1:
            raise LabanError(_diag("RUN-E003", Severity.ERROR, f"max_stretch must be >= 1, got {max_stretch}"))
        self.robot = get_robot(robot)
        self.engine_name, self.seed, self.wpm, self.rate = engine, seed, float(wpm), float(rate)
        self.variation_seed = 0 if seed is None else int(seed)
        self.max_stretch = max_stretch
        self.speak, self.voice, self.pitch = bool(speak), voice, pitch
        self._no_tts_said = False
        self._beat: str | None = None
        self.cache: LRUCache[CompiledGesture] = LRUCache(cache_size)
        self._scores: LRUCache[tuple[Any, str]] = LRUCache(max(cache_size, 128))
        self._strokes: LRUCache[tuple] = LRUCache(max(cache_size, 128))  # stroke_pose by score hash
        self._lock = threading.RLock()  # the engine's history and the IK solver are not thread-safe
        self._gesturer = None
        self.client = None
        self.server_retry = float(server_retry)
        self._server_down_until = 0.0
        if server:
            from .client import GestureClient

            self.client = GestureClient(server, timeout=server_timeout, token=server_token)
        import numpy as np

        names = list(self.robot.joints)
        self._vmax = np.array([self.robot.limits[j].velocity for j in names])
        self._amax = np.array([self.robot.limits[j].acceleration for j in names])
        if warm:  # the first sentence should not pay for loading the engine and the IK model
            self.gesturer.engine.warm()
            from laban.backends.compile import compile_score
            from laban.stdlib_gestures import library

            names = library().names()
            if names:
                with self._lock:
                    compile_score(self.library_score(names[0])[0], self.robot, rate=self.rate)
        if precompile:
            self.precompile(None if precompile is True else list(precompile))

    # -- parts --------------------------------------------------------------------------
    @property
    def gesturer(self):
        if self._gesturer is None:
            from laban.stdlib_gestures.engine import Gesturer, get_engine

            self._gesturer = Gesturer(get_engine(self.engine_name), seed=self.seed)
        return self._gesturer

    def library_score(self, gesture: str) -> tuple[Any, str]:
        """(flat IR score, hash) of a library gesture at the runtime's variation seed."""
        def make():
            from laban.compiler.emit import score_to_lab
            from laban.stdlib_gestures import library

            score = library().get(gesture, seed=self.variation_seed)
            return score, score_hash(score_to_lab(score))

        return self._scores.get_or_make(("lib", gesture, self.variation_seed), make)[0]

    def text_score(self, lab: str, filename: str = "<server>") -> tuple[Any, str]:
        """(flat IR score, hash) of .lab text (what a server sends)."""
        h = score_hash(lab)

        def make():
            from laban.compiler.pipeline import score_from_source

            from .limits import check_score, check_source

            check_source(lab, filename)  # a few bytes can ask for millions of symbols: refuse before building
            score = score_from_source(lab, filename, seed=self.variation_seed)
            check_score(score, rate=self.rate)
            return score, h

        return self._scores.get_or_make(("text", h), make)[0]

    def compiled(self, score: Any, h: str) -> tuple[CompiledGesture, bool]:
        """The compiled gesture for ``score`` from the cache, or compiled now. (value, hit)"""
        key = (h, self.robot.name, self.variation_seed, self.rate)
        return self.cache.get_or_make(key, lambda: self._compile(score, h))

    RETIME_STEP = 0.05  # [s] granularity of retimed compiles (so they cache)

    def _compile(self, score: Any, h: str, base: Any = None) -> CompiledGesture:
        """``score`` compiled; ``base``: the score of hash ``h`` it was retimed from (else
        ``score`` is that score)."""
        from laban.backends.compile import compile_score

        t0 = time.perf_counter()
        with self._lock:
            traj = compile_score(score, self.robot, rate=self.rate)
        T, Q, V = traj.sample_arrays()  # the compiler's arrays (its lists are never made here)
        k_min, j = min_scale(T, V, self._vmax, self._amax)
        idx, t_pose, _, arriving = self._stroke_pose(base if base is not None else score, h)
        if base is not None and base.duration:  # the stroke pose's time in the retimed score
            t_pose *= score.timing.to_seconds(score.duration) / base.timing.to_seconds(base.duration)
        kf = stroke_keyframe(traj, idx, t_pose, arriving, score.timing.to_seconds(score.duration))
        stroke_t = traj.keyframes[kf].time if traj.keyframes else 0.0
        return CompiledGesture(traj, T, Q, V, k_min, None if j is None else traj.joints[j], kf, stroke_t,
                               (time.perf_counter() - t0) * 1000)

    def precompile(self, names: Sequence[str] | None = None) -> int:
        """Compile library gestures (all of them by default) into the cache; returns how
        many. The cache keeps at most ``cache_size`` of them."""
        from laban.stdlib_gestures import library

        names = list(names) if names is not None else library().names()
        for n in names:
            self.compiled(*self.library_score(n))
        return len(names)

    # -- choose ---------------------------------------------------------------------------
    def choose(self, text: str) -> tuple[dict[str, Any], Any, str, str, list[Diagnostic]]:
        """(selection dict, score, hash, source, diagnostics): the server's answer when a
        server is set and answers in time with a score that builds, else the local engine."""
        diags: list[Diagnostic] = []
        if self.client is not None and time.monotonic() < self._server_down_until:
            diags.append(_diag("RUN-W003", Severity.WARNING,
                               f"{self.client.url} failed recently: the local engine chose the gesture"))
        elif self.client is not None:
            from .client import ServerUnavailable

            asked = time.monotonic()  # the back-off counts from the ask, not from when its failure was seen
            try:
                reply = self.client.gesture(text, self.seed)
                score, h = self.text_score(reply["score_lab"])
                sel = {k: reply.get(k) for k in ("concept", "gesture", "trigger_word")}
                sel["rule"] = str(reply.get("rule") or "server")
                return sel, score, h, "server", diags
            except ServerUnavailable as e:
                self._server_down_until = asked + self.server_retry
                diags.append(_diag("RUN-W003", Severity.WARNING, f"{e}: the local engine chose the gesture"))
            except LabanError as e:
                first = e.diagnostics[0] if e.diagnostics else None
                diags.append(_diag("RUN-W004", Severity.WARNING,
                                   f"the server's score does not build ({first.code if first else '?'}: "
                                   f"{first.message if first else e}): the local engine chose the gesture"))
        with self._lock:
            s = self.gesturer.say(text)
        score, h = self.library_score(s.gesture)
        return ({"concept": s.concept, "gesture": s.gesture, "trigger_word": s.trigger_word, "rule": s.rule},
                score, h, "local", diags)

    # -- perform ---------------------------------------------------------------------------
    def perform(self, text: str, *, word_times: Any = None, speak: bool | None = None) -> Performance:
        """Choose, compile and time the gesture for ``text``.

        word_times: None (open-loop: speech and motion start together, the gesture
        retimed to the estimated utterance length at ``wpm``) or the utterance's word
        marks ``[(word, start[, end]), ...]`` [s] from the TTS (synchronized: the stroke
        lands on the trigger word, see :mod:`.align`). speak: synthesize ``text`` with
        espeak-ng and align to its word times (default: the runtime's ``speak``)."""
        if not isinstance(text, str):
            raise LabanError(_diag("RUN-E001", Severity.ERROR, f"text must be a string, got {type(text).__name__}"))
        try:
            marks = parse_word_marks(word_times)
        except ValueError as e:
            raise LabanError(_diag("RUN-E002", Severity.ERROR, str(e),
                                   "word_times: [(word, start_s), ...] or [{'word', 'start', 'end'}], starts increasing"))
        t0 = time.perf_counter()
        diags: list[Diagnostic] = []
        if (self.speak if speak is None else speak) and word_times is None:
            from . import espeak

            espeak.check_text(text)  # bad text is refused before anything is chosen
            sel, score, h, source, more = self.choose(text)
            ts = time.perf_counter()
            synth = self.synthesize(text, diags, stress=self._is_beat(sel.get("concept")))
            if synth is not None:
                marks = [WordMark(w.word, w.start, w.end) for w in synth.words]
            t1 = time.perf_counter()
            diags.extend(more)
            # on the clock of _timed: the synthesis first, then the choice (it ran first here)
            return self._timed(text, sel, score, h, source, marks, synth, diags, (t0, t0 + (t1 - ts), t1))
        sel, score, h, source, more = self.choose(text)
        diags.extend(more)
        t1 = time.perf_counter()
        return self._timed(text, sel, score, h, source, marks, None, diags, (t0, t0, t1))

    def perform_score(self, text: str, sel: dict[str, Any], lab: str, *, speak: bool = True) -> Performance:
        """Time an already chosen gesture (``lab``: its score as .lab text; ``sel``:
        ``concept, gesture, trigger_word, rule``) to ``text``, spoken with espeak-ng when
        ``speak`` (what the service's ``/v1/gesture`` timeline does: no engine history)."""
        t0 = time.perf_counter()
        diags: list[Diagnostic] = []
        sel = {"concept": sel.get("concept"), "gesture": sel.get("gesture"), "trigger_word": sel.get("trigger_word"),
               "rule": str(sel.get("rule") or "given")}
        synth = self.synthesize(text, diags, stress=self._is_beat(sel["concept"])) if speak else None
        marks = [WordMark(w.word, w.start, w.end) for w in synth.words] if synth is not None else []
        ts = time.perf_counter()
        score, h = self.text_score(lab)
        return self._timed(text, sel, score, h, "given", marks, synth, diags, (t0, ts, time.perf_counter()))

    def _timed(self, text: str, sel: dict[str, Any], score: Any, h: str, source: str, marks: list[WordMark],
               synth: Any, diags: list[Diagnostic], clock: tuple[float, float, float]) -> Performance:
        t0, ts, t1 = clock
        trig = self._trigger(sel, marks, diags)
        if marks:
            cg, hit = self.compiled(score, h)
            t2 = time.perf_counter()
            schedule, traj, strokes = self._aligned(sel, cg, marks, trig, synth, diags)
        else:
            d_score = score.timing.to_seconds(score.duration)
            want = self._wanted_scale(text, d_score, self.score_stroke(score, h), marks, trig)
            if want < 0.99 and d_score > 0:
                # Faster than written: retime the score and let the compiler compress move by
                # move (only moves that would break a limit keep their speed, ROB-W002).
                cg, hit = self.compiled_at(score, h, want * d_score)
            else:  # as written or slower: the cached compile, scaled uniformly (exact)
                cg, hit = self.compiled(score, h)
            t2 = time.perf_counter()
            schedule, k = self._schedule(text, cg, marks, trig, diags)
            traj = scale_trajectory(cg.trajectory, k, T=cg.T, Q=cg.Q, V=cg.V)
            strokes = [{"time": round(schedule.stroke_time, 4), "word": None, "word_time": None,
                        "keyframe": cg.stroke_index}]
        traj = self._checked(traj, score, diags)
        t3 = time.perf_counter()
        timings = {"speech": (ts - t0) * 1000, "choose": (t1 - ts) * 1000, "compile": (t2 - t1) * 1000,
                   "time": (t3 - t2) * 1000, "total": (t3 - t0) * 1000}
        return Performance(text, sel["concept"], sel["gesture"], sel["trigger_word"], sel["rule"], traj, schedule,
                           marks, diags, source, hit, timings, synth, strokes)

    def synthesize(self, text: str, diags: list[Diagnostic] | None = None, *, stress: bool = True) -> Any:
        """espeak-ng's audio and word times for ``text`` at the runtime's voice, rate and
        pitch, or None when the library is missing (RUN-N006 the first time: open loop).
        Bad text (empty, too long, control characters) raises LabanError RUN-E04x."""
        from . import espeak

        espeak.check_text(text)
        if not espeak.available():
            if not self._no_tts_said and diags is not None:
                self._no_tts_said = True
                diags.append(_diag("RUN-N006", Severity.NOTE,
                                   f"no speech synthesis ({espeak.unavailable_reason()}): speech and motion run open "
                                   "loop from now on", "apt-get install espeak-ng libespeak-ng1"))
            return None
        return espeak.synthesize(text, voice=self.voice, rate=int(min(max(round(self.wpm), 80), 450)), pitch=self.pitch,
                                 stress=stress)

    def _is_beat(self, concept: str | None) -> bool:
        if self._beat is None:
            from laban.stdlib_gestures.engine.index import load_index

            self._beat = load_index().beat.name
        return concept == self._beat

    def _aligned(self, sel: dict, cg: CompiledGesture, marks: list[WordMark], trig: int | None, synth: Any,
                 diags: list[Diagnostic]) -> tuple[Schedule, Any, list[dict[str, Any]]]:
        """(schedule, warped trajectory, strokes) with the stroke on the trigger word, or a
        beat's strokes on stressed words (:func:`.align.align`)."""
        from .align import DEFAULT_MAX_STRETCH, align, beat_strokes
        from .espeak import stressed_words

        tr = cg.trajectory
        speech = utterance_end(marks, self.wpm)
        if tr.duration <= 0 or not tr.keyframes:
            sc = Schedule("synchronized", 0.0, 0.0, 0.0, speech, 0.0, 1.0, marks[trig or 0].word, marks[trig or 0].start)
            return sc, tr, []
        trig = trig or 0
        if self._is_beat(sel.get("concept")) and not sel.get("trigger_word"):
            from .align import segment_min_scale

            stressed = ([bool(w.stressed) for w in synth.words] if synth is not None and synth.words
                        and synth.words[0].stressed is not None else stressed_words([(m.word, m.start) for m in marks], []))
            kfs = beat_strokes(tr.keyframes, cg.stroke_index)
            s1 = tr.keyframes[kfs[0]].time
            fastest = segment_min_scale(cg.T, cg.V, 0.0, s1, self._vmax, self._amax)[0] * s1
            targets = [i for i in range(len(marks)) if stressed[i]] or [trig]
            # the first stressed word the preparation can reach without the speech waiting
            reach = [i for i in targets if marks[i].start >= fastest]
            targets = reach or targets[-1:]  # none: the latest, so the speech waits least
        else:
            targets, kfs = [trig], [cg.stroke_index]
        al = align(cg, marks, targets, kfs, vmax=self._vmax, amax=self._amax, joints=tr.joints,
                   max_stretch=self.max_stretch or DEFAULT_MAX_STRETCH, wpm=self.wpm)
        diags.extend(al.diagnostics)
        traj = al.warp(tr, T=cg.T, Q=cg.Q, V=cg.V)
        w0 = marks[al.anchors[0][1]]
        sc = Schedule("synchronized", al.speech_start, al.motion_start, al.stroke_times[0], speech, traj.duration,
                      traj.duration / tr.duration, w0.word, al.speech_start + w0.start)
        strokes = [{"time": round(t, 4), "word": marks[w].word, "word_time": round(at, 4), "keyframe": kf}
                   for (kf, w), t, at in zip(al.anchors, al.stroke_times, al.words_at)]
        return sc, traj, strokes

    def score_stroke(self, score: Any, h: str) -> float:
        """Time [s] of the stroke (key pose of greatest extent) in the score's own timing."""
        return self._stroke_pose(score, h)[1]

    def _stroke_pose(self, score: Any, h: str) -> tuple:
        """:func:`.timing.stroke_pose` of ``score`` (of hash ``h``), remembered: a miss
        asks for it twice (to time the score, then to find it in the compiled gesture)."""
        return self._strokes.get_or_make(h, lambda: stroke_pose(score))[0]

    def _trigger(self, sel: dict, marks: list[WordMark], diags: list[Diagnostic]) -> int | None:
        if not marks:
            return None
        i = find_trigger(marks, sel.get("trigger_word"))
        if i is None and not sel.get("trigger_word") and self._is_beat(sel.get("concept")):
            return 0  # a beat has no trigger: its strokes go on stressed words
        if i is None:
            why = f"trigger {sel['trigger_word']!r} is not among the word marks" if sel.get("trigger_word") else "no trigger word"
            diags.append(_diag("RUN-N002", Severity.NOTE, f"{why}: the stroke lands on the first word"))
            i = 0
        return i

    def _wanted_scale(self, text: str, d: float, s: float, marks: list[WordMark], trig: int | None) -> float:
        """The time scale that fits a gesture of duration ``d`` with its stroke at ``s``
        [s] to the speech, before the robot's limits have their say."""
        if d <= 0:
            return 1.0
        if not marks:
            return estimate_utterance(text, self.wpm) / d  # open loop: span the estimate
        want = utterance_end(marks, self.wpm) / d  # the gesture spans the utterance...
        t_trig = marks[trig or 0].start
        if s > 1e-6 and want * s > t_trig:
            want = t_trig / s  # ...unless its stroke would come after the trigger: faster, then
        return want

    def _schedule(self, text: str, cg: CompiledGesture, marks: list[WordMark], trig: int | None,
                  diags: list[Diagnostic]) -> tuple[Schedule, float]:
        """(schedule, time scale of ``cg``'s trajectory)."""
        d0, s0 = cg.trajectory.duration, cg.stroke_time
        mode = "synchronized" if marks else "open-loop"
        speech = utterance_end(marks, self.wpm) if marks else estimate_utterance(text, self.wpm)
        if d0 <= 0:
            return Schedule(mode, 0.0, 0.0, 0.0, speech, 0.0, 1.0), 1.0
        k = self._limit_scale(self._wanted_scale(text, d0, s0, marks, trig), cg, speech, diags)
        if not marks:
            return Schedule(mode, 0.0, 0.0, k * s0, speech, k * d0, k), k
        t_trig = marks[trig or 0].start
        motion_start = t_trig - k * s0
        speech_start = 0.0
        if motion_start < 0:  # the robot cannot get there in time: the speech waits for it
            speech_start, motion_start = -motion_start, 0.0
            diags.append(_diag("RUN-N003", Severity.NOTE,
                               f"speech starts {speech_start:.2f} s after the motion so the stroke lands on "
                               f"{marks[trig or 0].word!r}"))
        return (Schedule(mode, speech_start, motion_start, motion_start + k * s0, speech, k * d0, k,
                         marks[trig or 0].word, speech_start + t_trig), k)

    def _limit_scale(self, k: float, cg: CompiledGesture, speech: float, diags: list[Diagnostic]) -> float:
        if self.max_stretch is not None and k > self.max_stretch:
            k = self.max_stretch
        if k < cg.k_min:
            d0 = cg.trajectory.duration
            lim = self.robot.limits.get(cg.k_min_joint) if cg.k_min_joint else None
            why = f" ({cg.k_min_joint}: {lim.velocity:.2f} rad/s, {lim.acceleration:.1f} rad/s^2)" if lim else ""
            if k * d0 < cg.k_min * d0 - 0.01:
                diags.append(_diag(
                    "RUN-W001", Severity.WARNING,
                    f"{cg.trajectory.gesture} would have to last {k * d0:.2f} s to fit the speech ({speech:.2f} s); "
                    f"{self.robot.name} performs it in {cg.k_min * d0:.2f} s at the fastest{why}: slowed down",
                    "speak slower (wpm) or pick a shorter gesture"))
            k = cg.k_min
        return max(k, 1e-3)

    def compiled_at(self, score: Any, h: str, duration: float) -> tuple[CompiledGesture, bool]:
        """The gesture compiled from the score retimed to ``duration`` [s] (rounded to
        RETIME_STEP): the compiler then compresses every move that can go faster and
        slows only those that would break a limit (ROB-W002)."""
        from laban.compiler.passes.retime import retime

        step = self.RETIME_STEP
        d = max(step, round(duration / step) * step)
        key = (h, self.robot.name, self.variation_seed, self.rate, round(d, 6))
        return self.cache.get_or_make(key, lambda: self._compile(retime(score, d), h, base=score))

    def _checked(self, traj: Any, score: Any, diags: list[Diagnostic]) -> Any:
        from laban.backends.trajectory import check_limits

        if not check_limits(traj, self.robot):
            traj.diagnostics = list(traj.diagnostics) + diags
            return traj
        # interpolation grazed a limit: recompile the retimed score (the compiler slows
        # down move by move and checks its own output)
        from laban.backends.compile import compile_gesture

        diags.append(_diag("RUN-N004", Severity.NOTE, "scaled trajectory grazed a limit: recompiled at the new timing"))
        with self._lock:
            traj = compile_gesture(score, self.robot, rate=self.rate, target_duration=max(traj.duration, 1e-3))
        self.validate(traj)
        traj.diagnostics = list(traj.diagnostics) + diags
        return traj

    # -- play ---------------------------------------------------------------------------------
    def validate(self, traj: Any) -> None:
        """Raise LabanError RUN-E005 unless ``traj`` is for this robot and within its limits."""
        from laban.backends.trajectory import check_limits

        if getattr(traj, "robot", None) != self.robot.name:
            raise LabanError(_diag("RUN-E005", Severity.ERROR,
                                   f"trajectory is for {getattr(traj, 'robot', '?')!r}, this edge drives {self.robot.name!r}"))
        bad = check_limits(traj, self.robot)
        if bad:
            raise LabanError(_diag("RUN-E005", Severity.ERROR,
                                   f"refusing a trajectory beyond {self.robot.name}'s limits: "
                                   + "; ".join(str(b) for b in bad[:3])))

    def play(self, performance: Performance, driver: Any, **kw: Any) -> None:
        """Re-check the trajectory, then hand the performance to ``driver`` (blocking)."""
        self.validate(performance.trajectory)
        driver.play(performance, **kw)

    def say(self, text: str, driver: Any, *, word_times: Any = None) -> Performance:
        p = self.perform(text, word_times=word_times)
        self.play(p, driver)
        return p

    def stats(self) -> dict[str, Any]:
        return {"robot": self.robot.name, "cache": self.cache.stats(), "scores": self._scores.stats()}
