"""laban's own binding to espeak-ng's C library: audio, word times and marks.

No Python package wraps the library with its timing events (the wrappers run the
``espeak-ng`` program), so this is a small ctypes binding to ``libespeak-ng.so.1``
(Debian ``libespeak-ng1``). One call, :func:`synthesize`, returns a :class:`Synthesis`:
the 16-bit mono samples at the library's rate (22050 Hz), every spoken word with its
onset and end [s] in the audio, the SSML ``<mark>`` events, and which words espeak-ng
stressed. Nothing is downloaded; the voices are espeak-ng's own data files.

The library keeps process-wide state and runs one synthesis at a time: every call into
it holds one module lock. Its output varies slightly from call to call (a few samples,
a few milliseconds of word time), so the word times to align to are always those of the
audio that is played. User text is never markup: it is XML-escaped before it is
wrapped in the ``<speak>`` element laban builds (its only markup is the marks it puts
before words), so ``<mark name="x"/>`` typed by a user is spoken as text, never obeyed.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import io
import re
import threading
import wave
from dataclasses import dataclass, field
from typing import Any, Sequence

from laban.lang.errors import Diagnostic, LabanError, Severity

__all__ = ["stressed_words", "Synthesis", "SpokenWord", "Mark", "Voice", "synthesize", "available", "list_voices", "unavailable_reason",
           "MAX_TEXT_CHARS", "SAMPLE_RATE"]

MAX_TEXT_CHARS = 5000  # a robot's utterance; 100 kB of text is a mistake, not a sentence
SAMPLE_RATE = 22050  # [Hz] what espeak_Initialize reports for its voices
_LIB_NAMES = ("libespeak-ng.so.1", "libespeak-ng.so", "espeak-ng")

# espeak_EVENT_TYPE
_WORD, _SENTENCE, _MARK, _PLAY, _END, _TERMINATED, _PHONEME, _SAMPLERATE = range(1, 9)
_AUDIO_OUTPUT_SYNCHRONOUS = 2
_INITIALIZE_DONT_EXIT = 0x8000
_CHARS_UTF8, _SSML = 0x1, 0x10
_RATE, _VOLUME, _PITCH, _RANGE = 1, 2, 3, 4


class _Id(ctypes.Union):
    _fields_ = [("number", ctypes.c_int), ("name", ctypes.c_char_p), ("string", ctypes.c_char * 8)]


class _Event(ctypes.Structure):
    _fields_ = [("type", ctypes.c_int), ("unique_identifier", ctypes.c_uint), ("text_position", ctypes.c_int),
                ("length", ctypes.c_int), ("audio_position", ctypes.c_int), ("sample", ctypes.c_int),
                ("user_data", ctypes.c_void_p), ("id", _Id)]


class _VoiceStruct(ctypes.Structure):
    _fields_ = [("name", ctypes.c_char_p), ("languages", ctypes.c_char_p), ("identifier", ctypes.c_char_p),
                ("gender", ctypes.c_ubyte), ("age", ctypes.c_ubyte), ("variant", ctypes.c_ubyte),
                ("xx1", ctypes.c_ubyte), ("score", ctypes.c_int), ("spare", ctypes.c_void_p)]


_CALLBACK = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(ctypes.c_short), ctypes.c_int, ctypes.POINTER(_Event))


@dataclass(frozen=True)
class SpokenWord:
    """A word as espeak-ng spoke it: its text (sliced from the input), onset and end [s]
    in the audio, and whether espeak-ng gave it a primary stress in the sentence."""

    word: str
    start: float
    end: float
    stressed: bool | None = None  # None: not asked for (``synthesize(stress=False)``)

    def to_json(self) -> dict[str, Any]:
        return {"word": self.word, "start": round(self.start, 4), "end": round(self.end, 4), "stressed": self.stressed}


@dataclass(frozen=True)
class Mark:
    name: str
    time: float  # [s] in the audio


@dataclass(frozen=True)
class Voice:
    name: str
    identifier: str
    languages: str


@dataclass
class Synthesis:
    """Speech audio and its timing. ``samples``: 16-bit mono PCM (little-endian bytes)."""

    text: str
    samples: bytes
    sample_rate: int
    words: list[SpokenWord]
    marks: list[Mark] = field(default_factory=list)
    voice: str = "en"
    rate_wpm: int = 175
    pitch: int = 50

    @property
    def duration(self) -> float:
        return len(self.samples) / 2 / self.sample_rate

    def word_times(self) -> list[tuple[str, float, float]]:
        return [(w.word, w.start, w.end) for w in self.words]

    def to_wav(self, *, lead: float = 0.0) -> bytes:
        """The audio as a WAV file, after ``lead`` [s] of silence (the speech start on a
        performance clock)."""
        buf = io.BytesIO()
        with wave.open(buf, "wb") as w:
            w.setnchannels(1)
            w.setsampwidth(2)
            w.setframerate(self.sample_rate)
            w.writeframes(b"\0\0" * int(round(max(lead, 0.0) * self.sample_rate)) + self.samples)
        return buf.getvalue()

    def to_json(self) -> dict[str, Any]:
        return {"text": self.text, "sample_rate": self.sample_rate, "duration": round(self.duration, 4),
                "voice": self.voice, "rate_wpm": self.rate_wpm, "pitch": self.pitch,
                "words": [w.to_json() for w in self.words],
                "marks": [{"name": m.name, "time": round(m.time, 4)} for m in self.marks]}


def _err(code: str, msg: str, hint: str | None = None) -> LabanError:
    return LabanError(Diagnostic(code, Severity.ERROR, msg, None, hint))


class _Library:
    """The loaded library, initialised once; every use holds ``lock``."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.lib: Any = None
        self.error: str | None = None
        self.rate = SAMPLE_RATE
        self._loaded = False
        self._chunks: list[bytes] = []
        self._events: list[tuple[int, int, int, int, str]] = []
        self._cb = _CALLBACK(self._callback)  # kept alive: the library holds the pointer

    def _callback(self, wav, n, events) -> int:
        if n > 0 and wav:
            self._chunks.append(ctypes.string_at(wav, n * 2))
        i = 0
        while events and events[i].type != 0:
            e = events[i]
            name = ""
            if e.type == _MARK and e.id.name:
                name = e.id.name.decode("utf-8", "replace")
            self._events.append((e.type, e.text_position, e.length, e.audio_position, name))
            i += 1
        return 0

    def load(self) -> Any:
        """The library (loaded and initialised on first use) or None with ``error`` set."""
        if self._loaded:
            return self.lib
        self._loaded = True
        lib = None
        for name in _LIB_NAMES:
            path = ctypes.util.find_library(name) if "/" not in name and not name.endswith(".1") else name
            try:
                lib = ctypes.CDLL(path or name)
                break
            except OSError:
                continue
        if lib is None:
            self.error = "libespeak-ng.so.1 is not installed (Debian: apt-get install espeak-ng libespeak-ng1)"
            return None
        lib.espeak_Initialize.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_char_p, ctypes.c_int]
        lib.espeak_Initialize.restype = ctypes.c_int
        lib.espeak_SetSynthCallback.argtypes = [_CALLBACK]
        lib.espeak_Synth.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_uint, ctypes.c_int, ctypes.c_uint,
                                     ctypes.c_uint, ctypes.c_void_p, ctypes.c_void_p]
        lib.espeak_Synth.restype = ctypes.c_int
        lib.espeak_SetParameter.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int]
        lib.espeak_SetVoiceByName.argtypes = [ctypes.c_char_p]
        lib.espeak_SetVoiceByName.restype = ctypes.c_int
        lib.espeak_Synchronize.restype = ctypes.c_int
        lib.espeak_ListVoices.argtypes = [ctypes.c_void_p]
        lib.espeak_ListVoices.restype = ctypes.POINTER(ctypes.POINTER(_VoiceStruct))
        lib.espeak_TextToPhonemes.argtypes = [ctypes.POINTER(ctypes.c_char_p), ctypes.c_int, ctypes.c_int]
        lib.espeak_TextToPhonemes.restype = ctypes.c_char_p
        rate = lib.espeak_Initialize(_AUDIO_OUTPUT_SYNCHRONOUS, 200, None, _INITIALIZE_DONT_EXIT)
        if rate <= 0:
            self.error = f"espeak_Initialize failed ({rate}): espeak-ng's data files are missing?"
            return None
        self.rate = rate
        lib.espeak_SetSynthCallback(self._cb)
        self.lib = lib
        return lib

    def run(self, ssml: bytes) -> tuple[bytes, list[tuple[int, int, int, int, str]]]:
        """Synthesize ``ssml`` (caller holds the lock): (PCM bytes, events)."""
        self._chunks, self._events = [], []
        buf = ctypes.create_string_buffer(ssml)
        rc = self.lib.espeak_Synth(buf, len(ssml) + 1, 0, 1, 0, _CHARS_UTF8 | _SSML, None, None)
        if rc != 0:
            raise _err("RUN-E043", f"espeak_Synth failed (error {rc})")
        self.lib.espeak_Synchronize()
        return b"".join(self._chunks), self._events

    def phonemes(self, text: str) -> list[str]:
        """espeak-ng's phoneme words (ASCII mnemonics, ``'`` = primary stress) of ``text``
        in sentence context, clause after clause (caller holds the lock)."""
        data = ctypes.create_string_buffer(text.encode("utf-8"))
        ptr = ctypes.c_char_p(ctypes.addressof(data))
        out: list[str] = []
        for _ in range(10000):  # one clause per call; the pointer becomes NULL at the end
            if not ptr.value:
                break
            ph = self.lib.espeak_TextToPhonemes(ctypes.byref(ptr), _CHARS_UTF8, 0)
            if ph:
                out.extend(ph.decode("utf-8", "replace").split())
        return out


