"""`laban library`, `laban library show NAME`, `laban say`, `laban eval-engine`.

Thin handlers over :mod:`laban.stdlib_gestures.engine`; numpy and gensim load only inside
the handlers that need vectors (and there only on the first sentence that needs them).
"""

from __future__ import annotations

import argparse
import json
import sys

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("library", help="list the gesture library: concepts, their words and gestures")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--index", metavar="CONCEPTS.toml", help="a concept index other than the bundled one")
    lsub = p.add_subparsers(dest="library_command", metavar="show")
    s = lsub.add_parser("show", help="show one concept (or label alias) or one gesture")
    s.add_argument("name", metavar="NAME")
    s.add_argument("--json", action="store_true", dest="show_json", help="print JSON")
    s.add_argument("--index", metavar="CONCEPTS.toml", dest="show_index", help=argparse.SUPPRESS)
    p.set_defaults(handler=cmd_library)

    p = sub.add_parser("say", help="pick the gesture for a sentence (one or more sentences, in order)")
    p.add_argument("sentences", nargs="+", metavar="SENTENCE", help="'-' reads sentences from stdin, one a line")
    _engine_args(p)
    p.add_argument("--seed", type=int, default=None, help="random mode with this seed (default: deterministic)")
    p.add_argument("--json", action="store_true",
                   help='print {"concept", "gesture", "trigger_word", "rule", "scores"} (a list for several sentences)')
    p.add_argument("--explain", action="store_true", help="print per-concept scores, the trigger word and why")
    p.set_defaults(handler=cmd_say)

    p = sub.add_parser("eval-engine", help="accuracy of an engine on a sentence,,concept dataset")
    p.add_argument("dataset", metavar="FILE.csv")
    _engine_args(p)
    p.add_argument("--seeds", type=int, default=5, metavar="N", help="random-mode runs to average (default 5; 0 = none)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--worst", type=int, default=10, metavar="N", help="how many confusions to list (default 10)")
    p.add_argument("--min-accuracy", type=float, default=None, metavar="X",
                   help="exit 1 when the deterministic accuracy is below X")
    p.set_defaults(handler=cmd_eval_engine)


def _engine_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--engine", default="default", metavar="NAME", help="default (lexical) or paper (published rules)")
    p.add_argument("--vectors", metavar="PATH",
                   help="word2vec (.bin/text), GloVe .txt or gensim .kv file (default: embedded GloVe 6B 50d)")
    p.add_argument("--index", metavar="CONCEPTS.toml", help="a concept index other than the bundled one")
    p.add_argument("--first-word-p", type=float, default=None, metavar="P",
                   help="paper engine: probability that a first-word rule fires (default 0.5)")


def _engine(args: argparse.Namespace):
    from laban.stdlib_gestures.engine import get_engine, load_index

    from .engine.errors import engine_error

    index = load_index(args.index) if args.index else None
    options = {}
    if args.first_word_p is not None:
        if args.engine != "paper":
            raise engine_error("ENG-E015", "--first-word-p applies to --engine paper only")
        options["first_word_p"] = args.first_word_p
    return get_engine(args.engine, index=index, vectors=args.vectors, **options)


# ---------------------------------------------------------------------- library
def _library_names() -> list[str] | None:
    from laban.stdlib_gestures import library

    return library().names()


def cmd_library(args: argparse.Namespace) -> int:
    from laban.stdlib_gestures.engine import load_index

    if args.library_command == "show":
        return _show(args)
    index = load_index(args.index) if args.index else load_index()
    names = _library_names()
    indexed = index.gestures()
    unindexed = sorted(set(names) - indexed) if names is not None else []
    if args.json:
        print(json.dumps({"concepts": [c.to_json() for c in index], "unindexed_gestures": unindexed}, indent=2))
        return 0
    kinds = {"deictic": "Deictic", "expressive": "Expressive", "beat": "Beat (idle)"}
    for kind, title in kinds.items():
        group = [c for c in index if c.kind == kind]
        if not group:
            continue
        print(f"{title} concepts ({len(group)}):")
        for c in group:
            vocab = list(c.words) + [" ".join(p) for p in c.compounds + c.phrases + c.openers]
            vocab_s = ", ".join(vocab[:8]) + (f", ... (+{len(vocab) - 8})" if len(vocab) > 8 else "")
            print(f"  {c.name:12} gestures: {', '.join(c.gestures)}")
            if vocab:
                print(f"  {'':12} words: {vocab_s}")
    if unindexed:
        print(f"Gestures in no concept ({len(unindexed)}): {', '.join(unindexed)}")
    print(f"{len(index)} concepts, {len(indexed)} gestures indexed"
          + (f", {len(names)} gestures in the library" if names is not None else ""))
    return 0


