"""Tests for core.speech.sentences and the project corpus sample_data/sentences.txt."""
from __future__ import annotations

import re
from collections import Counter

import pytest

from core.speech import (CONSONANTS, DEFAULT_PATH, PHONES, TRAIN_COUNT, VOWELS, Sentence,
                         UnknownWordError, load_cmudict, load_sentences, phone_contexts,
                         phone_coverage, phone_sequence, pronounce, words_of)

SPEECH = [p for p in PHONES if p != "SIL"]


@pytest.fixture(scope="module")
def sentences():
    return load_sentences()


@pytest.fixture(scope="module")
def train(sentences):
    return [s for s in sentences if s.split == "train"]


@pytest.fixture(scope="module")
def test_split(sentences):
    return [s for s in sentences if s.split == "test"]


def test_default_path_is_in_the_repository():
    assert DEFAULT_PATH.is_file()
    assert DEFAULT_PATH.parent.name == "sample_data"


def test_at_least_60_sentences_split_50_and_rest(sentences, train, test_split):
    assert len(sentences) >= 60
    assert TRAIN_COUNT == 50 and len(train) == 50 and len(test_split) == len(sentences) - 50 == 10
    assert [s.index for s in sentences] == list(range(1, len(sentences) + 1))
    assert all(s.split == "train" for s in sentences[:50])
    assert all(s.split == "test" for s in sentences[50:])


def test_file_header_explains_the_split():
    lines = DEFAULT_PATH.read_text(encoding="ascii").splitlines()
    header = [ln for ln in lines if ln.startswith("#")]
    assert header and lines[0].startswith("#")
    text = " ".join(header).lower()
    assert "1-50" in text and "held out" in text


def test_sentences_are_ascii_unique_and_5_to_14_words(sentences):
    texts = [s.text for s in sentences]
    assert len(set(texts)) == len(texts)
    for s in sentences:
        assert s.text.isascii()
        assert 5 <= len(words_of(s.text)) <= 14, s
    assert sum(s.text.endswith("?") for s in sentences) >= 5, "some questions"


def test_every_word_is_in_the_pocketsphinx_cmudict(sentences):
    table = load_cmudict()
    missing = [(s.index, w) for s in sentences for w in words_of(s.text) if w not in table]
    assert not missing


def test_all_39_phones_in_train_and_common_phones_in_test(train, test_split):
    cov = phone_coverage(train)
    assert list(cov) == SPEECH
    assert all(cov[p] > 0 for p in SPEECH), {p for p in SPEECH if cov[p] == 0}
    for p in ("ZH", "OY", "UH", "TH", "DH"):
        assert cov[p] >= 5, p
    held = phone_coverage(test_split)
    assert sum(held[p] > 0 for p in SPEECH) == 39


def test_labials_in_many_contexts(train):
    ctx = phone_contexts(train)
    for p in ("P", "B", "M", "F", "V"):
        assert len(ctx[p]) >= 8, (p, len(ctx[p]))
        neighbours = {x for pair in ctx[p] for x in pair}
        assert len(neighbours & set(VOWELS)) >= 6, p


def test_each_consonant_next_to_several_vowels(train):
    ctx = phone_contexts(train)
    for c in CONSONANTS:
        vowels = {x for pair in ctx[c] for x in pair} & set(VOWELS)
        assert len(vowels) >= 3, (c, vowels)


def test_pronounce_uses_first_cmudict_pronunciation_and_normalises():
    assert pronounce("The boy") == ["DH", "AH", "B", "OY"]
    assert pronounce("Measure, vision!") == ["M", "EH", "ZH", "ER", "V", "IH", "ZH", "AH", "N"]
    assert pronounce("isn't") == pronounce("ISN'T")
    assert all(p in PHONES for p in pronounce("A voyage of seven days."))


def test_phone_sequence_pads_with_silence():
    assert phone_sequence("boy") == ["SIL", "B", "OY", "SIL"]
    assert phone_sequence(Sentence(1, "boy", "train")) == ["SIL", "B", "OY", "SIL"]


def test_unknown_word_raises_naming_the_word():
    with pytest.raises(UnknownWordError) as info:
        pronounce("The zzxqvword ran.")
    assert info.value.word == "zzxqvword"
    assert "zzxqvword" in str(info.value)
    assert isinstance(info.value, ValueError)


def test_phone_coverage_counts():
    cov = phone_coverage(["Bob", "mop"])
    assert cov["B"] == 2 and cov["M"] == 1 and cov["P"] == 1 and cov["AA"] == 2
    assert sum(cov.values()) == 6 and "SIL" not in cov


def test_load_sentences_from_custom_file(tmp_path):
    path = tmp_path / "s.txt"
    lines = ["# header", ""] + [f"Sentence number {i} is here." for i in range(55)]
    path.write_text("\n".join(lines), encoding="utf-8")
    out = load_sentences(path)
    assert len(out) == 55 and out[0].index == 1 and out[0].text.startswith("Sentence number 0")
    assert Counter(s.split for s in out) == {"train": 50, "test": 5}


def test_sentences_are_not_from_well_known_corpora(sentences):
    famous = ["she had your dark suit", "don't ask me to carry", "birch canoe",
              "when the sunlight strikes", "quick brown fox", "glue the sheet"]
    joined = " ".join(s.text.lower() for s in sentences)
    assert not any(f in joined for f in famous)
    assert not any(re.search(r"\d", s.text) for s in sentences)
