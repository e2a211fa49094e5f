"""The shape of a sentence, from its normalised words: mood, grammatical subject, object.

No tagger: a handful of closed word classes (pronouns, determiners, auxiliaries) and a
list of verbs that open English imperatives are enough to tell the cases the labelling
guide (docs/engine.md, rule G9) separates:

- a **statement about the speaker**: subject "I"/"we", "my ..."/"our ...", "let me ...";
- about or **addressed to the listener**: subject "you"/"your ...", an imperative about
  the listener's own conduct ("Sit still", "Don't do that", "Wash your hands"), advice or
  a prohibition ("You should ...", "You can't ...");
- about an **object or event of the shared situation**: subject "it"/"the ..."/"they",
  existential "there is ...", an imperative with a definite object ("Close the window");
- a **proposal** ("let us ..."), a **pointing** subject ("this is", "here is", "there it is").

The lexical engine turns a :class:`Clause` into evidence of the deictic concepts and
`lets_go` (rule ``structure``), weaker than any content word, so a sentence with a
stronger concept keeps it ("I am hungry" is `hungry`, "I lost my keys" is `me`).
"""

from __future__ import annotations

from dataclasses import dataclass

from .text import AUX_WORDS, WH_WORDS

__all__ = ["Clause", "clause", "IMPERATIVE_VERBS", "DETERMINERS", "PREPOSITIONS"]

# Words that may stand before the clause proper ("Oh, ...", "Well, ...", "Please ...").
LEADERS = frozenset("so and but well oh ok okay um uh hey then now please just also yes no sure "
                    "alright right honestly actually".split())
# Determiners and possessives: a word after one of these is (part of) a noun phrase.
DETERMINERS = frozenset("the a an my your our his her their its this that these those some any "
                        "no every each another".split())
PREPOSITIONS = frozenset("at in on to for from with of by about into onto near after before "
                         "during without behind under over".split())
_DEFINITE = frozenset("the it them this that these those a an some".split())
_LISTENER_OBJECT = frozenset("your yourself yourselves you".split())
# Base-form verbs that commonly open an imperative. A sentence whose first word (after the
# leaders) is one of these, not followed by a subject pronoun, is read as an imperative.
IMPERATIVE_VERBS = frozenset(
    """
    be do put take bring close open turn give keep leave wait sit stand look listen watch try
    wash clean tidy fix call tell send write read sign fill use make get hand pass show check
    pay pick move carry throw press push pull switch follow ask answer buy order hold let
    mind remember forget relax hurry enjoy avoid wear fasten enter return drop touch change
    lock unlock cut cook boil add mix pour set lay hang clear empty plug charge save copy
    print type click choose pack unpack shut stay finish start begin stop speak talk sing
    dance drink eat sleep rest run walk go come help meet join let shake raise lift lower
    """.split()
)
_SPEAKER = frozenset(("i", "we"))
_SPEAKER_POSS = frozenset(("my", "our"))
_OBJECT_SUBJECT = frozenset(("it", "they", "the", "its"))
_POINTING = {"this": "this", "these": "this", "that": "that", "those": "that"}
_ADVICE = frozenset(("should", "must", "need", "ought"))
_BE = frozenset("is are was were be will would can could has have had does do did may might must "
                "should am".split())


@dataclass(frozen=True)
class Clause:
    """What :func:`clause` found. ``start``: index of the first word after the leaders.

    ``mood``: "question", "imperative", "proposal" (let us ...) or "statement".
    ``person``: who the clause is about: "speaker", "listener", "object", "this", "that",
    "here", "there" or None (a third person, or nothing recognised).
    ``trigger``/``pos``: the word that decided ``person``; ``why``: a short reason.
    ``negative``: an instruction stronger than a plain imperative: a negative imperative
    ("don't ...", "never ...") or advice to the listener ("you should / must / need ...").
    """

    start: int
    mood: str
    person: str | None
    trigger: str | None
    pos: int
    why: str
    negative: bool = False


def _first(toks: list[str]) -> int:
    i = 0
    n = len(toks)
    while i < n - 1 and toks[i] in LEADERS:
        i += 1
    return i


