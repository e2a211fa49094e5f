"""Gesture engine: vector load time, selection time, accuracy before/after, CV, ablation.

Targets (issue 15): on the dev set (tests/fixtures/engine/dev.csv, labelled by the guide
of docs/engine.md before any engine ran on it) the default engine deterministic >= 0.80,
with a bootstrap confidence interval and per concept; 5-fold cross-validated figures for
the tuned weights; selection <= 0.5 ms per sentence; vectors load <= 0.5 s (warm cache,
memory-mapped gensim file). "Before" is the engine of commit BEFORE_REV (the last commit
before issue 15 changed the engine), rebuilt from git into a temporary folder.

Run: python benchmarks/bench_engine.py [--quick] [--no-cv] [--ablation] [--before REV]
     (--quick: timings only; --no-cv skips the ~5 min cross-validation)
"""

from __future__ import annotations

import argparse
import importlib
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from laban.stdlib_gestures.engine import LexicalEngine, PaperEngine, load_index
from laban.stdlib_gestures.engine.evaluate import ablation, evaluate, knock_out, read_dataset
from laban.stdlib_gestures.engine.tune import GRID, START, bootstrap_ci, cross_validate
from laban.stdlib_gestures.engine.vectors import cached_path, load_vectors

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = ROOT / "tests" / "fixtures" / "engine"
DEV_SET = FIXTURES / "dev.csv"
OWN_SET = FIXTURES / "conversation.csv"
SECOND_SET = FIXTURES / "holdout.csv"
BEFORE_REV = "36b2f0c"  # dev set committed, engine not yet changed

_LOAD = """
import time
t0 = time.perf_counter()
from gensim.models import KeyedVectors
from laban.stdlib_gestures.engine.vectors import load_vectors
t1, c1 = time.perf_counter(), time.process_time()
kv = load_vectors()
kv.vectors[kv.key_to_index["robot"]].sum()
t2, c2 = time.perf_counter(), time.process_time()
print(t1 - t0, t2 - t1, c2 - c1)
"""


def timings() -> None:
    target = cached_path()
    if not (target / "vectors.kv").is_file():
        t = time.perf_counter()
        load_vectors()
        print(f"cold cache: converted the embedded GloVe 6B 50d once in {time.perf_counter() - t:.2f} s -> {target}")
    imports, loads, cpus = [], [], []
    for _ in range(5):
        out = subprocess.run([sys.executable, "-c", _LOAD], capture_output=True, text=True, check=True).stdout
        a, b, c = map(float, out.split())
        imports.append(a)
        loads.append(b)
        cpus.append(c)
    print(f"vector load, warm cache, fresh process (memory-mapped): median {statistics.median(loads) * 1000:.0f} ms "
          f"wall, min {min(loads) * 1000:.0f} ms, CPU median {statistics.median(cpus) * 1000:.0f} ms "
          f"(target <= 500 ms); `import gensim` before it: median {statistics.median(imports) * 1000:.0f} ms")
    print(f"  machine load average now: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")

    index = load_index()
    sentences = [ex.sentence for ex in read_dataset(DEV_SET, index)] + [ex.sentence for ex in read_dataset(OWN_SET, index)]
    kv = load_vectors()
    for engine in (LexicalEngine(index=index, vectors=kv), PaperEngine(index=index, vectors=kv)):
        engine.warm()
        t, c = time.perf_counter(), time.process_time()
        for s in sentences:  # first pass: caches of word forms and word hubness filled
            engine.decide(s)
        cold = (time.perf_counter() - t) / len(sentences)
        cold_cpu = (time.process_time() - c) / len(sentences)
        wall, cpu = [], []
        for _ in range(5):
            t, c = time.perf_counter(), time.process_time()
            for s in sentences:
                engine.decide(s)
            wall.append((time.perf_counter() - t) / len(sentences))
            cpu.append((time.process_time() - c) / len(sentences))
        print(f"selection, engine {engine.name}: {min(wall) * 1000:.3f} ms per sentence wall, {min(cpu) * 1000:.3f} ms "
              f"CPU (best of 5 passes over {len(sentences)} sentences; first pass, cold caches {cold * 1000:.3f} ms "
              f"wall, {cold_cpu * 1000:.3f} ms CPU; target <= 0.5 ms)")