def _show(args: argparse.Namespace) -> int:
    from laban.lang.errors import LabanError
    from laban.stdlib_gestures.engine import load_index

    idx_path = getattr(args, "show_index", None) or args.index
    index = load_index(idx_path) if idx_path else load_index()
    as_json = args.show_json or args.json
    name = args.name
    names = _library_names() or []
    try:
        concept = index.resolve(name)
    except LabanError:
        concept = None
    if concept is not None and (name not in names or name == concept):
        c = index.concepts[concept]
        if as_json:
            print(json.dumps(c.to_json(), indent=2))
            return 0
        print(f"concept {c.name} ({c.kind})")
        if c.aliases:
            print(f"  aliases:  {', '.join(c.aliases)}")
        print(f"  gestures: {', '.join(c.gestures)}")
        for label, items in (("words", c.words + tuple(" ".join(p) for p in c.compounds)), ("weak", c.weak), ("phrases", [" ".join(p) for p in c.phrases]),
                             ("weak phrases", [" ".join(p) for p in c.weak_phrases]),
                             ("openers", [" ".join(p) for p in c.openers]), ("things", c.things),
                             ("paper words", c.paper_words)):
            if items:
                print(f"  {label + ':':13} {', '.join(items)}")
        return 0
    if name in names:
        from laban.stdlib_gestures import library

        lib = library()
        concepts = [c.name for c in index if name in c.gestures]
        path = lib.path(name)
        score = lib.get(name)
        from laban.compiler.passes.timing import to_seconds

        duration = _duration(to_seconds(score))
        if as_json:
            print(json.dumps({"gesture": name, "concepts": concepts, "file": str(path), "duration_s": duration,
                              "meta": _meta_json(score.meta)},
                             indent=2, default=str))
            return 0
        print(f"gesture {name}  ({path.name}, {duration:.2f} s)")
        print(f"  concepts: {', '.join(concepts) or '(none)'}")
        print(_score_source(path.read_text(encoding="utf-8"), name))
        return 0
    # neither: one error listing close concepts and gestures
    import difflib

    from .engine.errors import engine_error

    close = list(dict.fromkeys(difflib.get_close_matches(name, sorted(set(index.labels) | set(names)), n=4, cutoff=0.6)))
    raise engine_error("ENG-E010", f"no concept or gesture {name!r}",
                       hint=f"did you mean {', '.join(close)}?" if close else "run `laban library` for the names")


def _meta_json(meta) -> dict:
    import dataclasses

    out = {}
    for f in dataclasses.fields(meta):
        v = getattr(meta, f.name)
        out[f.name] = [list(x) if isinstance(x, tuple) else x for x in v] if isinstance(v, tuple) else v
    return out


def _duration(timed) -> float:
    return float(timed.duration)


def _score_source(text: str, name: str) -> str:
    """The `score NAME { ... }` block of a library file (brace-balanced)."""
    import re

    m = re.search(rf"^[ \t]*score[ \t]+{re.escape(name)}[ \t]*\{{", text, re.MULTILINE)
    if not m:
        return ""
    depth, i = 0, m.start()
    for i in range(m.end() - 1, len(text)):
        if text[i] == "{":
            depth += 1
        elif text[i] == "}":
            depth -= 1
            if depth == 0:
                break
    return text[m.start():i + 1]


# ---------------------------------------------------------------------- say
def cmd_say(args: argparse.Namespace) -> int:
    from laban.stdlib_gestures.engine import Gesturer

    from .engine.errors import engine_error

    sentences: list[str] = []
    for s in args.sentences:
        if s == "-":
            sentences.extend(line.strip() for line in sys.stdin if line.strip())
        else:
            sentences.append(s)
    if not sentences or any(not s.strip() for s in sentences):
        raise engine_error("ENG-E014", "empty sentence", hint='laban say "Would you like some coffee?"')
    g = Gesturer(_engine(args), seed=args.seed)
    results = [g.say(s) for s in sentences]
    if args.json:
        objs = [r.to_json() for r in results]
        if args.explain:
            for o, r in zip(objs, results):
                o["explain"] = r.reasons
        print(json.dumps(objs[0] if len(objs) == 1 else objs, indent=None if len(objs) > 1 else 2))
        return 0
    for r in results:
        if len(results) > 1:
            print(r.sentence)
        trig = "-" if r.trigger_word is None else repr(r.trigger_word)
        print(f"concept: {r.concept}  gesture: {r.gesture}  trigger word: {trig}  rule: {r.rule}")
        if args.explain:
            top = sorted(r.scores.items(), key=lambda kv: -kv[1])[:10]
            print("  scores: " + (", ".join(f"{c} {v:.2f}" for c, v in top) or "(none)"))
            for line in r.reasons:
                print(f"  - {line}")
    return 0


# ---------------------------------------------------------------------- eval-engine
def cmd_eval_engine(args: argparse.Namespace) -> int:
    from .engine.evaluate import evaluate, read_dataset

    engine = _engine(args)
    examples = read_dataset(args.dataset, engine.index)
    report = evaluate(engine, examples, seeds=max(0, args.seeds))
    if args.json:
        print(json.dumps(report.to_json(), indent=2))
    else:
        print(report.render(worst=args.worst))
    if args.min_accuracy is not None and report.accuracy_deterministic < args.min_accuracy:
        print(f"deterministic accuracy {report.accuracy_deterministic:.3f} < {args.min_accuracy}", file=sys.stderr)
        return 1
    return 0
