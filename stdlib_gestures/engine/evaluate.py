"""Evaluate an engine on a ``sentence,,concept`` dataset (the published format).

One labelled sentence per line: the sentence, two commas, a concept label (any alias the
index knows: ``deictic_me``, ``shake_head``, ``ok``...), optionally two commas and the
justification of the label (the rule of the labelling guide in docs/engine.md that
decided). A sentence may repeat with other labels; any of its labels counts as correct.
Blank lines and ``#`` comments are skipped.
"""

from __future__ import annotations

import random
import re
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from laban.lang.spans import Span

from .base import Engine
from .errors import engine_error
from .index import ConceptIndex

_QUOTED = re.compile(r'^"((?:[^"]|"")*)",,(.*)$')

__all__ = ["Example", "read_dataset", "parse_dataset", "evaluate", "Report"]


@dataclass
class Example:
    sentence: str
    labels: list[str]  # concept names, first-seen order
    line: int = 0
    why: list[str] = field(default_factory=list)  # justification per label (may be empty)


def parse_dataset(text: str, index: ConceptIndex, filename: str = "<dataset>") -> list[Example]:
    """The examples of a dataset text, sentences merged across lines, labels resolved."""
    by_sentence: dict[str, Example] = {}
    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if ",," not in line:
            raise engine_error("ENG-E011", "expected `sentence,,concept`",
                               span=Span(filename, n, 1, n, len(raw) + 1),
                               hint="the sentence, two commas, then the concept label")
        quoted = _QUOTED.match(line)
        if quoted:  # "a sentence, with ""quotes"" or ,, inside",,label
            sentence, rest = quoted.group(1).replace('""', '"'), quoted.group(2)
        else:
            sentence, rest = line.split(",,", 1)
        label, _, why = rest.partition(",,")
        sentence, label = sentence.strip(), label.strip().strip('"').strip()
        if n == 1 and sentence.lower() == "sentence" and label.lower() in ("concept", "label"):
            continue  # a header line
        if not sentence or not label:
            raise engine_error("ENG-E011", "empty sentence or label", span=Span(filename, n, 1, n, len(raw) + 1))
        col = (len(raw) - len(raw.lstrip()) + quoted.end(1) + 1 if quoted else raw.find(",,")) + 3
        concept = index.resolve(label, span=Span(filename, n, col, n, col + len(label)))
        ex = by_sentence.setdefault(sentence, Example(sentence, [], n))
        if concept not in ex.labels:
            ex.labels.append(concept)
            ex.why.append(why.strip())
    if not by_sentence:
        raise engine_error("ENG-E011", f"{filename}: no labelled sentences")
    return list(by_sentence.values())


def read_dataset(path: str | Path, index: ConceptIndex) -> list[Example]:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except OSError as e:
        raise engine_error("ENG-E011", f"cannot read dataset {str(p)!r}: {e.strerror}")
    return parse_dataset(text, index, str(p))


@dataclass
class Report:
    engine: str
    n_sentences: int
    accuracy_deterministic: float
    accuracy_random_mean: float | None
    majority_baseline: float
    majority_concept: str
    per_concept: dict[str, dict]
    confusions: list[tuple[str, str, int]]
    predictions: list[tuple[Example, str]] = field(default_factory=list, repr=False)

    def to_json(self) -> dict:
        """Exactly the keys of `laban eval-engine --json`."""
        return {
            "accuracy_deterministic": round(self.accuracy_deterministic, 4),
            "accuracy_random_mean": None if self.accuracy_random_mean is None else round(self.accuracy_random_mean, 4),
            "majority_baseline": round(self.majority_baseline, 4),
            "n_sentences": self.n_sentences,
            "per_concept": self.per_concept,
        }

    def render(self, worst: int = 10) -> str:
        out = [
            f"engine {self.engine}: {self.n_sentences} sentences",
            f"  top-1 accuracy, deterministic: {self.accuracy_deterministic:.3f}",
        ]
        if self.accuracy_random_mean is not None:
            out.append(f"  top-1 accuracy, random (mean over seeds): {self.accuracy_random_mean:.3f}")
        out.append(f"  majority-class baseline ({self.majority_concept}): {self.majority_baseline:.3f}")
        out.append("  per concept (precision / recall / support):")
        for c, m in self.per_concept.items():
            p = "  -  " if m["precision"] is None else f"{m['precision']:.2f}"
            r = "  -  " if m["recall"] is None else f"{m['recall']:.2f}"
            out.append(f"    {c:14} {p:>5} / {r:>5} / {m['support']}")
        if self.confusions:
            out.append("  worst confusions (expected -> predicted: count):")
            for gold, pred, k in self.confusions[:worst]:
                out.append(f"    {gold} -> {pred}: {k}")
        return "\n".join(out)