_LIB = _Library()


def available() -> bool:
    """True when the espeak-ng library loads and initialises here."""
    with _LIB.lock:
        return _LIB.load() is not None


def unavailable_reason() -> str | None:
    with _LIB.lock:
        return None if _LIB.load() is not None else _LIB.error


def list_voices() -> list[Voice]:
    with _LIB.lock:
        lib = _LIB.load()
        if lib is None:
            return []
        arr = lib.espeak_ListVoices(None)
        out, i = [], 0
        while arr and arr[i]:
            v = arr[i].contents
            langs = (v.languages or b"")[1:].split(b"\0")[0].decode("utf-8", "replace") if v.languages else ""
            out.append(Voice((v.name or b"").decode(), (v.identifier or b"").decode(), langs))
            i += 1
        return out


_CONTROL = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]")
_MARK_NAME = re.compile(r"^[A-Za-z0-9_.-]{1,32}$")


def check_text(text: Any) -> str:
    """``text`` if it can be spoken, else LabanError: not a string, empty, longer than
    :data:`MAX_TEXT_CHARS`, or holding control characters."""
    if not isinstance(text, str):
        raise _err("RUN-E040", f"text to speak must be a string, got {type(text).__name__}")
    if not text.strip():
        raise _err("RUN-E040", "nothing to speak: the text is empty", "give the sentence the robot says")
    if len(text) > MAX_TEXT_CHARS:
        raise _err("RUN-E041", f"text to speak is {len(text)} characters; at most {MAX_TEXT_CHARS}",
                   "split it into sentences and speak them one by one")
    bad = _CONTROL.search(text)
    if bad:
        raise _err("RUN-E042", f"text to speak holds the control character {bad.group()!r} at index {bad.start()}")
    return text