def before_engine(rev: str, kv):
    """The default engine as it was at ``rev``: its engine package and concepts.toml read
    from git into a temporary package (it imports only ``laban.lang`` besides itself)."""
    try:
        files = subprocess.run(["git", "-C", str(ROOT), "ls-tree", "--name-only", f"{rev}:stdlib_gestures/engine"],
                               capture_output=True, text=True, check=True).stdout.split()
        tmp = Path(tempfile.mkdtemp(prefix="laban-before-"))
        pkg = tmp / "laban_engine_before"
        (pkg / "engine").mkdir(parents=True)
        (pkg / "__init__.py").write_text("")
        wanted = [(f"stdlib_gestures/engine/{f}", pkg / "engine" / f) for f in files if f.endswith(".py")]
        wanted.append(("stdlib_gestures/concepts.toml", pkg / "concepts.toml"))
        for src, dest in wanted:
            blob = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:{src}"], capture_output=True, check=True).stdout
            dest.write_bytes(blob)
    except (OSError, subprocess.CalledProcessError) as e:
        print(f"(before: engine of {rev} not available from git: {e})")
        return None, None
    sys.path.insert(0, str(tmp))
    mod = importlib.import_module("laban_engine_before.engine")
    importlib.import_module("laban_engine_before.engine.evaluate")
    engine = mod.LexicalEngine(vectors=kv)
    return engine, mod


def _row(label: str, ex, rep, strict: bool = True) -> str:
    correct = [p in e.labels for e, p in rep.predictions]
    lo, hi = bootstrap_ci(correct)
    s = sum(p == e.labels[0] for e, p in rep.predictions) / len(ex)
    return (f"| {label} | {rep.n_sentences} | {rep.majority_baseline:.3f} ({rep.majority_concept}) | "
            f"**{rep.accuracy_deterministic:.3f}** [{lo:.3f}, {hi:.3f}] | {s:.3f} | "
            + (f"{rep.accuracy_random_mean:.3f} |" if rep.accuracy_random_mean is not None else "- |"))


