"""The default engine: a table of sentences and the rule that must fire, determinism,
history, and the paper engine's published rules on hand-made vectors."""

from __future__ import annotations

import random

import numpy as np
import pytest

from laban.lang.errors import LabanError
from laban.stdlib_gestures.engine import Gesturer, LexicalEngine, PaperEngine, get_engine, load_index

# sentence, concept, rule (None: any), trigger (None: any)
CASES = [
    ("Thank you very much!", "thanks", "phrase", "thank you"),
    ("Hello!", "hello", "word", "hello"),
    ("Good morning, everyone.", "hello", "phrase", "good morning"),
    ("Where is the station?", "question", "question-cue", "where"),
    ("So, what do you think?", "question", None, None),
    ("What a mess!", "surprise", "word", "mess"),  # an exclamation, not a question
    ("How interesting!", "interesting", "word", "interesting"),
    ("Are you hungry?", "question", "question-cue", None),  # a yes/no question asks (guide G4)
    ("Did you see that?", "question", "phrase", "did you"),  # the published opener
    ("I'm so hungry.", "hungry", "word", "hungry"),
    ("I stopped smoking.", "quit", "word", "stopped"),  # inflection
    ("She went home.", "go", "word", "went"),  # irregular inflection
    ("Let's go!", "lets_go", "phrase", "let us go"),
    ("Let's dance!", "lets_go", "structure", "let us"),  # a proposal wins over its activity (G5)
    ("Go ahead.", "please", "phrase", "go ahead"),
    ("I need to lie down.", "tired", "phrase", "lie down"),
    ("Would you like some coffee?", "please", "phrase", "would you like"),
    ("What would you like to drink?", "question", None, None),  # "would you" opens no request here
    ("This is my friend.", "this", "structure", "this"),
    ("You look tired.", "tired", "word", "tired"),
    ("I don't like spicy food.", "disgust", "phrase", "do not like"),
    ("No.", "shake_head", "word", "no"),
    ("Is it okay to take pictures here?", "question", "question-cue", None),  # asks, does not agree
    ("Sorry I'm late, the traffic was terrible.", "sorry", "word", "sorry"),  # no vector tie-breaker
    ("My name is Pepper.", "me", "structure", "my"),  # a name gets no vector
    ("I won't.", "shake_head", "word", "will not"),  # a compound word weighs as a word
    ("Here you go.", "here", "phrase", "here you go"),
    ("Look at this photo.", "this", "structure", "this"),
    ("Thank you, call me later.", "thanks", "phrase", "thank you"),
    ("The meeting starts at three.", "that", "structure", "the"),  # an event of the situation
    ("He plays tennis on Sundays.", "beat", "beat", None),  # a third person: nothing to point at
    ("I lost my keys again.", "me", "structure", "i"),  # about the speaker (guide G9)
    ("Close the window.", "that", "structure", "the"),  # an imperative about a thing
    ("Don't do that!", "you", "structure", "do"),  # a reproach to the listener
    ("Wash your hands.", "you", "structure", "wash"),
    ("You should see a doctor.", "you", "structure", "you"),  # advice beats nothing stronger
    ("There is a bank near the station.", "that", "structure", "there is"),  # existential
    ("The coffee machine is broken.", "bad", "word", "broken"),  # coffee/machine name the topic
    ("Can you swim?", "question", "question-cue", None),  # ability, no request cue
    ("Can you help me?", "please", "phrase", "can you"),  # a request: 'me' after it
    ("Could you tell me where the station is?", "question", "question-cue", None),  # indirect question
    ("Excuse me, does this bus go downtown?", "question", "question-cue", None),  # a formula opens it
    ("I'll call you tomorrow.", "say", "word", "call"),  # "I will" agrees only as the whole answer
    ("All right, I will.", "nod", "phrase", "all right"),
    ("Please sit here.", "please", "weak-word", "please"),  # 'please' marks the request
    ("", "beat", "beat", None),
]


@pytest.fixture(scope="module")
def engine():
    e = get_engine("default")
    e.warm()
    return e


@pytest.mark.parametrize("sentence,concept,rule,trigger", CASES)
def test_default_engine_table(engine, sentence, concept, rule, trigger):
    d = engine.decide(sentence)
    assert d.concept == concept, d.reasons
    if rule is not None:
        assert d.rule == rule, d.reasons
    if trigger is not None:
        assert d.trigger_word == trigger, d.reasons


def test_unknown_words_fall_back_to_vectors(engine):
    # neither word is in a word list; GloVe puts them near "tasty" and "delighted"
    d = engine.decide("The lasagna was scrumptious.")
    assert d.concept == "good" and d.rule == "vector" and d.trigger_word == "scrumptious"
    # a weak similarity (famished ~ starving 0.64, near the floor) alone stays below min_score
    assert engine.decide("Famished.").concept == "beat"
    d = engine.decide("I'm thrilled!")  # a strong vector match outranks a leading "I"
    assert d.concept == "happy" and d.rule == "vector" and d.trigger_word == "thrilled"


def test_deterministic_mode_is_repeatable(engine):
    sents = ["Hello!", "Hi there", "Hey", "Good morning"]
    a = [Gesturer(engine).say(s).gesture for s in sents]
    b = [Gesturer(engine).say(s).gesture for s in sents]
    assert a == b


