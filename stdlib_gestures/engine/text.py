"""Sentence text -> words: normalisation, contractions, inflections, stop words, cues.

Pure functions, no dependencies. Both the sentences and the concept index go through the
same :func:`normalize`, so a lexicon entry ``"don't like"`` and a sentence "I dont like
it" (or "I do not like it") meet as the same words ``do not like``.
"""

from __future__ import annotations

import re
from functools import lru_cache

__all__ = [
    "normalize",
    "words",
    "paper_tokens",
    "forms",
    "STOP_WORDS",
    "WH_WORDS",
    "AUX_WORDS",
    "is_question_mark",
]

WH_WORDS = frozenset("what where when who whom whose why how which".split())
AUX_WORDS = frozenset(
    "am are is was were do does did can could will would shall should may might must have has had".split()
)

# Function words: they carry no concept of their own, so the vector fallback skips them
# (in GloVe 50d they are close to nearly every concept word). A lexicon entry still wins:
# "no", "so", "more" are concept words because the published tables list them.
STOP_WORDS = frozenset(
    """
    a about above after again against all am an and any are as at be because been before
    being below between both but by can could did do does doing down during each few for
    from further had has have having he her here hers herself him himself his how i if in
    into is it its itself just me more most my myself no nor not now of off on once only or
    other our ours ourselves out over own same she should so some such than that the their
    theirs them themselves then there these they this those through to too under until up
    very was we were what when where which while who whom why will with would you your yours
    yourself yourselves us let would shall may might must one ones also oh well yes ok okay
    please thing things something anything everything really lot get got go going gonna want
    like know see make made take say tell think come back way today tomorrow now there here
    feel need seem try use find give keep put become start show hear play live work time day
    year people man woman still even ever again always sometimes usually often tonight
    yesterday morning night week much many every another same sure right left new old
    two three four five six seven eight nine ten eleven twelve fifteen twenty thirty forty
    fifty sixty seventy eighty ninety first second third half minute minutes hour hours
    dollar dollars cent cents percent monday tuesday wednesday thursday friday saturday sunday
    """.split()
)

_APOSTROPHES = str.maketrans({"\u2019": "'", "\u2018": "'", "`": "'", "\u00b4": "'"})

# Order matters: the irregular negations first, then the regular clitics.
_CONTRACTIONS: tuple[tuple[re.Pattern[str], str], ...] = tuple(
    (re.compile(p), r)
    for p, r in (
        (r"\bwon'?t\b", "will not"),
        (r"\bcan'?t\b", "can not"),
        (r"\bcannot\b", "can not"),
        (r"\bshan'?t\b", "shall not"),
        (r"\bain'?t\b", "is not"),
        (r"\b(do|does|did|is|are|was|were|have|has|had|would|could|should|must|need|might)n'?t\b", r"\1 not"),
        (r"\blet'?s\b", "let us"),
        (r"\bi'?m\b", "i am"),
        (r"'re\b", " are"),
        (r"'ve\b", " have"),
        (r"'ll\b", " will"),
        (r"'d\b", " would"),
        (r"\b(it|that|what|there|here|he|she|who|where|how|when|why|this)'s\b", r"\1 is"),
        (r"'s\b", ""),  # possessive
        (r"\b(gonna)\b", "going to"),
        (r"\b(wanna)\b", "want to"),
    )
)
_WORD = re.compile(r"[^\W_]+")
_PAPER_TOKEN = re.compile(r"n't|[A-Za-z0-9]+(?:'[A-Za-z]+)?|[?!.,;:]")


@lru_cache(maxsize=16384)
def normalize(text: str) -> str:
    """Lowercase, straight apostrophes, contractions expanded, punctuation dropped."""
    s = text.translate(_APOSTROPHES).lower()
    for pat, rep in _CONTRACTIONS:
        s = pat.sub(rep, s)
    return " ".join(_WORD.findall(s.replace("'", "")))


def words(text: str) -> list[str]:
    """The normalised words of ``text`` (see :func:`normalize`)."""
    return normalize(text).split()


def is_question_mark(text: str) -> bool:
    """True when the sentence ends with a question mark (trailing quotes/space allowed)."""
    return text.rstrip(" \t\"')]\u201d").endswith("?")


