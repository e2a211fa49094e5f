"""The default engine: lexicon first, word vectors only for words the lexicon lacks.

Every part below can be switched off (:class:`LexicalOptions`) so its worth is measured
(the ablation table in docs/engine.md):

- **phrases**: exact multi-word phrases ("go ahead", "lie down") outrank single words
  and consume their words; **openers** ("would you ...") count only at the start.
- **inflections**: "stopped", "hungrier", "went" match "stop", "hungry", "go".
- **weak words**: generic words of the published tables ("get", "so", "like") count half.
- **question cues**: a wh-word first, a final '?', an auxiliary verb first (are, is, do,
  did, can, could, will, may...) add to ``question``; a wh-word elsewhere does not, and
  agreement words inside a question count half.
- **deictic position**: me/you/this/that/here/there count most as the first word;
  elsewhere they are nearly everywhere and count little.
- **vector fallback** for content words, only when no lexicon word matched, with
  - **stop words** (and names, numbers) out,
  - **per-word thresholds**: a pair (sentence word s, concept word w) counts only above
    the similarity that w (and s: **hub weighting**) has with ordinary frequent words,
    instead of one global cosine that, in GloVe 50d, nearly every pair passes.
- below ``min_score``: ``beat``.
"""

from __future__ import annotations

import random
import re
from dataclasses import dataclass, fields, replace
from typing import Any, ClassVar

from .base import Decision, Engine
from .index import ConceptIndex
from .structure import DETERMINERS, PREPOSITIONS, Clause, clause
from .text import AUX_WORDS, STOP_WORDS, WH_WORDS, forms, is_question_mark, words

__all__ = ["LexicalEngine", "LexicalOptions", "ABLATIONS"]

_POINTING = frozenset(("this", "that", "here", "there"))
_PRONOUNS = frozenset("i you we they he she it there this that your my".split())
# Words that may precede the first real word of a sentence ("So, where is it?").
_LEADERS = frozenset("so and but well oh ok okay um uh hey then now".split())


@dataclass(frozen=True)
class LexicalOptions:
    phrases: bool = True
    inflections: bool = True
    weak_words: bool = True
    question_cues: bool = True
    deictic_position: bool = True
    vector_fallback: bool = True
    stop_words: bool = True
    per_word_thresholds: bool = True
    hub_weighting: bool = True
    # weights (fixed defaults, tuned on tests/fixtures/engine only)
    w_phrase: float = 1.5
    w_phrase_extra: float = 0.25  # per word beyond two
    w_word: float = 1.0
    w_weak: float = 0.5
    w_deictic_first: float = 0.45  # this/that/here/there as the first word
    w_deictic: float = 0.3
    w_person_first: float = 0.45  # me/you as the first word
    w_pointing: float = 0.4  # this/that/here/there not first ("look at this photo")
    w_wh_first: float = 1.0
    w_qmark: float = 0.5  # tuned (engine/tune.py, own set; was 0.4)
    w_aux_first: float = 0.7  # tuned (engine/tune.py, own set; was 0.4)
    w_vector: float = 0.85  # a full vector match is a content word: above the me/you/that structure (guide G7 before G9)
    min_score: float = 0.35
    ratio: float = 0.95  # random mode: candidates within this share of the best
    # vector fallback
    tau0: float = 0.4  # global ramp when per-word thresholds are off (the published one)
    tau1: float = 0.7
    quantile: float = 0.995  # per-word threshold: this quantile of similarity to frequent words
    margin: float = 0.15  # ramp width above a per-word threshold
    tau_floor: float = 0.6  # and never below this cosine (rare words have tiny thresholds)
    w_opener: float = 1.0  # factor for `openers` phrases ("would you ...")
    question_mutes: tuple[str, ...] = ("nod",)  # "Is it okay?" asks; it does not agree
    vector_max: bool = True  # vector evidence per concept: its best word, not a sum over words
    vector_if_unmatched: bool = True  # vectors only when no lexicon word or phrase matched
    skip_names: bool = True  # capitalised words inside a sentence ("My name is Pepper") are names
    n_frequent: int = 5000
    # sentence structure (engine/structure.py; the labelling guide's rule G9). The w_* weights
    # below and w_aux_first were tuned by engine/tune.py on the own set only (coordinate
    # search, mean of any-label and primary-label accuracy; 5-fold CV in bench_engine.py)
    structure: bool = True  # subject / mood / object evidence for me, you, that, this, here, there, lets_go
    w_struct_me: float = 0.7  # a statement about the speaker ("I lost my keys")
    w_struct_you: float = 0.8  # about the listener, or an imperative about their conduct
    w_struct_that: float = 0.6  # about a thing or event of the situation ("The bus is late")
    w_struct_point: float = 0.8  # a pointing subject ("This is ...", "Here is ...", "There it is")
    w_neg_imperative: float = 1.1  # "Don't ...", "You should ...": an instruction to the listener, above one content word
    w_proposal: float = 1.6  # "Let's ...": a proposal wins over the activity it proposes
    topics: bool = True  # `things` words after a determiner/preposition name the topic
    w_topic: float = 0.7  # factor for such a word
    negation_long: int = 6  # "can't" in a statement longer than this many words counts half
    request_cues: bool = True  # "can you"/"will you" is a request only with me/us/my/our/please after it
    w_please_marker: float = 1.1  # "please" in an imperative or a statement: a polite request (guide G3)
    w_short_negation: float = 1.0  # a negated statement of at most `negation_long` words is a denial
    indirect_questions: bool = True  # "Could you tell me where ...?" asks (guide G3/G4)


