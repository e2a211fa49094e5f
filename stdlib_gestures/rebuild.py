"""Rebuild the bundled library from the published LabanotationSuite gesture library.

    python -m laban.stdlib_gestures.rebuild [PUBLISHED_DIR]

Every published JSON score is converted with the project's own importer
(:mod:`laban.lang.interop`), named after its file (lowercase, spaces -> underscores),
given its concept and that concept's words from ``concepts.toml``, and written,
formatted, into one ``.lab`` file per concept (variants together). Scores that no concept
names (idle themes, utilities) go to ``themes.lab`` and ``utility.lab``. Existing files
are replaced atomically; this tool is the only writer of the library's scores.
"""

from __future__ import annotations

import sys
import tomllib
from dataclasses import replace
from pathlib import Path

from laban.compiler.emit import scores_to_lab
from laban.lang.commands import write_atomic
from laban.lang.errors import render_all
from laban.lang.interop import import_json

HERE = Path(__file__).resolve().parent
DEFAULT_SOURCE = HERE.parents[1] / "shared" / "reference" / "labanotation-suite" / "gesture-library"

HEADER = [
    "# Converted by `python -m laban.stdlib_gestures.rebuild` from Microsoft's LabanotationSuite",
    "# gesture library (gestureBotDesignKit), MIT license; see stdlib_gestures/README.md.",
]
NOTES = {
    "themes": ["# Idle themes (continue/end pairs) that the seed played between sentences; the",
               "# gesture engine does not pick them by concept: play them by name.",
               "# lint: ignore-file LAB-L003"],
    "utility": ["# Utility scores of the published library (calibration and rest poses); played by",
                "# name, never picked by the gesture engine.",
                "# lint: ignore-file LAB-L003"],
}


def gesture_name(stem: str) -> str:
    return stem.strip().lower().replace(" ", "_").replace("-", "_")


def primary_concepts(index: dict) -> dict[str, str]:
    """gesture -> the concept whose file holds it (its own name if it is a concept, else
    the first concept of the index that lists it)."""
    out: dict[str, str] = {}
    concepts = index["concept"]
    for cname, c in concepts.items():
        for g in c.get("gestures", []):
            if g in concepts:
                out[g] = g
            else:
                out.setdefault(g, cname)
    return out


def drop_restatements(score):
    """Drop symbols that restate where a column already is (the published format lists
    every part in every key frame). The motion is the same: the segment holds."""
    cols = {}
    for col, syms in score.columns.items():
        prev = score.initial.get(col)
        kept = []
        for s in syms:
            if s.value != prev:
                kept.append(s)
            prev = s.value
        if kept:
            cols[col] = tuple(kept)
    return replace(score, columns=cols)


LEAD_IN_MS = 500
MIN_MOVE_MS = 80


def _warp(score, fn):
    cols = {}
    for col, syms in score.columns.items():
        out = []
        for s in syms:
            a, b = fn(s.start), fn(s.end)
            out.append(replace(s, start=a, duration=b - a))
        cols[col] = tuple(out)
    return replace(score, columns=cols)


def performable_lead_in(score):
    """The published keyframe files open with a 50 ms move from the start pose to the
    first key pose; the older format of the same library gives that move 500 ms, which
    a robot can perform. Stretch the lead-in to 500 ms and shift the rest."""
    ends = sorted({s.end for syms in score.columns.values() for s in syms})
    if not ends or ends[0] >= LEAD_IN_MS or ends[0] >= 300:
        return score
    k = ends[0]
    return _warp(score, lambda t: round(t * LEAD_IN_MS / k) if t <= k else t + LEAD_IN_MS - k)


def absorb_short_moves(score):
    """A move shorter than 80 ms followed at once by another move of the same column
    (dirty data: a clamped negative start time) is merged into the next move."""
    cols = {}
    for col, syms in score.columns.items():
        out: list = []
        carry = None
        for i, s in enumerate(syms):
            if carry is not None:
                s = replace(s, start=carry, duration=s.end - carry)
                carry = None
            nxt = syms[i + 1] if i + 1 < len(syms) else None
            if s.duration < MIN_MOVE_MS and nxt is not None and nxt.start == s.end:
                carry = s.start
                continue
            out.append(s)
        cols[col] = tuple(out)
    return replace(score, columns=cols)


