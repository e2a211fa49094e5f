"""The published engine, rule for rule, so its behaviour can be reproduced and compared.

1. Split the sentence into words (Treebank style: ``n't`` and ``?`` are words).
2. A deictic first word (a word of a deictic concept's table: this, that, here, there,
   i/me/my, you/your) takes that deictic concept if a random draw passes (probability
   ``first_word_p``, default 0.5).
3. A question first word (who, what, when, where, how, why) likewise takes ``question``.
4. Otherwise word-vector similarity: for each concept c and sentence word s_i,
   f_c(s_i) = max_j cos(s_i, g_j) over c's words g_j; T_c = sum_i g(f_c(s_i)) with the
   ramp g(e) = 0 below tau0, 1 above tau1, linear between. Concepts within ``ratio``
   (95 %) of the best T are candidates, one is picked at random; if the best T is below
   ``min_total``, ``beat``.

The word table is the reference engine's (``paper_words`` in the concept index).
Deterministic mode (no rng): a draw passes when its probability is >= 0.5, and the
candidate with the highest T is taken (ties: index order).
"""

from __future__ import annotations

import random
from typing import Any, ClassVar

from .base import Decision, Engine
from .errors import engine_error
from .index import ConceptIndex

__all__ = ["PaperEngine"]

QUESTION_FIRST_WORDS = ("who", "what", "when", "where", "how", "why")


class PaperEngine(Engine):
    name: ClassVar[str] = "paper"
    description: ClassVar[str] = "the published rules: first-word draws, then GloVe similarity with a global ramp"

    def __init__(self, index: ConceptIndex | None = None, vectors: Any = None, *, first_word_p: float = 0.5,
                 tau0: float = 0.4, tau1: float = 0.7, ratio: float = 0.95, min_total: float = 0.5,
                 question_concept: str = "question") -> None:
        super().__init__(index, vectors)
        if not 0.0 <= first_word_p <= 1.0:
            raise engine_error("ENG-E015", f"first_word_p must be within [0, 1] (got {first_word_p})")
        if not tau0 < tau1:
            raise engine_error("ENG-E015", f"tau0 must be below tau1 (got {tau0}, {tau1})")
        self.first_word_p = first_word_p
        self.tau0, self.tau1, self.ratio, self.min_total = tau0, tau1, ratio, min_total
        self.question = question_concept
        self.deictic_first: dict[str, str] = {}
        for c in self.index:
            if c.kind == "deictic":
                for w in c.paper_words:
                    self.deictic_first.setdefault(w.lower(), c.name)
        self._matrix = None

    def warm(self) -> None:
        self._prepare()

    def _prepare(self):
        if self._matrix is None:
            import numpy as np

            kv = self.kv
            rows, owner = [], []
            names = self.index.names()
            for ci, c in enumerate(self.index):
                for w in c.paper_words:
                    v = _lookup(kv, w)
                    if v is not None:
                        rows.append(v)
                        owner.append(ci)
            if not rows:
                raise engine_error("ENG-E013", "the word vectors know none of the concept words",
                                   hint="use English word vectors (word2vec or GloVe), or the embedded default")
            order = np.argsort(np.asarray(owner), kind="stable")
            m = np.asarray(rows, dtype=np.float32)[order]
            own = np.asarray(owner)[order]
            starts = np.flatnonzero(np.r_[True, own[1:] != own[:-1]])
            self._concepts = [names[i] for i in own[starts]]
            self._matrix, self._starts = m, starts
        return self._matrix

    def _draw(self, rng: random.Random | None) -> bool:
        return self.first_word_p >= 0.5 if rng is None else rng.random() < self.first_word_p

    def decide(self, sentence: str, rng: random.Random | None = None) -> Decision:
        import numpy as np

        from .text import paper_tokens

        tokens = paper_tokens(sentence)
        if not tokens:
            return Decision(self.index.beat.name, None, "beat", {}, ["no words: beat"])
        first = tokens[0].lower()
        reasons: list[str] = []
        if first in self.deictic_first:
            if self._draw(rng):
                c = self.deictic_first[first]
                return Decision(c, tokens[0], "deictic-first-word", {c: 1.0},
                                [f"first word {tokens[0]!r} is deictic and the draw (p={self.first_word_p}) passed"])
            reasons.append(f"first word {tokens[0]!r} is deictic but the draw (p={self.first_word_p}) failed")
        if first in QUESTION_FIRST_WORDS and self.question in self.index.concepts:
            if self._draw(rng):
                return Decision(self.question, tokens[0], "question-first-word", {self.question: 1.0},
                                [f"first word {tokens[0]!r} asks a question and the draw (p={self.first_word_p}) passed"])
            reasons.append(f"first word {tokens[0]!r} asks a question but the draw (p={self.first_word_p}) failed")
        m = self._prepare()
        kv = self.kv
        vecs, used = [], []
        for t in tokens:
            v = _lookup(kv, t)
            if v is not None:
                vecs.append(v)
                used.append(t)
        if not vecs:
            return Decision(self.index.beat.name, None, "beat", {}, reasons + ["no word has a vector: beat"])
        cos = np.asarray(vecs, dtype=np.float32) @ m.T  # words x concept words
        f = np.maximum.reduceat(cos, self._starts, axis=1)  # words x concepts
        g = np.clip((f - self.tau0) / (self.tau1 - self.tau0), 0.0, 1.0)
        total = g.sum(axis=0)
        scores = {c: float(t) for c, t in zip(self._concepts, total) if t > 0}
        best = float(total.max())
        if best < self.min_total:
            return Decision(self.index.beat.name, None, "beat", scores,
                            reasons + [f"best similarity total {best:.2f} < min_total {self.min_total}: beat"])
        cands = [i for i, t in enumerate(total) if t >= self.ratio * best]
        pick = int(np.argmax(total)) if rng is None else rng.choice(cands)
        concept = self._concepts[pick]
        trigger = used[int(np.argmax(f[:, pick]))]
        reasons.append(f"similarity: T={total[pick]:.2f} (best {best:.2f}); {len(cands)} candidate(s) within "
                       f"{self.ratio:.0%} of the best: {', '.join(self._concepts[i] for i in cands[:8])}"
                       + (" ..." if len(cands) > 8 else ""))
        return Decision(concept, trigger, "similarity", scores, reasons)


def _lookup(kv: Any, word: str):
    i = kv.key_to_index.get(word)
    if i is None:
        i = kv.key_to_index.get(word.lower())
    return None if i is None else kv.vectors[i]
