"""Speech: strokes on word onsets, and the time from text to an aligned performance.

Targets (issue 14), on Pepper over the project's own labelled sentences
(tests/fixtures/engine/conversation.csv):

- stroke-to-trigger-word-onset error, median <= 20 ms and p95 <= 50 ms, measured on the
  compiled (aligned) trajectory's samples against espeak-ng's word times; no joint limit
  exceeded (``check_limits`` on every trajectory);
- speech synthesis + alignment + compile of a cached gesture: p95 <= 100 ms per
  utterance of up to 20 words.

The stroke's arrival is read from the samples (``align.stroke_arrival``: the first sample
at which every joint moving into the stroke pose is within 3e-5 rad of it), the onset from
espeak-ng's WORD event of the trigger word (found again from the synthesis, not from the
plan). Sentences whose gesture is a beat are measured on their first stroke's word.

Run: python benchmarks/bench_speech.py [--quick] [--repeats N]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np

FIXTURES = Path(__file__).resolve().parents[1] / "tests" / "fixtures" / "engine"
OWN_SET = FIXTURES / "conversation.csv"


def _sentences(limit: int | None) -> list[str]:
    from laban.stdlib_gestures.engine import load_index
    from laban.stdlib_gestures.engine.evaluate import read_dataset

    out = [ex.sentence for ex in read_dataset(OWN_SET, load_index())]
    return out[:limit] if limit else out


def _pct(xs, q: float) -> float:
    return float(np.percentile(np.asarray(xs, float), q)) if len(xs) else float("nan")


def alignment(rt, sentences: list[str]) -> None:
    from laban.backends.runtime.align import stroke_arrival
    from laban.backends.runtime.timing import WordMark, find_trigger
    from laban.backends.trajectory import check_limits

    errs, delays, violations, stretched, beats, missing = [], [], 0, 0, 0, 0
    for text in sentences:
        p = rt.perform(text)
        if p.speech is None:
            raise SystemExit("espeak-ng's library is not installed: nothing to measure")
        if check_limits(p.trajectory, rt.robot):
            violations += 1
        if not p.strokes or p.strokes[0].get("word") is None:
            missing += 1
            continue
        s = p.schedule
        marks = [WordMark(w.word, w.start, w.end) for w in p.speech.words]
        if p.trigger_word:
            i = find_trigger(marks, p.trigger_word)
            if i is None:  # the trigger is not among the spoken words (RUN-N002): stroke on the first word
                i = 0
        else:  # a beat: its stroke's word, looked up again among espeak-ng's words
            beats += 1
            i = [round(s.speech_start + m.start, 4) for m in marks].index(p.strokes[0]["word_time"])
        onset = s.speech_start + marks[i].start
        arrived = s.motion_start + stroke_arrival(p.trajectory, p.strokes[0]["keyframe"])
        errs.append(abs(arrived - onset) * 1000)
        delays.append(s.speech_start)
        stretched += any(d.code == "RUN-N005" for d in p.diagnostics)
    e = np.asarray(errs)
    print(f"stroke-to-trigger-onset error over {len(errs)} sentences ({beats} beats; {missing} without a stroke word), "
          f"Pepper, 50 Hz samples: median {np.median(e):.1f} ms, p95 {_pct(e, 95):.1f} ms, max {e.max():.1f} ms "
          f"(targets <= 20 / <= 50 ms)")
    print(f"trajectories beyond a joint or velocity limit: {violations} of {len(sentences)} (target 0)")
    d = np.asarray(delays)
    print(f"speech delayed for the preparation (RUN-N003): {int((d > 0).sum())} of {len(d)} sentences; delay median "
          f"{np.median(d[d > 0]) if (d > 0).any() else 0:.2f} s, p95 {_pct(d[d > 0], 95) if (d > 0).any() else 0:.2f} s; "
          f"stretch bound reached (RUN-N005): {stretched}")


def latency(rt, sentences: list[str], repeats: int) -> None:
    from laban.backends.runtime.timing import count_words

    short = [s for s in sentences if count_words(s) <= 20]
    rt.precompile()  # every library gesture compiled once: the cache is warm (as `laban edge --precompile`)
    for s in short[:20]:
        rt.perform(s)
    med, p95, synth95, rest95 = [], [], [], []
    for _ in range(repeats):
        tot, syn, rest = [], [], []
        for s in short:
            t = time.perf_counter()
            p = rt.perform(s)
            tot.append((time.perf_counter() - t) * 1000)
            syn.append(p.timings_ms["speech"])
            rest.append(p.timings_ms["total"] - p.timings_ms["speech"])
            assert p.cache_hit, s
        med.append(statistics.median(tot))
        p95.append(_pct(tot, 95))
        synth95.append(_pct(syn, 95))
        rest95.append(_pct(rest, 95))
    words = [count_words(s) for s in short]
    load = os.getloadavg()[0]
    print(f"synthesis + choice + alignment + cached compile + limit check, per utterance ({len(short)} sentences, "
          f"{min(words)}-{max(words)} words, median {statistics.median(words):.0f}), min over {repeats} passes: "
          f"median {min(med):.1f} ms, p95 {min(p95):.1f} ms (target p95 <= 100 ms); of which synthesis p95 "
          f"{min(synth95):.1f} ms, the rest p95 {min(rest95):.1f} ms; under load (load average {load:.1f} on "
          f"{os.cpu_count()} cores)")
    # utterances of 15-20 words: consecutive labelled sentences joined (an agent's longer turn)
    joined, cur = [], []
    for s in sentences:
        if count_words(" ".join(cur + [s])) > 20:
            if count_words(" ".join(cur)) >= 15:
                joined.append(" ".join(cur))
            cur = []
        cur.append(s)
    joined = joined[:60]
    for s in joined[:5]:
        rt.perform(s)
    p95s, meds = [], []
    for _ in range(repeats):
        tl = []
        for s in joined:
            t = time.perf_counter()
            rt.perform(s)
            tl.append((time.perf_counter() - t) * 1000)
        p95s.append(_pct(tl, 95))
        meds.append(statistics.median(tl))
    print(f"  {len(joined)} utterances of {min(map(count_words, joined))}-{max(map(count_words, joined))} words "
          f"(consecutive labelled sentences joined), min over {repeats} passes: median {min(meds):.1f} ms, "
          f"p95 {min(p95s):.1f} ms (target p95 <= 100 ms), under load")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="the first 120 sentences only")
    ap.add_argument("--repeats", type=int, default=3, help="latency passes (the minimum is reported)")
    args = ap.parse_args()
    from laban.backends.runtime import EdgeRuntime, espeak

    if not espeak.available():
        raise SystemExit(f"no speech synthesis: {espeak.unavailable_reason()}")
    sentences = _sentences(120 if args.quick else None)
    rt = EdgeRuntime("pepper", speak=True)
    alignment(rt, sentences)
    latency(rt, sentences, args.repeats)


if __name__ == "__main__":
    main()
