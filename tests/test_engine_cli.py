"""`laban library`, `laban library show`, `laban say`, `laban eval-engine` through the CLI."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from laban.cli import main

OWN_SET = Path(__file__).resolve().parent / "fixtures" / "engine" / "conversation.csv"


def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_say_prints_concept_gesture_trigger(capsys):
    code, out, _ = run(capsys, "say", "Thank you very much!")
    assert code == 0
    assert "concept: thanks" in out and "gesture: thanks" in out and "trigger word: 'thank you'" in out


def test_say_json_keys(capsys):
    code, out, _ = run(capsys, "say", "Would you like some coffee?", "--json", "--seed", "3")
    assert code == 0
    obj = json.loads(out)
    assert set(obj) == {"concept", "gesture", "trigger_word", "rule", "scores"}
    assert obj["trigger_word"] and obj["scores"][obj["concept"]] > 0


def test_say_several_sentences_uses_history(capsys):
    code, out, _ = run(capsys, "say", "I think so.", "I think so.", "I think so.", "--json")
    picks = [o["gesture"] for o in json.loads(out)]
    assert code == 0 and len(picks) == 3 and picks[0] != picks[1] != picks[2]


def test_say_explain(capsys):
    code, out, _ = run(capsys, "say", "--explain", "Where is the station?")
    assert code == 0
    assert "scores: question" in out and "wh-word first" in out and "chose question" in out


def test_say_paper_engine(capsys):
    code, out, _ = run(capsys, "say", "--engine", "paper", "--first-word-p", "1", "--json", "Where is it?")
    assert code == 0 and json.loads(out)["rule"] == "question-first-word"


@pytest.mark.parametrize("argv,fragment", [
    (["say", ""], "ENG-E014"),
    (["say", "--engine", "fancy", "hi"], "ENG-E012"),
    (["say", "--first-word-p", "0.3", "hi"], "ENG-E015"),
    (["say", "--vectors", "/nonexistent/v.bin", "Famished."], "ENG-E013"),
    (["eval-engine", "/nonexistent.csv"], "ENG-E011"),
    (["library", "show", "helo"], "ENG-E010"),
])
def test_bad_input_exits_2_with_a_diagnostic(capsys, argv, fragment):
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert fragment in err and "Traceback" not in err


def test_eval_engine_json(capsys):
    code, out, _ = run(capsys, "eval-engine", str(OWN_SET), "--json", "--seeds", "1")
    obj = json.loads(out)
    assert code == 0
    assert set(obj) == {"accuracy_deterministic", "accuracy_random_mean", "majority_baseline", "n_sentences",
                        "per_concept"}
    assert obj["n_sentences"] >= 150 and obj["accuracy_deterministic"] > obj["majority_baseline"]


def test_eval_engine_text_and_min_accuracy(capsys):
    code, out, _ = run(capsys, "eval-engine", str(OWN_SET), "--seeds", "0", "--min-accuracy", "0.99")
    assert code == 1
    assert "top-1 accuracy, deterministic" in out and "majority-class baseline" in out and "worst confusions" in out


def test_library_lists_concepts(capsys):
    code, out, _ = run(capsys, "library")
    assert code == 0 and "Deictic concepts (6)" in out and "lets_go" in out and "45 concepts" in out
    code, out, _ = run(capsys, "library", "--json")
    assert len(json.loads(out)["concepts"]) == 45


def test_library_show_concept_by_alias(capsys):
    code, out, _ = run(capsys, "library", "show", "deictic_me")
    assert code == 0 and out.startswith("concept me (deictic)") and "deictic_me_l" in out
    code, out, _ = run(capsys, "library", "show", "surprised", "--json")  # an alias, and a gesture
    obj = json.loads(out)
    assert obj.get("name") == "surprise" or obj.get("concepts") == ["surprise"]
    code, out, _ = run(capsys, "library", "show", "dont_like", "--json")
    assert code == 0 and json.loads(out)["name"] == "disgust"


def test_library_show_gesture(capsys):
    from laban.stdlib_gestures import library

    assert "open_two_arms" in library().names()
    code, out, _ = run(capsys, "library", "show", "open_two_arms")
    assert code == 0 and out.startswith("gesture open_two_arms") and "concepts: surprise" in out
    assert "score open_two_arms {" in out
    code, out, _ = run(capsys, "library", "show", "open_two_arms", "--json")
    obj = json.loads(out)
    assert obj["concepts"] == ["surprise"] and obj["duration_s"] > 0


def test_command_module_imports_nothing_heavy():
    code = ("import sys, laban.stdlib_gestures.commands, laban.stdlib_gestures.engine; "
            "bad = [m for m in ('numpy', 'gensim', 'scipy', 'pyarrow') if m in sys.modules]; "
            "print(bad); sys.exit(1 if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
