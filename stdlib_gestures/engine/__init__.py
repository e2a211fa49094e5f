"""The gesture engine: a sentence -> a concept of the library -> one gesture variant.

Two engines behind one interface (:class:`Engine.decide`): ``paper``, the published rules,
and ``default``, the lexical engine that beats it (docs/engine.md has the measurements).
:class:`Gesturer` adds the seed and the history; :func:`evaluate` scores an engine on a
``sentence,,concept`` dataset.

    >>> from laban.stdlib_gestures.engine import get_engine, Gesturer
    >>> g = Gesturer(get_engine("default"))
    >>> g.say("Thank you very much!").concept
    'thanks'
"""

from __future__ import annotations

import difflib
from typing import Any

from .base import Decision, Engine, Gesturer, Selection
from .errors import engine_error
from .index import Concept, ConceptIndex, check_gestures, load_index, parse_index
from .lexical import ABLATIONS, LexicalEngine, LexicalOptions
from .paper import PaperEngine

__all__ = [
    "ENGINES", "get_engine", "Engine", "Decision", "Selection", "Gesturer", "Concept",
    "ConceptIndex", "load_index", "parse_index", "check_gestures", "LexicalEngine",
    "LexicalOptions", "PaperEngine", "ABLATIONS", "say",
]

ENGINES: dict[str, type[Engine]] = {"default": LexicalEngine, "paper": PaperEngine}


def get_engine(name: str = "default", *, index: ConceptIndex | None = None, vectors: Any = None,
               **options: Any) -> Engine:
    """The engine called ``name`` (``default`` or ``paper``); LabanError listing the
    engines otherwise. ``options`` go to the engine (e.g. ``first_word_p=1.0``)."""
    cls = ENGINES.get(name)
    if cls is None:
        close = difflib.get_close_matches(name, list(ENGINES), n=1)
        raise engine_error("ENG-E012", f"unknown engine {name!r}; engines are {', '.join(ENGINES)}",
                           hint=f"did you mean {close[0]!r}?" if close else None)
    try:
        return cls(index=index, vectors=vectors, **options)
    except TypeError as e:
        raise engine_error("ENG-E015", f"engine {name!r}: {e}")


def say(sentence: str, *, engine: str = "default", seed: int | None = None, vectors: Any = None) -> Selection:
    """One sentence -> one :class:`Selection` (a fresh history each call)."""
    return Gesturer(get_engine(engine, vectors=vectors), seed=seed).say(sentence)
