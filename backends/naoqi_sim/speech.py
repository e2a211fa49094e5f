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
    speed in % of normal, pauses as (index of the word they precede, seconds), and each
    bookmark's character position in ``text`` (the text without its tags)."""

    text: str
    words: tuple[str, ...]
    marks: tuple[tuple[str, int], ...]
    speed: float = 100.0
    pauses: tuple[tuple[int, float], ...] = ()
    mark_chars: tuple[int, ...] = ()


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
    chars: list[int] = []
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
            chars.append(sum(len(c) for c in plain))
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
    full = "".join(plain)
    lead = len(full) - len(full.lstrip())
    stripped = full.strip()
    at = tuple(min(max(c - lead, 0), len(stripped)) for c in chars)
    return Tagged(stripped, tuple(words), tuple(marks), speed, tuple(pauses), at)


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
    """espeak-ng's own word and mark times (laban.backends.runtime.espeak), None when the
    library is not installed. NAOqi's speed 100 % is espeak-ng's default 175 words/min."""
    from laban.backends.runtime import espeak

    if not espeak.available():
        return None
    rate = int(min(max(round(175 * t.speed / 100.0), 80), 450))
    inside = [(c, name) for (name, _), c in zip(t.marks, t.mark_chars) if c < len(t.text)]
    syn = espeak.synthesize(t.text, rate=rate, marks=[(c, f"m{i}") for i, (c, _) in enumerate(inside)])
    by_id = {m.name: m.time for m in syn.marks}
    times = iter([by_id.get(f"m{i}", syn.duration) for i in range(len(inside))])
    marks = tuple((name, next(times) if c < len(t.text) else syn.duration) for (name, _), c in zip(t.marks, t.mark_chars))
    return Timing(syn.duration, tuple(w.start for w in syn.words), marks, source="espeak-ng", wav=syn.to_wav())