def clause(toks: list[str], question: bool, start: int = 0) -> Clause:
    """The clause shape of the normalised words ``toks`` (``question``: ends with '?'),
    from word ``start`` on (after an opening formula: "Excuse me, ...")."""
    n = len(toks)
    if not n:
        return Clause(0, "statement", None, None, 0, "empty")
    i = start + _first(toks[start:])
    w = toks[i]
    nxt = toks[i + 1] if i + 1 < n else ""
    if question or w in WH_WORDS and nxt in AUX_WORDS or w in AUX_WORDS and nxt in ("i", "you", "we", "it", "he",
                                                                                       "she", "they", "there",
                                                                                       "this", "that"):
        return Clause(i, "question", None, w, i, "question")
    if w == "let" and nxt == "us":
        return Clause(i, "proposal", None, "let us", i, "'let us ...' proposes to act together")
    if w == "let" and nxt == "me":
        return Clause(i, "statement", "speaker", "let me", i, "'let me ...': the speaker's own action")
    if w == "me" and nxt in ("too", "neither", "either", ""):
        return Clause(i, "statement", "speaker", "me", i, "'me too': about the speaker")
    negative = False
    j = i
    if w in ("do", "never") and (w == "never" or nxt == "not") and j + (2 if w == "do" else 1) < n:
        negative = True
        j += 2 if w == "do" else 1
    v = toks[j]
    after = toks[j + 1] if j + 1 < n else ""
    if v in IMPERATIVE_VERBS and after not in ("i", "you", "we", "he", "she", "they"):
        return _imperative(toks, i, j, negative)
    if negative:  # "Don't worry", "Never mind": a negative imperative with an unlisted verb
        return _imperative(toks, i, j, True)
    if w in _SPEAKER:
        return Clause(i, "statement", "speaker", w, i, f"subject {w!r}: about the speaker")
    if w in _SPEAKER_POSS:
        return Clause(i, "statement", "speaker", w, i, f"'{w} ...': about the speaker's own")
    if w == "you":
        third = toks[i + 2] if i + 2 < n else ""
        if nxt in _ADVICE or nxt in ("had", "would") and third == "better" or nxt == "can" and third == "not":
            return Clause(i, "statement", "listener", w, i, f"'you {nxt} ...': an instruction to the listener", True)
        return Clause(i, "statement", "listener", w, i, "subject 'you': about the listener")
    if w == "your":
        return Clause(i, "statement", "listener", w, i, "'your ...': about the listener's own")
    if w == "here" and (nxt in _BE or nxt in ("you", "it", "they", "we")):
        return Clause(i, "statement", "here", w, i, "'here is/are ...' presents a thing")
    if w == "there":
        if nxt in ("is", "are", "was", "were", "will", "has", "have") and not (i + 2 < n and toks[i + 2] in ("it", "they")
                                                                            and nxt in ("is", "are")):
            return Clause(i, "statement", "object", "there " + nxt, i, "existential 'there is ...': a thing of the situation")
        return Clause(i, "statement", "there", w, i, "'there ...' points away")
    if w in _POINTING and (nxt in _BE or nxt in ("one", "way") or not nxt):
        return Clause(i, "statement", _POINTING[w], w, i, f"subject {w!r} points at a thing")
    if w in _POINTING:  # "this soup ...", "those shoes ..."
        return Clause(i, "statement", _POINTING[w], w, i, f"'{w} ...' points at a thing")
    if w in _OBJECT_SUBJECT:
        return Clause(i, "statement", "object", w, i, f"subject {w!r}: a thing or event of the situation")
    return Clause(i, "statement", None, None, i, "no subject recognised")


def _imperative(toks: list[str], i: int, j: int, negative: bool) -> Clause:
    """An imperative at verb index ``j``: a definite object makes it about the thing."""
    n = len(toks)
    verb = toks[j]
    if verb == "do":  # "Do this!", "Don't do that!": the listener's conduct, not a thing
        what = "negative imperative" if negative else "imperative"
        return Clause(i, "imperative", "listener", verb, j, f"{what} 'do ...': the listener's conduct", negative)
    for k in range(j + 1, min(n, j + 4)):
        t = toks[k]
        if t in _LISTENER_OBJECT:
            break
        if t in _POINTING:
            return Clause(i, "imperative", _POINTING[t], t, k, f"imperative {verb!r} points at {t!r}", negative)
        if t in _DEFINITE:
            return Clause(i, "imperative", "object", t, k,
                          f"imperative {verb!r} with object {t!r}: about a thing of the situation", negative)
        if t == "at":  # "look at this photo"
            continue
        if t in PREPOSITIONS or t in ("and", "or", "but", "please", "me", "us", "him", "her"):
            break
    what = "negative imperative" if negative else "imperative"
    return Clause(i, "imperative", "listener", verb, j, f"{what} {verb!r}: addressed to the listener", negative)