# name -> options change: one row of the ablation table each
ABLATIONS: dict[str, dict[str, Any]] = {
    "full": {},
    "no phrases": {"phrases": False},
    "no inflections": {"inflections": False},
    "no weak words": {"weak_words": False},
    "no question cues": {"question_cues": False},
    "no deictic position": {"deictic_position": False},
    "no vector fallback": {"vector_fallback": False},
    "no stop words (vectors on all words)": {"stop_words": False},
    "no per-word thresholds (global 0.4/0.7)": {"per_word_thresholds": False, "hub_weighting": False},
    "no hub weighting": {"hub_weighting": False},
    "no cosine floor": {"tau_floor": -1.0},
    "names mid-sentence get vectors too": {"skip_names": False},
    "agreement words count fully in questions": {"question_mutes": ()},
    "vector evidence summed over words (not the best word)": {"vector_max": False},
    "vectors also beside lexicon matches": {"vector_if_unmatched": False},
    "no sentence structure": {"structure": False},
    "no topic discount (things count fully)": {"topics": False},
    "no request cues ('can you' always a request)": {"request_cues": False},
    "negation counts fully in long statements": {"negation_long": 10 ** 6},
}

# what the structure's `person` points at
_PERSON_CONCEPT = {"speaker": "me", "listener": "you", "object": "that", "this": "this", "that": "that",
                   "here": "here", "there": "there"}
_FORMULAS = frozenset(("hello", "sorry"))  # "Excuse me, where is ...?" asks
_REQUEST_CUES = frozenset("me us my our please".split())
_WEAK_OPENERS = frozenset((("can", "you"), ("will", "you")))
_NEGATION_HITS = frozenset((("can", "not"), ("not",), ("never",)))
_INDIRECT = frozenset(WH_WORDS | {"if", "whether", "the"})


@dataclass
class _Hit:
    concept: str
    weight: float
    rule: str
    trigger: str
    pos: int
    detail: str = ""