def accuracy(rev: str, cv: bool, do_ablation: bool) -> None:
    index = load_index()
    kv = load_vectors()
    after = LexicalEngine(index=index, vectors=kv)
    before, old_mod = before_engine(rev, kv)
    paper = PaperEngine(index=index, vectors=kv)
    sets = [("dev set (never tuned on)", DEV_SET), ("own set, relabelled (tuned on)", OWN_SET),
            ("old second set, old labels", SECOND_SET)]
    print("\nAccuracy, top-1 deterministic; 'any' counts any label of a sentence, [95 % bootstrap interval, "
          "2000 resamples]; 'strict' counts the primary label only:\n")
    print("| set / engine | sentences | majority baseline | any label [95 % CI] | strict | random mode (5 seeds) |")
    print("| --- | --- | --- | --- | --- | --- |")
    reports = {}
    for label, path in sets:
        ex = read_dataset(path, index)
        rows = [("default, after", after), ("default, before", before), ("paper", paper)]
        for name, eng in rows:
            if eng is None:
                continue
            if eng is before:
                old_ex = old_mod.evaluate.read_dataset(path, eng.index)
                rep = old_mod.evaluate.evaluate(eng, old_ex, seeds=5)
            else:
                rep = evaluate(eng, ex, seeds=5)
            reports[(label, name)] = rep
            print(_row(f"{label}: {name}", ex, rep))

    for label in ("dev set (never tuned on)", "own set, relabelled (tuned on)"):
        a, b = reports[(label, "default, after")], reports.get((label, "default, before"))
        print(f"\nPer concept on the {label} (recall / precision; support):\n")
        print("| concept | support | before recall | before precision | after recall | after precision |")
        print("| --- | --- | --- | --- | --- | --- |")

        def f(x):
            return "-" if x is None else f"{x:.2f}"

        for c, m in sorted(a.per_concept.items(), key=lambda kv: (-kv[1]["support"], kv[0])):
            if not m["support"]:
                continue
            mb = b.per_concept.get(c, {}) if b is not None else {}
            print(f"| {c} | {m['support']} | {f(mb.get('recall'))} | {f(mb.get('precision'))} | "
                  f"{f(m['recall'])} | {f(m['precision'])} |")
        never = [f"{c} {m['predicted']}x" for c, m in a.per_concept.items() if m["support"] == 0 and m["predicted"]]
        print("\nPredicted without support (after): " + (", ".join(never) or "none"))

    if cv:
        own = read_dataset(OWN_SET, index)
        t = time.perf_counter()
        res = cross_validate(own, index, kv, folds=5, seed=0)
        print(f"\n5-fold cross-validation of the weight tuning (engine/tune.py: coordinate search over "
              f"{', '.join(GRID)}, from the hand-set starting values tune.START, objective: mean of any-label "
              f"and primary-label accuracy) on the own set; each fold tuned on the other four, scored (any "
              f"label) on itself ({time.perf_counter() - t:.0f} s):\n")
        print("| fold | sentences | tuned on the other folds | shipped weights | weights the fold's tuning chose (vs START) |")
        print("| --- | --- | --- | --- | --- |")
        for k, (acc, acc0, ch) in enumerate(zip(res.fold_accuracy, res.fold_accuracy_default, res.chosen)):
            print(f"| {k + 1} | {len(own) // 5} | {acc:.3f} | {acc0:.3f} | {ch or 'none'} |")
        print(f"| mean | {len(own)} | **{res.mean:.3f}** | {res.mean_default:.3f} | |")
        print("(the shipped weights were tuned on the whole own set, so their fold figures are optimistic; "
              "the 'tuned on the other folds' column is the honest one; the dev set was never used)")
        start = evaluate(LexicalEngine(index=index, vectors=kv, options=START), own, seeds=0).accuracy_deterministic
        start_dev = evaluate(LexicalEngine(index=index, vectors=kv, options=START), read_dataset(DEV_SET, index),
                             seeds=0).accuracy_deterministic
        print(f"untuned starting values (tune.START): own set {start:.3f}, dev set {start_dev:.3f}")

    if do_ablation:
        dev = read_dataset(DEV_SET, index)
        own = read_dataset(OWN_SET, index)
        knocked = [knock_out(index, 0.4, seed) for seed in range(3)]
        print("\nAblation, deterministic top-1 (any label); knock-out: 40 % of each concept's words removed at "
              "random, mean of 3 draws, own set:\n")
        print("| engine / variant | dev set | own set | own set, words knocked out |")
        print("| --- | --- | --- | --- |")
        from laban.stdlib_gestures.engine.lexical import ABLATIONS

        for (name, rep), (_, rep_dev) in zip(ablation(own, index, kv), ablation(dev, index, kv)):
            if name.startswith("default: "):
                change = ABLATIONS[name[len("default: "):]]
                ko = statistics.mean(evaluate(LexicalEngine(index=k, vectors=kv, **change), own, seeds=0)
                                     .accuracy_deterministic for k in knocked)
            else:
                p = float(name.split("p=")[1])
                ko = statistics.mean(evaluate(PaperEngine(index=k, vectors=kv, first_word_p=p), own, seeds=0)
                                     .accuracy_deterministic for k in knocked)
            print(f"| {name} | {rep_dev.accuracy_deterministic:.3f} | {rep.accuracy_deterministic:.3f} | {ko:.3f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="timings only")
    ap.add_argument("--no-cv", action="store_true", help="skip the 5-fold cross-validation (about 5 min)")
    ap.add_argument("--ablation", action="store_true", help="also print the ablation table (slow)")
    ap.add_argument("--before", default=BEFORE_REV, help=f"git revision of the 'before' engine (default {BEFORE_REV})")
    args = ap.parse_args()
    timings()
    if not args.quick:
        accuracy(args.before, cv=not args.no_cv, do_ablation=args.ablation)


if __name__ == "__main__":
    main()
