"""The engine interface: a sentence -> a :class:`Decision` (concept, trigger, rule, scores),
and :class:`Gesturer`, which turns decisions into gestures with a seed and a history."""

from __future__ import annotations

import os
import random
from dataclasses import dataclass, field
from typing import Any, ClassVar

from .index import ConceptIndex, load_index

__all__ = ["Decision", "Selection", "Engine", "Gesturer"]


@dataclass
class Decision:
    """What an engine concluded about one sentence.

    ``scores``: concept -> score (only concepts that scored above zero). ``rule`` names
    the rule that fired (e.g. ``phrase``, ``word``, ``question-cue``, ``similarity``,
    ``beat``); ``trigger_word`` is the word or phrase that matched (None for beat);
    ``reasons`` are human-readable lines for ``--explain``."""

    concept: str
    trigger_word: str | None
    rule: str
    scores: dict[str, float]
    reasons: list[str] = field(default_factory=list)


@dataclass
class Selection:
    """A decision plus the gesture variant picked for it."""

    sentence: str
    concept: str
    gesture: str
    trigger_word: str | None
    rule: str
    scores: dict[str, float]
    reasons: list[str] = field(default_factory=list)

    def to_json(self) -> dict:
        """Exactly the keys of `laban say --json`."""
        return {
            "concept": self.concept,
            "gesture": self.gesture,
            "trigger_word": self.trigger_word,
            "rule": self.rule,
            "scores": {k: round(v, 4) for k, v in self.scores.items()},
        }


class Engine:
    """Base class: subclasses set ``name`` and implement :meth:`decide`.

    ``vectors``: None for the embedded GloVe 6B 50d, a path (word2vec/GloVe/gensim file)
    or a loaded KeyedVectors with unit-length rows. They load on first use, so a
    sentence the lexicon settles never waits for them.
    """

    name: ClassVar[str] = "?"
    description: ClassVar[str] = ""

    def __init__(self, index: ConceptIndex | None = None, vectors: Any = None) -> None:
        self.index = index if index is not None else load_index()
        self._vectors_source = vectors if isinstance(vectors, (str, os.PathLike)) or vectors is None else None
        self._kv = None if self._vectors_source is not None or vectors is None else vectors

    @property
    def kv(self) -> Any:
        if self._kv is None:
            from .vectors import load_vectors

            self._kv = load_vectors(self._vectors_source)
        return self._kv

    def decide(self, sentence: str, rng: random.Random | None = None) -> Decision:
        """The concept for ``sentence``. ``rng`` None = deterministic (argmax, and a
        probabilistic rule fires when its probability is at least 0.5)."""
        raise NotImplementedError

    def warm(self) -> None:
        """Load everything a first sentence would (vectors, precomputed matrices)."""


class Gesturer:
    """Picks gestures for successive sentences: deterministic when ``seed`` is None,
    otherwise reproducible random draws from ``random.Random(seed)``. History-aware: a
    concept with several gesture variants never repeats the variant it used last."""

    def __init__(self, engine: Engine, seed: int | None = None) -> None:
        self.engine = engine
        self.seed = seed
        self.rng = random.Random(seed) if seed is not None else None
        self.last: dict[str, str] = {}
        self._turn: dict[str, int] = {}

    def reset(self) -> None:
        self.rng = random.Random(self.seed) if self.seed is not None else None
        self.last.clear()
        self._turn.clear()

    def pick_gesture(self, concept: str) -> str:
        variants = self.engine.index.concepts[concept].gestures
        last = self.last.get(concept)
        allowed = [g for g in variants if g != last] or list(variants)
        if self.rng is None:  # round robin through the variants in index order
            i = self._turn.get(concept, 0)
            gesture = variants[i % len(variants)]
            if gesture == last and len(variants) > 1:
                i += 1
                gesture = variants[i % len(variants)]
            self._turn[concept] = i + 1
        else:
            gesture = self.rng.choice(allowed)
        self.last[concept] = gesture
        return gesture

    def say(self, sentence: str) -> Selection:
        d = self.engine.decide(sentence, self.rng)
        gesture = self.pick_gesture(d.concept)
        return Selection(sentence, d.concept, gesture, d.trigger_word, d.rule, d.scores, d.reasons)