def paper_tokens(text: str) -> list[str]:
    """Tokens the way the reference engine split sentences (NLTK/Treebank style): words
    keep their case, ``n't`` and punctuation are tokens of their own."""
    s = text.translate(_APOSTROPHES)
    s = re.sub(r"(?i)\b(\w+)n't\b", r"\1 n't", s)
    s = re.sub(r"(?i)\bcan n't\b", "ca n't", s)
    return _PAPER_TOKEN.findall(s)


_IRREGULAR: dict[str, tuple[str, ...]] = {
    "went": ("go",), "gone": ("go",), "goes": ("go",), "said": ("say",), "says": ("say",),
    "ate": ("eat",), "eaten": ("eat",), "slept": ("sleep",), "came": ("come",),
    "ran": ("run",), "drank": ("drink",), "drunk": ("drink",), "thought": ("think",),
    "caught": ("catch",), "got": ("get",), "gotten": ("get",), "felt": ("feel",),
    "told": ("tell",), "spoke": ("speak",), "spoken": ("speak",), "better": ("good", "well"),
    "worse": ("bad",), "worst": ("bad",), "left": ("leave",), "took": ("take",),
    "taken": ("take",), "saw": ("see",), "seen": ("see",), "knew": ("know",),
    "known": ("know",), "sang": ("sing",), "sung": ("sing",), "woke": ("wake",),
    "woken": ("wake",), "brought": ("bring",), "held": ("hold",), "lay": ("lie",),
    "lying": ("lie",), "understood": ("understand",), "meant": ("mean",), "forgot": ("forget",),
    "forgotten": ("forget",), "made": ("make",), "drove": ("drive",), "driven": ("drive",),
    "rode": ("ride",), "children": ("child",), "men": ("man",), "women": ("woman",),
    "am": ("be",), "is": ("be",), "are": ("be",), "was": ("be",), "were": ("be",),
    "does": ("do",), "did": ("do",), "has": ("have",), "had": ("have",), "cut": ("cut",),
    "hurt": ("hurt",), "quit": ("quit",), "loved": ("love",), "dying": ("die",),
}
_VOWELS = set("aeiou")


@lru_cache(maxsize=65536)
def forms(word: str) -> tuple[str, ...]:
    """The word and its candidate base forms (most likely first), e.g. ``"stopped"`` ->
    ``("stopped", "stopp", "stop", "stoppe")``. Candidates may be non-words: callers keep
    the first one their lexicon knows."""
    out: list[str] = [word]
    if word in _IRREGULAR or word in STOP_WORDS:  # no suffix games with "has" -> "ha"
        out.extend(w for w in _IRREGULAR.get(word, ()) if w != word)
        return tuple(out)

    def add(stem: str) -> None:
        if len(stem) >= 3 and stem not in out:
            out.append(stem)

    def undouble(stem: str) -> None:
        if len(stem) >= 3 and stem[-1] == stem[-2] and stem[-1] not in _VOWELS:
            add(stem[:-1])

    w = word
    if w.endswith("ies") and len(w) > 4:
        add(w[:-3] + "y")
    if w.endswith("ied") and len(w) > 4:
        add(w[:-3] + "y")
    if w.endswith("ier") and len(w) > 4:
        add(w[:-3] + "y")
    if w.endswith("iest") and len(w) > 5:
        add(w[:-4] + "y")
    if w.endswith("ily") and len(w) > 4:
        add(w[:-3] + "y")
    for suf in ("ing", "ed", "est", "er"):
        if w.endswith(suf) and len(w) - len(suf) >= 2:
            stem = w[: -len(suf)]
            add(stem)
            undouble(stem)
            add(stem + "e")
    if w.endswith("ly") and len(w) > 4:
        add(w[:-2])
    if w.endswith("es") and len(w) > 3:
        add(w[:-2])
    if w.endswith("s") and not w.endswith("ss") and len(w) > 2:
        add(w[:-1])
    if w.endswith("d") and len(w) > 3:
        add(w[:-1])  # agreed -> agree, moved -> move
    return tuple(out)
