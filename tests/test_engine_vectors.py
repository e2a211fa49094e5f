"""Word vectors: the embedded GloVe converted once into a cache (numpy, no gensim), loaded memory-mapped;
user word2vec/GloVe files; clear errors."""

from __future__ import annotations

import numpy as np
import pytest

from laban.lang.errors import LabanError
from laban.stdlib_gestures.engine import LexicalEngine, PaperEngine
from laban.stdlib_gestures.engine.vectors import cache_dir, cached_path, load_vectors

WORDS = {"hello": [1.0, 0.0, 0.0], "hi": [0.9, 0.1, 0.0], "thanks": [0.0, 1.0, 0.0], "grateful": [0.1, 0.9, 0.1]}


@pytest.fixture()
def cache(tmp_path, monkeypatch):
    d = tmp_path / "cache"
    monkeypatch.setenv("LABAN_CACHE_DIR", str(d))
    return d


def _write_glove(path, header: bool):
    lines = [f"{len(WORDS)} 3"] if header else []
    lines += [w + " " + " ".join(str(x) for x in v) for w, v in WORDS.items()]
    path.write_text("\n".join(lines) + "\n")


def test_cache_dir_follows_xdg(monkeypatch, tmp_path):
    monkeypatch.delenv("LABAN_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert cache_dir() == tmp_path / "laban"


def test_embedded_glove_converts_once_then_memory_maps(cache):
    for old in ("glove-6b-50d-v1", "glove-6b-50d-v2"):  # earlier formats' caches: deleted once converted
        (cache / old).mkdir(parents=True)
        (cache / old / "words.json").write_text("[]")
    kv = load_vectors()
    assert kv.vectors.shape == (400000, 50)
    assert isinstance(kv.vectors, np.memmap)
    assert np.allclose(np.linalg.norm(kv.vectors[kv.key_to_index["robot"]]), 1.0, atol=1e-5)
    target = cached_path()
    stamp = (target / "vectors.npy").stat().st_mtime_ns
    kv2 = load_vectors()
    assert (target / "vectors.npy").stat().st_mtime_ns == stamp  # not converted again
    assert kv2.key_to_index["robot"] == kv.key_to_index["robot"]
    assert [p.name for p in cache.iterdir()] == [target.name]  # no temporary folders left, no old formats


@pytest.mark.parametrize("header", [True, False], ids=["word2vec-text", "glove-text"])
def test_user_text_vectors(cache, tmp_path, header):
    src = tmp_path / ("w2v.txt" if header else "glove.txt")
    _write_glove(src, header)
    kv = load_vectors(src)
    assert set(kv.index_to_key) == set(WORDS)
    assert isinstance(kv.vectors, np.memmap)
    assert kv.vectors @ kv.vectors[kv.key_to_index["hello"]] == pytest.approx(
        [1.0, 0.9 / np.sqrt(0.82), 0.0, 0.1 / np.sqrt(0.83)], abs=1e-5)


def test_user_binary_word2vec(cache, tmp_path):
    from gensim.models import KeyedVectors

    kv = KeyedVectors(3)
    kv.add_vectors(list(WORDS), np.asarray(list(WORDS.values()), dtype=np.float32))
    src = tmp_path / "small.bin"
    kv.save_word2vec_format(str(src), binary=True)
    loaded = load_vectors(src)
    assert loaded.index_to_key == list(WORDS)


def test_engines_take_a_vectors_path(cache, tmp_path):
    src = tmp_path / "glove.txt"
    _write_glove(src, header=False)
    e = PaperEngine(vectors=str(src), first_word_p=0.0)
    assert e.decide("hi").concept == "hello"
    d = LexicalEngine(vectors=str(src)).decide("grateful")  # in the lexicon: vectors unused
    assert d.concept == "thanks"


@pytest.mark.parametrize("content", [b"", b"not vectors at all\nreally\n", b"\x00\x01\x02garbage"])
def test_bad_vector_files_are_clear_errors(cache, tmp_path, content):
    src = tmp_path / "bad.txt"
    src.write_bytes(content)
    with pytest.raises(LabanError) as e:
        load_vectors(src)
    assert e.value.diagnostics[0].code == "ENG-E013"


def test_missing_vector_file(cache, tmp_path):
    with pytest.raises(LabanError) as e:
        load_vectors(tmp_path / "nope.bin")
    assert "does not exist" in str(e.value)


def test_unwritable_cache_still_works(tmp_path, monkeypatch):
    ro = tmp_path / "ro"
    ro.mkdir()
    (ro / "laban").write_text("a file where the cache folder should be")
    monkeypatch.setenv("LABAN_CACHE_DIR", str(ro / "laban" / "sub"))
    src = tmp_path / "glove.txt"
    _write_glove(src, header=False)
    with pytest.warns(UserWarning, match="LABAN_CACHE_DIR"):
        kv = load_vectors(src)
    assert set(kv.index_to_key) == set(WORDS)


@pytest.mark.parametrize("engine", [LexicalEngine, PaperEngine])
def test_vectors_without_concept_words_are_a_clear_error(cache, tmp_path, engine):
    src = tmp_path / "fruit.txt"
    src.write_text("xylophone 0.5 0.5 0\nbanana 0 1 0\n")
    with pytest.raises(LabanError) as e:
        engine(vectors=str(src)).decide("xylophone banana")
    assert e.value.diagnostics[0].code == "ENG-E013" and "none of the concept words" in str(e.value)


def test_cached_vectors_load_without_gensim(cache):
    """A process that reads the cache imports neither gensim nor scipy (1-3 s of CPU):
    what a restarted `laban serve` pays before /v1/gesture answers."""
    import os
    import subprocess
    import sys

    load_vectors()  # converted here
    code = ("import sys; from laban.stdlib_gestures.engine.vectors import load_vectors; kv = load_vectors(); "
            "assert kv.vectors.shape == (400000, 50) and kv.key_to_index['robot'] == kv.index_to_key.index('robot'); "
            "print(sorted(m for m in ('gensim', 'scipy') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         env={**os.environ, "LABAN_CACHE_DIR": str(cache)})
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize("collide", [False, True], ids=["own-hashes", "one-hash-for-all"])
def test_word_table_finds_every_word_and_no_other(tmp_path, monkeypatch, collide):
    """The cache's word table: a word's row by binary search of its hash, checked against
    its text, so words that share a hash are still told apart."""
    from laban.stdlib_gestures.engine import vectors as V

    if collide:
        monkeypatch.setattr(V, "word_hash", lambda w: 7)
    words = ["the", "robot", "naïve", "日本", "a b", "", "robots", "Robot"]
    np.savez(tmp_path / "words.npz", **V._word_table(words))
    got, index = V._read_word_table(tmp_path / "words.npz")
    assert got == words and list(got) == words and len(index) == len(words)
    assert [index[w] for w in words] == list(range(len(words)))
    assert got.index("robots") == 6 and got[-1] == "Robot" and got[1:3] == ["robot", "naïve"]
    for absent in ("ROBOT", "robo", "the ", "日"):
        assert index.get(absent) is None and absent not in index
        with pytest.raises(ValueError):
            got.index(absent)
    assert index.get(3) is None  # not a word