class LexicalEngine(Engine):
    name: ClassVar[str] = "default"
    description: ClassVar[str] = "lexicon + phrases + inflections + question cues, vectors for unknown words"

    def __init__(self, index: ConceptIndex | None = None, vectors: Any = None,
                 options: LexicalOptions | None = None, **overrides: Any) -> None:
        super().__init__(index, vectors)
        opts = options or LexicalOptions()
        if overrides:
            known = {f.name for f in fields(LexicalOptions)}
            bad = sorted(set(overrides) - known)
            if bad:
                from .errors import engine_error

                raise engine_error("ENG-E015", f"unknown option(s) {', '.join(bad)}",
                                   hint=f"options are {', '.join(sorted(known))}")
            opts = replace(opts, **overrides)
        self.options = opts
        self.question = "question" if "question" in self.index.concepts else None
        self.beat = self.index.beat.name
        self.order = {c: i for i, c in enumerate(self.index.names())}
        self.word_table: dict[str, list[tuple[str, float, str]]] = {}
        # first word -> [(phrase, concept, weight, opener only, kind)], longest first
        self.phrase_table: dict[str, list[tuple[tuple[str, ...], str, float, bool, str]]] = {}
        self.vocab: set[str] = set()
        self.things: dict[str, frozenset[str]] = {c.name: frozenset(c.things) for c in self.index if c.things}
        self._build_tables()
        self._vec = None
        self._hubs: dict[int, float] = {}
        self._vcache: dict[tuple, tuple] = {}

    # ------------------------------------------------------------------ tables
    def _build_tables(self) -> None:
        o = self.options
        for c in self.index:
            if c.kind == "beat":
                continue
            entries = [(w, o.w_word, "word") for w in c.words]
            if o.weak_words:
                entries += [(w, o.w_weak, "weak-word") for w in c.weak]
            for w, weight, rule in entries:
                if c.kind == "deictic":
                    rule = "deictic-word"
                self.word_table.setdefault(w, []).append((c.name, weight, rule))
                self.vocab.add(w)
            if not o.phrases:  # without phrase matching a phrase is nothing but its words
                continue
            def pw(p: tuple[str, ...]) -> float:
                return o.w_phrase + o.w_phrase_extra * (len(p) - 2)

            entries = [(p, pw(p), False, "phrase") for p in c.phrases]
            entries += [(p, o.w_opener * pw(p), True, "opening phrase") for p in c.openers]
            # "cannot" is a word of the table even though it normalises to "can not"
            entries += [(p, o.w_word, False, "word") for p in c.compounds]
            if o.weak_words:
                entries += [(p, o.w_weak / o.w_word * pw(p), False, "weak phrase") for p in c.weak_phrases]
            for p, weight, opener, kind in entries:
                self.phrase_table.setdefault(p[0], []).append((p, c.name, weight, opener, kind))
                self.vocab.update(p)
        for lst in self.phrase_table.values():
            lst.sort(key=lambda e: -len(e[0]))

    def _forms(self, word: str) -> tuple[str, ...]:
        if not self.options.inflections:
            return (word,)
        if word in self.vocab:
            return (word,)
        return forms(word)

    # ------------------------------------------------------------------ vectors
    def warm(self) -> None:
        if self.options.vector_fallback:
            self._prepare_vectors()

    def _prepare_vectors(self):
        if self._vec is None:
            import numpy as np

            kv = self.kv
            o = self.options
            rows, owner, labels = [], [], []
            names = [c.name for c in self.index if c.kind == "expressive"]
            for ci, name in enumerate(names):
                c = self.index.concepts[name]
                for w in c.words + (c.weak if o.weak_words else ()):
                    i = kv.key_to_index.get(w)
                    if i is not None:
                        rows.append(kv.vectors[i])
                        owner.append(ci)
                        labels.append(w)
            if not rows:
                from .errors import engine_error

                raise engine_error("ENG-E013", "the word vectors know none of the concept words",
                                   hint="use English word vectors (word2vec or GloVe), or the embedded default")
            m = np.asarray(rows, dtype=np.float32)
            own = np.asarray(owner)
            starts = np.flatnonzero(np.r_[True, own[1:] != own[:-1]])
            freq = self._frequent_matrix(kv, o.n_frequent)
            if len(freq) == 0:
                freq = m
            if o.per_word_thresholds:
                thr = np.quantile(m @ freq.T, o.quantile, axis=1).astype(np.float32)
            else:
                thr = np.full(len(rows), o.tau0, dtype=np.float32)
            self._vec = {
                "m": m, "starts": starts, "concepts": [names[i] for i in own[starts]], "labels": labels,
                "thr": thr, "freq": freq, "owner": own,
            }
        return self._vec

    def _frequent_matrix(self, kv: Any, n: int):
        import numpy as np

        idx = []
        for i, w in enumerate(kv.index_to_key):
            if w.isalpha() and w not in STOP_WORDS:
                idx.append(i)
                if len(idx) >= n:
                    break
        return np.asarray(kv.vectors[idx], dtype=np.float32)

    def _vector_hits(self, candidates: list[tuple[int, str]]) -> list[_Hit]:
        """Vector evidence for the words the lexicon lacks (memoised per word list)."""
        key = tuple(candidates)
        got = self._vcache.get(key)
        if got is None:
            if len(self._vcache) > 16384:
                self._vcache.clear()
            w = self.options.w_vector or 1.0
            got = self._vcache[key] = tuple((h.concept, h.weight / w, h.rule, h.trigger, h.pos, h.detail)
                                            for h in self._vector_hits_uncached(candidates))
        w = self.options.w_vector  # the cache keeps the ramp: w_vector may change (tuning)
        return [_Hit(c, r * w, rule, t, p, d) for c, r, rule, t, p, d in got]

    def _vector_hits_uncached(self, candidates: list[tuple[int, str]]) -> list[_Hit]:
        import numpy as np

        o = self.options
        vec = self._prepare_vectors()
        kv = self.kv
        got = [(p, w, kv.key_to_index.get(w)) for p, w in candidates]
        got = [(p, w, i) for p, w, i in got if i is not None]
        if not got:
            return []
        s = np.asarray(kv.vectors[[i for _, _, i in got]], dtype=np.float32)
        cos = s @ vec["m"].T  # sentence words x concept words
        if o.per_word_thresholds:
            thr = np.maximum(vec["thr"], o.tau_floor)[None, :]
            if o.hub_weighting:
                hub = np.asarray([self._hub(i, s[r]) for r, (_, _, i) in enumerate(got)], dtype=np.float32)
                thr = np.maximum(thr, hub[:, None])
            ramp = np.clip((cos - thr) / o.margin, 0.0, 1.0)
        else:
            ramp = np.clip((cos - o.tau0) / (o.tau1 - o.tau0), 0.0, 1.0)
        best = np.maximum.reduceat(ramp, vec["starts"], axis=1)  # sentence words x concepts
        hits = []
        for r, (pos, w, _) in enumerate(got):
            for ci in np.flatnonzero(best[r] > 0):
                lo = vec["starts"][ci]
                hi = vec["starts"][ci + 1] if ci + 1 < len(vec["starts"]) else ramp.shape[1]
                j = lo + int(np.argmax(ramp[r, lo:hi]))
                hits.append(_Hit(vec["concepts"][ci], o.w_vector * float(best[r, ci]), "vector", w, pos,
                                 f"cos({w}, {vec['labels'][j]}) = {cos[r, j]:.2f}"))
        return hits

    def _hub(self, i: int, v) -> float:
        """How similar word ``i`` is to ordinary frequent words (cached per word)."""
        h = self._hubs.get(i)
        if h is None:
            import numpy as np

            sims = self._vec["freq"] @ v
            k = max(1, int(round((1.0 - self.options.quantile) * len(sims))))
            h = self._hubs[i] = float(np.partition(sims, -k)[-k])
        return h

    # ------------------------------------------------------------------ decide
    def analyse(self, sentence: str) -> tuple[list[_Hit], list[str]]:
        """All evidence for ``sentence``: the hits and the words left for vectors."""
        o = self.options
        toks = words(sentence)
        names = _names(sentence) if o.skip_names else frozenset()
        n = len(toks)
        consumed = [False] * n
        hits: list[_Hit] = []
        tf = [self._forms(t) for t in toks]
        # phrases match any inflection ("going to bed" ~ "go to bed"), even of a known word
        pf = [forms(t) if o.inflections else (t,) for t in toks]
        # the first word, skipping leaders like "so," "well," "oh,"
        first = 0
        while first < n - 1 and toks[first] in _LEADERS:
            first += 1
        # openers count at the first word, or after a greeting or apology that opens the
        # sentence ("Hello, could you help me?": guide G1)
        opener_at = {first, self._after_formula(toks, pf, first)} if o.structure else {first}
        # 1. phrases, longest first, non-overlapping
        if o.phrases and self.phrase_table:
            found = []
            for i in range(n):
                seen_first: set[str] = set()
                for f0 in pf[i]:
                    if f0 in seen_first:
                        continue
                    seen_first.add(f0)
                    for phrase, concept, weight, opener, kind in self.phrase_table.get(f0, ()):
                        k = len(phrase)
                        if opener and i not in opener_at:
                            continue
                        if i + k <= n and all(phrase[j] in pf[i + j] for j in range(1, k)):
                            exact = all(toks[i + j] == phrase[j] for j in range(k))
                            found.append((k, i, phrase, concept, weight, kind, exact))
            # longest first, then heaviest, then an exact match before an inflected one
            found.sort(key=lambda e: (-e[0], -e[4], not e[6], e[1]))
            for k, i, phrase, concept, weight, kind, _ in found:
                if any(consumed[i:i + k]):
                    continue
                for j in range(i, i + k):
                    consumed[j] = True
                hits.append(_Hit(concept, weight, "word" if kind == "word" else "phrase", " ".join(toks[i:i + k]), i,
                                 f"{kind} {' '.join(phrase)!r}"))
        # 2. single words
        leftovers: list[tuple[int, str]] = []
        seen: set[tuple[str, str]] = set()
        deictic_seen: set[str] = set()  # a deictic concept counts once: "I ... my ..." is not two
        for i, t in enumerate(toks):
            if consumed[i]:
                continue
            entry = None
            for f in tf[i]:
                if f in self.word_table:
                    entry = (f, self.word_table[f])
                    break
            if entry is None:
                if (o.vector_fallback and t.isalpha() and len(t) > 2 and t not in names
                        and not (o.stop_words and t in STOP_WORDS)):
                    leftovers.append((i, t))
                continue
            base, owners = entry
            for concept, weight, rule in owners:
                if (concept, base) in seen:
                    continue
                seen.add((concept, base))
                detail = f"word {base!r}" + (f" (from {t!r})" if base != t else "")
                if rule == "deictic-word":
                    if concept in deictic_seen:
                        continue
                    deictic_seen.add(concept)
                if rule == "deictic-word" and o.deictic_position:
                    if i == first:
                        weight = o.w_deictic_first if concept in _POINTING else o.w_person_first
                        rule, detail = "deictic-first-word", detail + " first"
                    else:
                        weight = o.w_pointing if concept in _POINTING else o.w_deictic
                hits.append(_Hit(concept, weight, rule, t, i, detail))
        # a greeting or apology opening a longer sentence ("Excuse me, where is ...?", "Hi,
        # can I ...?"): the question or request after it starts the clause (guide G1)
        if o.structure:
            for h in hits:
                k = len(h.trigger.split())
                if h.concept in _FORMULAS and h.pos == first and first + k < n - 1:
                    first = first + k
                    while first < n - 1 and toks[first] in _LEADERS:
                        first += 1
                    break
        # 3. question cues
        if o.question_cues and self.question and n:
            q = self.question
            exclaim = (toks[first] == "what" and first + 1 < n and toks[first + 1] in ("a", "an")
                       or toks[first] == "how" and not is_question_mark(sentence)
                       and (first + 1 >= n or toks[first + 1] not in AUX_WORDS | {"much", "many", "long", "far", "old", "about"}))
            if toks[first] in WH_WORDS and not exclaim:  # "What a mess!", "How nice!" are no questions
                hits.append(_Hit(q, o.w_wh_first, "question-cue", toks[first], first, "wh-word first"))
            elif toks[first] in AUX_WORDS and (is_question_mark(sentence)
                                               or (first + 1 < n and toks[first + 1] in _PRONOUNS)):
                hits.append(_Hit(q, o.w_aux_first, "question-cue", toks[first], first, "auxiliary verb first"))
            if is_question_mark(sentence):
                hits.append(_Hit(q, o.w_qmark, "question-cue", "?", n, "ends with '?'"))
        elif not o.question_cues and self.question:
            # without cues a wh-word is a plain question word anywhere, as in the tables
            for i, t in enumerate(toks):
                if t in WH_WORDS and not consumed[i]:
                    hits.append(_Hit(self.question, o.w_word, "word", t, i, f"word {t!r}"))
                    break
        if o.question_cues and o.question_mutes and any(h.rule == "question-cue" and h.trigger != "?" for h in hits):
            if is_question_mark(sentence):
                for h in hits:
                    if h.concept in o.question_mutes:
                        h.weight *= 0.5
                        h.detail += ", halved in a question"
        # 3b. sentence structure: topic words, request cues, negation, subject / mood / object
        if o.structure or o.topics or o.request_cues or o.negation_long < n:
            self._structure(sentence, toks, first, hits)
        # 4. vectors for the content words the lexicon lacks
        lexical = any(h.rule in ("word", "weak-word", "phrase") for h in hits)
        if o.vector_fallback and leftovers and not (o.vector_if_unmatched and lexical):
            vhits = self._vector_hits(leftovers)
            if o.vector_max:
                best: dict[str, _Hit] = {}
                for h in vhits:
                    if h.concept not in best or h.weight > best[h.concept].weight:
                        best[h.concept] = h
                vhits = sorted(best.values(), key=lambda h: h.pos)
            if o.topics:  # a noun after a determiner or preposition names the topic ("the shop" ~ restaurant)
                nominal = DETERMINERS | PREPOSITIONS
                for h in vhits:
                    if h.pos > 0 and toks[h.pos - 1] in nominal:
                        h.weight *= o.w_topic
                        h.detail += f", after {toks[h.pos - 1]!r}: names the topic"
            hits.extend(vhits)
        return hits, toks

    def _structure(self, sentence: str, toks: list[str], first: int, hits: list[_Hit]) -> None:
        """Adjust ``hits`` in place by the sentence's shape (engine/structure.py)."""
        o = self.options
        n = len(toks)
        cl: Clause = clause(toks, is_question_mark(sentence), start=first)
        nominal = DETERMINERS | PREPOSITIONS
        for h in hits:
            if o.topics and h.rule == "word" and h.concept in self.things and 0 < h.pos < n:
                # after a determiner or preposition, or inside a noun phrase ("the coffee machine")
                lead = toks[h.pos - 1] if toks[h.pos - 1] in nominal else (
                    toks[h.pos - 2] if h.pos >= 2 and toks[h.pos - 2] in DETERMINERS and toks[h.pos - 1] not in AUX_WORDS
                    else None)
                if lead is not None and any(f in self.things[h.concept] for f in self._forms(h.trigger)):
                    h.weight *= o.w_topic
                    h.detail += f", after {lead!r}: names the topic"
            key = tuple(h.trigger.split())
            if key == ("i", "will") and h.concept == "nod" and h.pos + 2 < n:
                h.weight = 0.0  # "All right, I will." agrees; "I will call you" is a plan
                h.detail += ", not the whole answer: no agreement"
            if (o.request_cues and key in _WEAK_OPENERS and h.detail.startswith("opening phrase")
                    and not any(t in _REQUEST_CUES for t in toks[h.pos + 2:])):
                h.weight *= 0.5
                h.detail += ", no me/us/please after it: may ask about ability"
            if key in _NEGATION_HITS and h.concept == "shake_head" and cl.mood == "statement":
                if n - cl.start > o.negation_long:
                    h.weight *= 0.5
                    h.detail += f", inside a statement of {n - cl.start} words"
                elif h.weight < o.w_short_negation:
                    h.weight = o.w_short_negation
                    h.detail += f", a short negated statement ({n - cl.start} words): a denial"
            if h.trigger == "please" and h.concept == "please" and cl.mood in ("imperative", "statement"):
                h.weight = max(h.weight, o.w_please_marker)
                h.detail += f", marks a request ({cl.mood})"
            if (h.concept in _FORMULAS and h.pos < first and cl.mood == "question" and is_question_mark(sentence)
                    and n - h.pos - len(key) >= 3):
                h.weight *= 0.5
                h.detail += ", a formula opening a question (guide G1)"
        hits[:] = [h for h in hits if h.weight > 0]
        if (o.indirect_questions and self.question and cl.mood == "question" and n > cl.start + 4
                and toks[cl.start] in ("can", "could", "would", "will") and toks[cl.start + 1] == "you"
                and toks[cl.start + 2] in ("tell", "show") and toks[cl.start + 3] == "me"
                and toks[cl.start + 4] in _INDIRECT):
            hits.append(_Hit(self.question, o.w_phrase + 0.5, "question-cue", " ".join(toks[cl.start:cl.start + 4]),
                             cl.start, "indirect question: asks for information"))
        if not o.structure:
            return
        if cl.mood == "proposal" and self._has("lets_go"):
            hits[:] = [h for h in hits if not (h.concept == "lets_go" and h.trigger == "let us")]
            if not any(h.concept == "lets_go" for h in hits):
                hits.append(_Hit("lets_go", o.w_proposal, "structure", "let us", cl.pos, cl.why))
            return
        concept = _PERSON_CONCEPT.get(cl.person or "")
        if concept is None or not self._has(concept):
            return
        if cl.person == "speaker":
            w = o.w_struct_me
        elif cl.person == "listener":
            w = o.w_neg_imperative if cl.negative else o.w_struct_you
        elif cl.person == "object" and concept == "that":
            w = o.w_struct_that
        else:
            w = o.w_struct_point
        hits[:] = [h for h in hits if not (h.concept == concept and h.rule in ("deictic-word", "deictic-first-word"))]
        hits.append(_Hit(concept, w, "structure", cl.trigger or "", cl.pos, cl.why))

    def _after_formula(self, toks: list[str], pf: list[tuple[str, ...]], first: int) -> int:
        """Where the clause starts after a greeting or apology at ``first`` (``first`` if none)."""
        n = len(toks)
        end = first
        for phrase, concept, _, opener, _ in self.phrase_table.get(toks[first], ()) if first < n else ():
            k = len(phrase)
            if concept in _FORMULAS and not opener and first + k <= n and all(
                    phrase[j] in pf[first + j] for j in range(1, k)):
                end = max(end, first + k)
        if end == first and first < n and any(c in _FORMULAS for c, _, _ in self.word_table.get(toks[first], ())):
            end = first + 1
        if end == first or end >= n - 1:
            return first
        while end < n - 1 and toks[end] in _LEADERS:
            end += 1
        return end

    def _has(self, concept: str) -> bool:
        return concept in self.index.concepts

    def decide(self, sentence: str, rng: random.Random | None = None) -> Decision:
        o = self.options
        hits, toks = self.analyse(sentence)
        scores: dict[str, float] = {}
        first_pos: dict[str, int] = {}
        for h in hits:
            scores[h.concept] = scores.get(h.concept, 0.0) + h.weight
            first_pos[h.concept] = min(first_pos.get(h.concept, h.pos), h.pos)
        reasons = [f"{h.concept}: +{h.weight:.2f} {h.rule} {h.trigger!r} ({h.detail})" for h in hits]
        if not scores or max(scores.values()) < o.min_score:
            best = max(scores.values(), default=0.0)
            reasons.append(f"best score {best:.2f} < min_score {o.min_score}: beat")
            return Decision(self.beat, None, "beat", scores, reasons)
        # highest score; ties: the concept mentioned first, then index order
        ranked = sorted(scores, key=lambda c: (-round(scores[c], 6), first_pos[c], self.order[c]))
        best = scores[ranked[0]]
        if rng is None:
            concept = ranked[0]
        else:
            concept = rng.choice([c for c in ranked if scores[c] >= o.ratio * best])
        top = max((h for h in hits if h.concept == concept), key=lambda h: (h.weight, -h.pos))
        reasons.append(f"chose {concept} (score {scores[concept]:.2f}); trigger {top.trigger!r} by rule {top.rule}")
        return Decision(concept, top.trigger, top.rule, dict(sorted(scores.items(), key=lambda kv: -kv[1])), reasons)


_RAW_WORD = re.compile(r"[A-Za-z]+")


def _names(sentence: str) -> frozenset[str]:
    """Lowercased words written with a capital inside a sentence (not after . ! ?)."""
    out = set()
    prev_end = None
    for m in _RAW_WORD.finditer(sentence):
        w = m.group()
        if prev_end is not None and w[0].isupper() and w != "I" and not w.isupper():
            gap = sentence[prev_end:m.start()]
            if not any(ch in gap for ch in ".!?"):
                out.add(w.lower())
        prev_end = m.end()
    return frozenset(out)
