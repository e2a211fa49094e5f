"""ALTextToSpeech's text: ``\\mrk=N\\`` bookmarks and other inline tags, and their times.

NAOqi's TTS takes plain text with inline tags: ``\\mrk=3\\`` raises
``ALTextToSpeech/CurrentBookMark`` = 3 when speech reaches it, ``\\rspd=80\\`` and
``\\vct=120\\`` change speed and pitch, ``\\pau=500\\`` pauses. :func:`parse_tagged` splits
the text into words and bookmarks; a :class:`Timing` says when each word starts and how
long the utterance lasts. The stand-in timer speaks ``wpm`` words a minute; where laban's
espeak-ng binding is installed, the real synthesiser's word and mark times are used
instead (the WAV is kept too)."""

from __future__ import annotations

import re
from dataclasses import dataclass, field

__all__ = ["Tagged", "Timing", "parse_tagged", "estimate_timing", "speech_timing"]

_TAG = re.compile(r"\\\\?([a-z]+)=([^\\]*)\\\\?")
_WORD = re.compile(r"[^\W_]+(?:['\u2019][^\W_]+)?")


@dataclass(frozen=True)
class Tagged:
    """Words (text order), bookmarks as (name, index of the word they precede), the
    speed in % of normal and pauses as (index of the word they precede, seconds)."""

    text: str
    words: tuple[str, ...]
    marks: tuple[tuple[str, int], ...]
    speed: float = 100.0
    pauses: tuple[tuple[int, float], ...] = ()


@dataclass(frozen=True)
class Timing:
    """When each word starts [s, from the start of speech], each bookmark fires, and the
    length of the utterance [s]; ``wav`` the audio when a synthesiser made it."""

    duration: float
    word_starts: tuple[float, ...]
    marks: tuple[tuple[str, float], ...]
    source: str = "estimate"
    wav: bytes | None = field(default=None, repr=False)


def parse_tagged(text: str) -> Tagged:
    words: list[str] = []
    marks: list[tuple[str, int]] = []
    pauses: list[tuple[int, float]] = []
    plain: list[str] = []
    speed = 100.0
    pos = 0
    for m in _TAG.finditer(text):
        chunk = text[pos:m.start()]
        plain.append(chunk)
        words.extend(_WORD.findall(chunk))
        name, value = m.group(1), m.group(2).strip()
        if name == "mrk":
            marks.append((value, len(words)))
        elif name == "rspd":
            try:
                speed = min(max(float(value), 50.0), 400.0)
            except ValueError:
                pass
        elif name == "pau":
            try:
                pauses.append((len(words), max(float(value), 0.0) / 1000.0))
            except ValueError:
                pass
        pos = m.end()
    plain.append(text[pos:])
    words.extend(_WORD.findall(text[pos:]))
    return Tagged("".join(plain).strip(), tuple(words), tuple(marks), speed, tuple(pauses))


def estimate_timing(t: Tagged, wpm: float = 150.0) -> Timing:
    """Words at ``wpm`` (scaled by the text's speed), pauses added where they stand."""
    per = 60.0 / (wpm * t.speed / 100.0)
    pause_at: dict[int, float] = {}
    for i, s in t.pauses:
        pause_at[i] = pause_at.get(i, 0.0) + s
    starts, clock = [], 0.0
    for i in range(len(t.words)):
        clock += pause_at.get(i, 0.0)
        starts.append(clock)
        clock += per
    clock += pause_at.get(len(t.words), 0.0)
    marks = tuple((name, starts[i] if i < len(starts) else clock) for name, i in t.marks)
    return Timing(clock, tuple(starts), marks)


def speech_timing(t: Tagged, *, wpm: float = 150.0, synthesise: bool = True) -> Timing:
    """The synthesiser's timing when laban's espeak-ng binding can speak, else the estimate."""
    if synthesise and t.words:
        real = _espeak_timing(t)
        if real is not None:
            return real
    return estimate_timing(t, wpm)


def _espeak_timing(t: Tagged) -> Timing | None:
    try:
        from laban.backends.runtime import tts  # the espeak-ng binding (issue 14)
    except ImportError:
        return None
    synth = getattr(tts, "synthesize_words", None)
    if synth is None:
        return None
    try:
        return synth(t.words, t.marks, speed=t.speed)
    except Exception:  # no library on this machine: the estimate stands in
        return None