_ESCAPES = {"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&apos;"}


def _ssml(text: str, marks: Sequence[tuple[int, str]]) -> tuple[str, list[int]]:
    """(the SSML document, ``starts``) with ``marks`` ``(char index, name)`` placed before
    those characters; ``starts[i]`` is where the text's character ``i`` begins in the
    document (espeak-ng reports positions in characters of what it was given), and its
    last entry is where the text ends."""
    import itertools

    at = dict(marks)
    pieces = [_ESCAPES.get(ch, ch) for ch in text]
    for i, name in at.items():
        pieces[i] = f'<mark name="{name}"/>' + pieces[i]
    head = "<speak>"
    ends = list(itertools.accumulate(map(len, pieces), initial=len(head)))
    starts = [e + (len(pieces[i]) - len(_ESCAPES.get(text[i], text[i])) if i in at else 0)
              for i, e in enumerate(ends[:-1])] + [ends[-1]]
    return head + "".join(pieces) + "</speak>", starts


def _word_span(starts: list[int], pos: int) -> int | None:
    """The index in the text of the character at document position ``pos`` (0-based), or
    None outside the text (espeak-ng's empty end-of-document words). ``starts`` ends
    with the document position just after the text."""
    import bisect

    if len(starts) < 2 or pos >= starts[-1]:
        return None
    return max(bisect.bisect_right(starts, pos) - 1, 0)


_EDGE_PUNCT = ".,;:!?\"()[]{}\u2014\u2013\u2026"


def _token(text: str, a: int, stop: int) -> str:
    """The word of ``text`` spoken from ``a`` until the next word's start ``stop``: its
    first whitespace token and the following ones that hold a letter or digit (words
    espeak-ng speaks as one, as French ``tout le monde``, stay together; a symbol it does
    not say is left out), without the punctuation around it."""
    toks = text[a:stop].split()
    if not toks:
        return text[a:stop]
    keep = [toks[0]]
    for t in toks[1:]:
        if not any(c.isalnum() for c in t):
            break
        keep.append(t)
    raw = " ".join(keep)
    return raw.strip(_EDGE_PUNCT + "'\u2018\u2019<>/=") or raw