def evaluate(engine: Engine, examples: list[Example], seeds: int = 5) -> Report:
    """Top-1 accuracy (deterministic argmax, and the mean over ``seeds`` random runs),
    the majority-class baseline, per-concept precision/recall and the worst confusions."""
    preds = [engine.decide(ex.sentence, None).concept for ex in examples]
    n = len(examples)
    acc = sum(p in ex.labels for p, ex in zip(preds, examples)) / n
    rand = None
    if seeds > 0:
        accs = []
        for seed in range(seeds):
            rng = random.Random(seed)
            accs.append(sum(engine.decide(ex.sentence, rng).concept in ex.labels for ex in examples) / n)
        rand = sum(accs) / len(accs)
    counts = Counter(c for ex in examples for c in ex.labels)
    majority, maj_n = max(counts.items(), key=lambda kv: (kv[1], kv[0] == engine.index.beat.name))
    per: dict[str, dict] = {}
    predicted = Counter(preds)
    for c in engine.index.names():
        support = counts.get(c, 0)
        tp_p = sum(1 for p, ex in zip(preds, examples) if p == c and c in ex.labels)
        if support == 0 and predicted.get(c, 0) == 0:
            continue
        per[c] = {
            "precision": round(tp_p / predicted[c], 4) if predicted.get(c) else None,
            "recall": round(tp_p / support, 4) if support else None,
            "support": support,
            "predicted": predicted.get(c, 0),
        }
    conf = Counter((ex.labels[0], p) for p, ex in zip(preds, examples) if p not in ex.labels)
    confusions = [(g, p, k) for (g, p), k in sorted(conf.items(), key=lambda kv: (-kv[1], kv[0]))]
    return Report(engine.name, n, acc, rand, maj_n / n, majority, per, confusions, list(zip(examples, preds)))


def ablation(examples: list[Example], index: ConceptIndex | None = None, vectors=None,
             rows: dict[str, dict] | None = None, seeds: int = 0) -> list[tuple[str, Report]]:
    """The default engine with each part switched off in turn (rows of
    :data:`laban.stdlib_gestures.engine.lexical.ABLATIONS`), plus the paper engine with its
    first-word draws as published (p=0.5), always and never."""
    from .lexical import ABLATIONS, LexicalEngine
    from .paper import PaperEngine

    shared = None
    out = []
    for name, change in (rows or ABLATIONS).items():
        eng = LexicalEngine(index=index, vectors=vectors if shared is None else shared, **change)
        out.append((f"default: {name}", evaluate(eng, examples, seeds=seeds)))
        if shared is None and change.get("vector_fallback", True):
            shared = eng.kv
    for p in (0.5, 1.0, 0.0):
        eng = PaperEngine(index=index, vectors=shared if shared is not None else vectors, first_word_p=p)
        out.append((f"paper: first-word p={p:g}", evaluate(eng, examples, seeds=seeds if p not in (0.0, 1.0) else 0)))
    return out


def knock_out(index: ConceptIndex, share: float, seed: int) -> ConceptIndex:
    """A copy of ``index`` with ``share`` of each concept's words removed at random (the
    first word, usually the concept's own name, stays): sentences then hold words the
    lexicon lacks, which is what the vector fallback is for."""
    from dataclasses import replace

    rng = random.Random(seed)
    concepts = {}
    for c in index:
        words = tuple(w for i, w in enumerate(c.words) if i == 0 or rng.random() >= share)
        concepts[c.name] = replace(c, words=words)
    return ConceptIndex(concepts, source=f"{index.source} (knock-out {share:.0%}, seed {seed})")
