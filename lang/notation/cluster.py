"""Hierarchical clustering of scores by :mod:`score distance <laban.lang.notation.distance>`.

Average linkage (UPGMA) on the distance matrix, cut into ``k`` clusters or at a
distance ``threshold``; each cluster reports its medoid (the member with the smallest
summed distance to the others). When scores carry a ``concept``, :func:`concept_purity`
tells how well clusters follow concepts (the library was grouped that way).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from laban.compiler import ir
from laban.lang.errors import Diagnostic, LabanError, Severity

from .distance import DEFAULT_SAMPLES, distance_matrix

__all__ = ["Cluster", "Clustering", "load_scores", "cluster_scores", "concept_purity", "variant_report"]


@dataclass(frozen=True)
class Cluster:
    members: tuple[str, ...]
    medoid: str
    concepts: tuple[tuple[str, int], ...]  # (concept, count), most common first
    mean_distance: float  # mean distance of members to the medoid [rad]


@dataclass(frozen=True)
class Clustering:
    clusters: tuple[Cluster, ...]
    names: tuple[str, ...]
    labels: tuple[int, ...]  # cluster index per name
    purity: float | None

    def to_json(self) -> dict:
        return {
            "n_scores": len(self.names),
            "n_clusters": len(self.clusters),
            "concept_purity": self.purity,
            "clusters": [
                {"id": i + 1, "medoid": c.medoid, "members": list(c.members),
                 "concepts": dict(c.concepts), "mean_distance_to_medoid": round(c.mean_distance, 4)}
                for i, c in enumerate(self.clusters)
            ],
        }


def load_scores(path: str | Path, *, seed: int = 0) -> tuple[list[ir.Score], list[Diagnostic]]:
    """Every score of every .lab file in a folder (or of one file). Scores that fail to
    build are skipped with their diagnostics returned."""
    from laban.stdlib_gestures import Library

    p = Path(path)
    if not p.exists():
        raise LabanError(Diagnostic("LAB-I241", Severity.ERROR, f"no such file or folder: {p}"))
    if p.is_file():
        lib = Library(p.parent)
        names = [n for n in lib.names() if lib.path(n).resolve() == p.resolve()]
    else:
        lib = Library(p)
        names = lib.names()
    if not names:
        raise LabanError(Diagnostic("LAB-I241", Severity.ERROR, f"no scores (`score NAME {{`) in .lab files under {p}"))
    scores, diags = [], []
    for n in names:
        try:
            scores.append(lib.get(n, seed=seed))
        except LabanError as e:
            diags.extend(e.diagnostics)
    return scores, diags


def concept_purity(names: Sequence[str], labels: Sequence[int], concepts: dict[str, str | None]) -> float | None:
    """Fraction of scores (with a concept) whose concept is their cluster's most common."""
    by: dict[int, Counter] = {}
    for n, l in zip(names, labels):
        c = concepts.get(n)
        if c:
            by.setdefault(l, Counter())[c] += 1
    total = sum(sum(c.values()) for c in by.values())
    if not total:
        return None
    return sum(c.most_common(1)[0][1] for c in by.values()) / total


def cluster_scores(scores: Sequence[ir.Score], *, k: int | None = None, threshold: float | None = None,
                   method: str = "resample", n: int = DEFAULT_SAMPLES, linkage: str = "average",
                   matrix: np.ndarray | None = None) -> Clustering:
    """Cluster ``scores`` into ``k`` groups or cut the tree at ``threshold`` [rad]."""
    if (k is None) == (threshold is None):
        raise LabanError(Diagnostic("LAB-I242", Severity.ERROR, "give exactly one of --k or --threshold"))
    names = [s.name for s in scores]
    if len(scores) == 0:
        return Clustering((), (), (), None)
    D = distance_matrix(scores, method=method, n=n) if matrix is None else matrix
    if len(scores) == 1:
        labels = np.array([1])
    else:
        from scipy.cluster.hierarchy import fcluster, linkage as _linkage
        from scipy.spatial.distance import squareform

        Z = _linkage(squareform(D, checks=False), method=linkage)
        if k is not None:
            if k < 1:
                raise LabanError(Diagnostic("LAB-I242", Severity.ERROR, f"--k must be at least 1, got {k}"))
            labels = fcluster(Z, t=min(k, len(scores)), criterion="maxclust")
        else:
            labels = fcluster(Z, t=float(threshold), criterion="distance")  # type: ignore[arg-type]
    concepts = {s.name: s.meta.concept for s in scores}
    groups: dict[int, list[int]] = {}
    for i, l in enumerate(labels):
        groups.setdefault(int(l), []).append(i)
    clusters = []
    for idx in sorted(groups.values(), key=lambda g: (-len(g), names[g[0]])):
        sub = D[np.ix_(idx, idx)]
        m = idx[int(np.argmin(sub.sum(axis=1)))]
        cc = Counter(concepts[names[i]] for i in idx if concepts[names[i]])
        mean = float(D[m, idx].sum() / max(1, len(idx) - 1)) if len(idx) > 1 else 0.0
        clusters.append(Cluster(tuple(names[i] for i in idx), names[m], tuple(cc.most_common()), mean))
    relabel = {}
    for ci, c in enumerate(clusters):
        for nm in c.members:
            relabel[nm] = ci
    lab = tuple(relabel[nm] for nm in names)
    return Clustering(tuple(clusters), tuple(names), lab, concept_purity(names, lab, concepts))


def variant_report(clustering: Clustering, concepts: dict[str, str | None], matrix: np.ndarray) -> dict:
    """Do variants of one concept fall together? Over the concepts with 2 or more
    scores: the fraction of same-concept pairs that share a cluster (against the
    fraction of all pairs that do: the chance level), and how often a score's nearest
    other score has its concept (against the chance of drawing one at random)."""
    names = list(clustering.names)
    lab = clustering.labels
    by: dict[str, list[int]] = {}
    for i, n in enumerate(names):
        c = concepts.get(n)
        if c:
            by.setdefault(c, []).append(i)
    multi = {c: ix for c, ix in by.items() if len(ix) >= 2}
    same = pairs = 0
    for ix in multi.values():
        for a in range(len(ix)):
            for b in range(a + 1, len(ix)):
                pairs += 1
                same += lab[ix[a]] == lab[ix[b]]
    S = len(names)
    sizes = Counter(lab)
    all_pairs = S * (S - 1) / 2
    chance_pair = sum(v * (v - 1) / 2 for v in sizes.values()) / all_pairs if all_pairs else 0.0
    nn_hit = nn_tot = 0
    chance_nn = 0.0
    D = np.array(matrix, dtype=float, copy=True)
    np.fill_diagonal(D, np.inf)
    for c, ix in multi.items():
        for i in ix:
            j = int(np.argmin(D[i]))
            nn_tot += 1
            nn_hit += concepts.get(names[j]) == c
            chance_nn += (len(ix) - 1) / (S - 1)
    return {
        "concepts_with_variants": len(multi),
        "variant_scores": sum(len(ix) for ix in multi.values()),
        "variant_pairs_same_cluster": (same / pairs) if pairs else None,
        "chance_pairs_same_cluster": chance_pair,
        "nearest_neighbour_same_concept": (nn_hit / nn_tot) if nn_tot else None,
        "chance_nearest_neighbour": (chance_nn / nn_tot) if nn_tot else None,
    }