def test_seeded_mode_is_reproducible(engine):
    sents = ["Hello!", "Thanks", "I think so", "I think so", "Where is it?", "Wow"] * 3
    a = [(r.concept, r.gesture) for r in map(Gesturer(engine, seed=7).say, sents)]
    b = [(r.concept, r.gesture) for r in map(Gesturer(engine, seed=7).say, sents)]
    assert a == b


@pytest.mark.parametrize("seed", [None, 0, 1, 2])
def test_history_never_repeats_a_variant(engine, seed):
    g = Gesturer(engine, seed=seed)
    picks = [g.say("I think so.").gesture for _ in range(12)]
    assert len(set(picks)) > 1
    assert all(a != b for a, b in zip(picks, picks[1:]))


def test_single_variant_concepts_repeat(engine):
    g = Gesturer(engine)
    assert [g.say("Thanks!").gesture for _ in range(3)] == ["thanks"] * 3


def test_explain_names_trigger_and_rule(engine):
    r = Gesturer(engine).say("Would you like some coffee?")
    assert r.scores["please"] > r.scores["drink"] > 0
    assert any("would you like" in line for line in r.reasons)
    assert r.reasons[-1].startswith("chose please")


def test_json_has_exactly_the_published_keys(engine):
    assert set(Gesturer(engine).say("Hi").to_json()) == {"concept", "gesture", "trigger_word", "rule", "scores"}


def test_unknown_engine_and_option():
    with pytest.raises(LabanError) as e:
        get_engine("papr")
    assert e.value.diagnostics[0].code == "ENG-E012" and "paper" in e.value.diagnostics[0].hint
    with pytest.raises(LabanError) as e:
        LexicalEngine(no_such_option=1)
    assert e.value.diagnostics[0].code == "ENG-E015"


def test_lexicon_only_engine_needs_no_vectors():
    e = LexicalEngine(vector_fallback=False)
    assert e.decide("I am thrilled.").concept == "me"  # no vectors: only the deictic first word
    assert e._kv is None


# ---------------------------------------------------------------- paper engine
class TinyVectors:
    """A KeyedVectors stand-in with hand-made unit vectors (same attributes the engines use)."""

    def __init__(self, table: dict[str, list[float]]):
        self.index_to_key = list(table)
        self.key_to_index = {w: i for i, w in enumerate(table)}
        m = np.asarray(list(table.values()), dtype=np.float32)
        self.vectors = m / np.linalg.norm(m, axis=1, keepdims=True)


def _paper(**kw) -> PaperEngine:
    def unit(deg):
        r = np.radians(deg)
        return [float(np.cos(r)), float(np.sin(r)), 0.0]

    # angles chosen so cosines are exact: cos 0 = 1, cos 60 = 0.5, cos 90 = 0
    table = {w: unit(0) for w in ("hello", "hi", "Hello", "Hi")}
    table.update({"thank": unit(90), "thanks": unit(90), "yo": unit(60), "wave": unit(30)})
    for w in ("i", "me", "my", "you", "your", "this", "that", "here", "there", "what", "where", "?"):
        table.setdefault(w, [0.0, 0.0, 1.0])
    return PaperEngine(vectors=TinyVectors(table), **kw)


def test_paper_first_word_rules_follow_the_draw():
    e = _paper(first_word_p=1.0)
    d = e.decide("Where are you?", random.Random(0))
    assert (d.concept, d.rule, d.trigger_word) == ("question", "question-first-word", "Where")
    d = e.decide("This is it", random.Random(0))
    assert (d.concept, d.rule) == ("this", "deictic-first-word")
    e0 = _paper(first_word_p=0.0)
    assert e0.decide("Where hello", random.Random(0)).rule == "similarity"
    # deterministic mode: a rule with p >= 0.5 fires
    assert _paper().decide("Where hello").rule == "question-first-word"


def test_paper_ramp_and_candidates():
    e = _paper(first_word_p=0.0)
    # "yo" has cos 0.5 with hello: g = (0.5 - 0.4) / 0.3 = 1/3; "wave" cos 30deg = 0.866 -> 1
    d = e.decide("yo wave")
    assert d.concept == "hello" and d.rule == "similarity"
    assert d.scores["hello"] == pytest.approx(1 / 3 + 1.0, abs=1e-5)
    assert d.trigger_word == "wave"
    # thanks: "wave" cos 60deg = 0.5 -> 1/3; "yo" cos 30deg -> 1
    assert d.scores["thanks"] == pytest.approx(1.0 + 1 / 3, abs=1e-5)
    # both tie at the best T: random mode picks either
    picks = {e.decide("yo wave", random.Random(s)).concept for s in range(20)}
    assert picks == {"hello", "thanks"}


def test_paper_below_min_total_is_beat():
    e = _paper(first_word_p=0.0, min_total=2.0)
    d = e.decide("yo")
    assert d.concept == "beat" and d.rule == "beat"


def test_paper_rejects_bad_options():
    with pytest.raises(LabanError):
        _paper(first_word_p=2.0)
    with pytest.raises(LabanError):
        _paper(tau0=0.8, tau1=0.7)


def test_engines_share_one_interface(engine):
    index = load_index()
    for e in (engine, PaperEngine(index=index, vectors=engine.kv)):
        d = e.decide("Thank you!")
        assert d.concept in index.concepts and isinstance(d.scores, dict)
        r = Gesturer(e, seed=1).say("Thank you!")
        assert r.gesture in index.concepts[r.concept].gestures