_FUNCTION = frozenset(
    "a an the and or but of to in on at for with by from as is are was were be been am it its i you he she we they "
    "me him her us them my your our their this that these those do does did not no so if than then there here "
    "can could would should will shall may might must have has had".split())


def synthesize(text: str, *, voice: str = "en", rate: int = 175, pitch: int = 50,
               marks: Sequence[tuple[int, str]] = (), stress: bool = True) -> Synthesis:
    """Speak ``text`` with espeak-ng into memory.

    voice: an espeak-ng voice name (``en``, ``en-us``, ``fr``...; :func:`list_voices`);
    rate [words/min] 80-450; pitch 0-99. marks: ``(character index, name)`` pairs, an SSML
    ``<mark>`` before that character of ``text`` (names: letters, digits, ``_.-``).
    stress: also find which words espeak-ng stresses (a second pass over the text, a few
    ms; ``stressed`` is None without it).
    Raises LabanError RUN-E04x on bad input or when the library is missing (RUN-E044)."""
    check_text(text)
    if not isinstance(rate, int) or isinstance(rate, bool) or not 80 <= rate <= 450:
        raise _err("RUN-E045", f"speech rate must be an integer 80..450 words/min, got {rate!r}")
    if not isinstance(pitch, int) or isinstance(pitch, bool) or not 0 <= pitch <= 99:
        raise _err("RUN-E045", f"pitch must be an integer 0..99, got {pitch!r}")
    for i, name in marks:
        if not (isinstance(i, int) and 0 <= i < len(text)) or not _MARK_NAME.match(str(name)):
            raise _err("RUN-E046", f"bad mark ({i!r}, {name!r}): an index into the text and a name of [A-Za-z0-9_.-]")
    doc, starts = _ssml(text, marks)
    with _LIB.lock:
        lib = _LIB.load()
        if lib is None:
            raise _err("RUN-E044", f"no speech synthesis: {_LIB.error}")
        _set_voice(lib, voice)
        lib.espeak_SetParameter(_RATE, rate, 0)
        lib.espeak_SetParameter(_PITCH, pitch, 0)
        pcm, events = _LIB.run(doc.encode("utf-8"))
        phon = _LIB.phonemes(text) if stress else None
        sr = _LIB.rate
    duration = len(pcm) / 2 / sr
    found: list[tuple[int, float]] = []
    out_marks: list[Mark] = []
    for typ, pos, length, ms, name in events:
        t = min(ms / 1000.0, duration)
        if typ == _WORD and length > 0:
            a = _word_span(starts, pos - 1)  # text_position is 1-based
            if a is not None and (not found or a > found[-1][0]):
                found.append((a, t))
        elif typ == _MARK:
            out_marks.append(Mark(name, t))
    words = [(_token(text, a, found[i + 1][0] if i + 1 < len(found) else len(text)), t) for i, (a, t) in enumerate(found)]
    stressed = stressed_words(words, phon) if phon is not None else [None] * len(words)
    spoken = [SpokenWord(w, t, words[i + 1][1] if i + 1 < len(words) else duration, stressed[i])
              for i, (w, t) in enumerate(words)]
    return Synthesis(text, pcm, sr, spoken, out_marks, voice, rate, pitch)


def _set_voice(lib: Any, voice: Any) -> None:
    if isinstance(voice, str) and voice and lib.espeak_SetVoiceByName(voice.encode("utf-8")) == 0:
        return
    import difflib

    vs = _list_voices_locked(lib)
    names = sorted({v.name for v in vs} | {v.identifier.split("/")[-1] for v in vs})
    close = difflib.get_close_matches(str(voice), names, n=3)
    raise _err("RUN-E045", f"unknown espeak-ng voice {voice!r}",
               f"did you mean {', '.join(map(repr, close))}?" if close else "`espeak-ng --voices` lists them")


def _list_voices_locked(lib: Any) -> list[Voice]:
    arr = lib.espeak_ListVoices(None)
    out, i = [], 0
    while arr and arr[i]:
        v = arr[i].contents
        out.append(Voice((v.name or b"").decode(), (v.identifier or b"").decode(), ""))
        i += 1
    return out


def stressed_words(words: list[tuple[str, float]], phonemes: list[str]) -> list[bool]:
    """Which words carry a primary stress. espeak-ng's sentence-level phonemes give it
    (``'``) when they split into as many words as it spoke; otherwise content words
    (not in a short function-word list) count as stressed."""
    if len(phonemes) == len(words):
        return ["'" in p for p in phonemes]
    return [w.strip(".,;:!?\"'()").lower() not in _FUNCTION for w, _ in words]
