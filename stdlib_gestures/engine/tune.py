"""Tuning the default engine's weights, honestly: coordinate search on one set, k-fold
cross-validated figures, and a bootstrap confidence interval for an accuracy.

A weight tuned on a set is never scored on that set: :func:`cross_validate` tunes on
k-1 folds and scores the held-out fold, k times; the figure it returns is the mean of
the held-out folds' accuracies. ``benchmarks/bench_engine.py`` prints them.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, replace
from typing import Any, Sequence

from .evaluate import Example
from .index import ConceptIndex
from .lexical import LexicalEngine, LexicalOptions

__all__ = ["GRID", "START", "accuracy", "tune", "cross_validate", "bootstrap_ci", "CVResult"]

# The weights of the structure rules and the question cues, and the values tried for each.
GRID: dict[str, tuple[Any, ...]] = {
    "w_struct_me": (0.6, 0.7, 0.8, 0.9),
    "w_struct_you": (0.6, 0.7, 0.8, 0.9),
    "w_struct_that": (0.6, 0.7, 0.8, 0.9),
    "w_struct_point": (0.6, 0.7, 0.8, 0.9),
    "w_neg_imperative": (0.9, 1.1, 1.3),
    "w_proposal": (1.2, 1.6, 2.0),
    "w_topic": (0.3, 0.5, 0.7, 1.0),
    "w_aux_first": (0.4, 0.55, 0.7, 0.85),
    "w_qmark": (0.4, 0.5, 0.6),
    "w_please_marker": (0.5, 0.7, 0.9, 1.1),
    "negation_long": (3, 4, 5, 6),
}


# The hand-set values the weights had before any tuning (the starting point of the search
# in the cross-validation, so that no fold starts from weights tuned on the whole set).
START = LexicalOptions(w_struct_me=0.8, w_struct_that=0.8, w_proposal=1.2, w_topic=0.5, w_aux_first=0.4,
                       w_qmark=0.4, w_please_marker=0.9, negation_long=4)


def accuracy(engine: LexicalEngine, examples: Sequence[Example], strict: bool = False) -> float:
    """Top-1 deterministic accuracy: any label counts (``strict``: the first label only)."""
    if not examples:
        return 0.0
    ok = 0
    for ex in examples:
        c = engine.decide(ex.sentence).concept
        ok += (c == ex.labels[0]) if strict else (c in ex.labels)
    return ok / len(examples)


def _engine(index: ConceptIndex, kv: Any, options: LexicalOptions) -> LexicalEngine:
    return LexicalEngine(index=index, vectors=kv, options=options)


def tune(examples: Sequence[Example], index: ConceptIndex, kv: Any, base: LexicalOptions | None = None,
         grid: dict[str, tuple[Any, ...]] | None = None, passes: int = 2,
         strict: bool = False) -> tuple[LexicalOptions, float]:
    """Coordinate search: each weight in turn takes the grid value that scores best on
    ``examples`` (ties keep the current value), ``passes`` times over the grid. The score
    is the mean of the any-label and, with ``strict``, the primary-label accuracy."""
    opts = base or LexicalOptions()
    grid = grid or GRID
    engine = _engine(index, kv, opts)

    def score() -> float:
        a = accuracy(engine, examples)
        return (a + accuracy(engine, examples, strict=True)) / 2 if strict else a

    best = score()
    for _ in range(passes):
        changed = False
        for name, values in grid.items():
            for v in values:
                if v == getattr(opts, name):
                    continue
                trial = replace(opts, **{name: v})
                engine.options = trial
                a = score()
                if a > best + 1e-9:
                    best, opts, changed = a, trial, True
            engine.options = opts
        if not changed:
            break
    return opts, best


@dataclass
class CVResult:
    folds: int
    fold_accuracy: list[float]  # tuned on the other folds, scored on this one
    fold_accuracy_default: list[float]  # the shipped defaults, same folds
    chosen: list[dict[str, Any]]  # the weights each fold's tuning chose (those differing from the start)

    @property
    def mean(self) -> float:
        return sum(self.fold_accuracy) / len(self.fold_accuracy)

    @property
    def mean_default(self) -> float:
        return sum(self.fold_accuracy_default) / len(self.fold_accuracy_default)


def cross_validate(examples: Sequence[Example], index: ConceptIndex, kv: Any, folds: int = 5, seed: int = 0,
                   base: LexicalOptions | None = None, grid: dict[str, tuple[Any, ...]] | None = None,
                   passes: int = 2, strict: bool = True) -> CVResult:
    """k-fold cross-validation of :func:`tune` (a seeded shuffle, then k interleaved folds),
    the search starting from ``base`` (default :data:`START`, the untuned values); the
    shipped defaults are scored on the same folds for comparison."""
    base = base or START
    order = list(range(len(examples)))
    random.Random(seed).shuffle(order)
    parts = [[examples[i] for i in order[f::folds]] for f in range(folds)]
    accs, accs_default, chosen = [], [], []
    shipped = LexicalOptions()
    default_engine = _engine(index, kv, replace(base, **{k: getattr(shipped, k) for k in (grid or GRID)}))
    for f in range(folds):
        train = [ex for g, part in enumerate(parts) if g != f for ex in part]
        opts, _ = tune(train, index, kv, base=base, grid=grid, passes=passes, strict=strict)
        accs.append(accuracy(_engine(index, kv, opts), parts[f]))
        accs_default.append(accuracy(default_engine, parts[f]))
        chosen.append({k: getattr(opts, k) for k in (grid or GRID) if getattr(opts, k) != getattr(base, k)})
    return CVResult(folds, accs, accs_default, chosen)


def bootstrap_ci(correct: Sequence[bool], n_boot: int = 2000, level: float = 0.95, seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean of ``correct`` (resampled sentences)."""
    n = len(correct)
    if n == 0:
        return (0.0, 0.0)
    rng = random.Random(seed)
    vals = [1.0 if c else 0.0 for c in correct]
    means = sorted(sum(vals[rng.randrange(n)] for _ in range(n)) / n for _ in range(n_boot))
    lo = means[int((1 - level) / 2 * n_boot)]
    hi = means[min(n_boot - 1, int((1 + level) / 2 * n_boot))]
    return lo, hi