def transplant_torso(score, v1_score):
    """The keyframe files dropped the torso rotation that the older format records for
    the same gestures (beat_rotate, deictic_*_rotate, think_*...). Key poses match one to
    one, so each v1 rotation goes to the key pose with the same index."""
    turns = [s for s in v1_score.columns.get("torso", ()) if s.value.degrees]
    if not turns or "torso" in score.columns:
        return score, None
    k1 = sorted({s.end for syms in v1_score.columns.values() for s in syms})
    k2 = sorted({s.end for syms in score.columns.values() for s in syms})
    if len(k1) != len(k2):
        return score, f"{len(k1)} key poses in the older format, {len(k2)} here: torso rotation not transplanted"
    starts = [0] + k2[:-1]
    out = []
    for s in v1_score.columns["torso"]:
        i = k1.index(s.end)
        out.append(replace(s, start=starts[i], duration=k2[i] - starts[i]))
    init = dict(score.initial)
    if "torso" in v1_score.initial:
        init["torso"] = v1_score.initial["torso"]
    return replace(score, initial=init, columns={**score.columns, "torso": tuple(out)}), None


def rebuild(source: Path = DEFAULT_SOURCE, target: Path = HERE) -> int:
    index = tomllib.loads((target / "concepts.toml").read_text(encoding="utf-8"))
    primary = primary_concepts(index)
    groups: dict[str, list] = {}
    warnings = 0
    notes: dict[str, list[str]] = {}
    for path in sorted(source.glob("*.json")):
        name = gesture_name(path.stem)
        score, diags = import_json(path, name=name)
        if diags:
            warnings += len(diags)
            print(render_all(diags), file=sys.stderr)
        concept = primary.get(name)
        meta_source = f"LabanotationSuite gesture-library/{path.name}"
        v1 = source.parent / "gesture-library-v1" / path.name
        if v1.exists():
            v1_score, v1_diags = import_json(v1, name=name)
            if diags:
                # The dirty keyframe files were made by sorting the older file's poses by
                # their broken start times; the older file, with derived times, is right.
                print(f"{path.name}: using the older-format file (keyframe file is dirty)", file=sys.stderr)
                print(render_all(v1_diags), file=sys.stderr)
                score = v1_score
                meta_source = f"LabanotationSuite gesture-library-v1/{path.name}"
            else:
                score, problem = transplant_torso(score, v1_score)
                if problem:
                    print(f"{path.name}: {problem}", file=sys.stderr)
        score = drop_restatements(absorb_short_moves(performable_lead_in(score)))
        meta = replace(score.meta, source=meta_source, license="MIT", author="Microsoft (gestureBotDesignKit)")
        if not score.columns:
            notes.setdefault(name, []).append(
                "# Published without any movement (every key pose repeats the start pose).")
            notes[name].append("# lint: ignore LAB-W122")
        if concept is not None:
            meta = replace(meta, concept=concept)  # its words live in concepts.toml
            group = concept
        else:
            group = "themes" if name.startswith("theme_") else "utility"
        groups.setdefault(group, []).append(replace(score, meta=meta))
    order = {g: i for c in index["concept"].values() for i, g in enumerate(c.get("gestures", []))}
    written = 0
    for group, scores in sorted(groups.items()):
        scores.sort(key=lambda s: (order.get(s.name, 99), s.name))
        text = scores_to_lab(scores, HEADER + NOTES.get(group, []), notes)
        # 'place middle' has no direction for a limb; it is kept as published (imports
        # must round-trip) and marked where it stands.
        text = "\n".join(line + "  # lint: ignore LAB-L008 (published as 'place middle')"
                          if "place middle" in line and "#" not in line else line for line in text.split("\n"))
        write_atomic(target / f"{group}.lab", text)
        written += len(scores)
    print(f"wrote {written} scores into {len(groups)} files ({warnings} import warnings)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(rebuild(Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT_SOURCE))
