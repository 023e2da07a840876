"""Tests for core.speech.phones: the phone set, IPA, visemes and label normalisation."""
from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from core.speech import (ALIASES, CONSONANTS, IPA, PHONES, VISEMES, VOWELS, UnknownPhoneError,
                         expand, normalise)
from core.speech import phones as ph
from core.speech import viseme_of

CMU39 = ("AA AE AH AO AW AY B CH D DH EH ER EY F G HH IH IY JH K L M N NG OW OY P R S SH T "
         "TH UH UW V W Y Z ZH").split()


def test_phone_set_is_the_39_cmudict_phones_plus_sil_in_order():
    assert len(PHONES) == 40
    assert list(PHONES) == CMU39 + ["SIL"]
    assert set(VOWELS) | set(CONSONANTS) == set(CMU39)
    assert not set(VOWELS) & set(CONSONANTS)
    assert len(VOWELS) == 15 and len(CONSONANTS) == 24


def test_ipa_covers_every_phone_with_expected_symbols():
    assert set(IPA) == set(PHONES)
    assert IPA["AA"] == "ɑ" and IPA["R"] == "ɹ" and IPA["JH"] == "dʒ" and IPA["CH"] == "tʃ"
    assert IPA["TH"] == "θ" and IPA["DH"] == "ð" and IPA["ZH"] == "ʒ" and IPA["NG"] == "ŋ"
    assert all(IPA[p] for p in PHONES)


def test_visemes_partition_the_phone_set():
    members = [p for group in VISEMES.values() for p in group]
    assert sorted(members) == sorted(PHONES), "every phone in exactly one viseme"
    assert 12 <= len(VISEMES) <= 16
    for p in PHONES:
        assert p in VISEMES[viseme_of(p)]


def test_labial_and_dental_classes_are_kept_apart():
    assert set(VISEMES[viseme_of("P")]) == {"P", "B", "M"}
    assert set(VISEMES[viseme_of("F")]) == {"F", "V"}
    assert set(VISEMES[viseme_of("TH")]) == {"TH", "DH"}
    assert viseme_of("SIL") != viseme_of("M")
    assert viseme_of("ax") == viseme_of("AH")


@pytest.mark.parametrize("label, phone", [
    ("AH0", "AH"), ("ah1", "AH"), ("ER2", "ER"), ("iy", "IY"), ("Zh", "ZH"),
    ("pau", "SIL"), ("PAU", "SIL"), ("sil", "SIL"), ("sp", "SIL"), ("h#", "SIL"), ("#", "SIL"),
    ("brth", "SIL"), ("SIL", "SIL"), ("<sil>", "SIL"),
    ("ax", "AH"), ("axr", "ER"), ("el", "L"), ("em", "M"), ("en", "N"), ("dx", "T"),
    ("nx", "N"), ("hh", "HH"), ("hv", "HH"), ("ix", "IH"), ("ux", "UW"), ("ax-h", "AH"),
    ("pcl", "P"), ("  dh ", "DH"),
])
def test_normalise_known_labels(label, phone):
    assert normalise(label) == phone


def test_every_phone_normalises_to_itself_in_any_case():
    for p in PHONES:
        assert normalise(p) == p
        assert normalise(p.lower()) == p
    for v in VOWELS:
        for d in "012":
            assert normalise(v + d) == v


def test_every_festival_radio_phone_normalises():
    # the members of the radio phone set, as printed by (PhoneSet.description) with kal
    radio = ("aa ae ah ao aw ax axr ay b ch d dh dx eh el em en er ey f g hh hv ih iy jh k l "
             "m n nx ng ow oy p r s sh t th uh uw v w y z zh pau h# brth").split()
    for label in radio:
        assert normalise(label) in PHONES


def test_expand_spells_syllabics_like_cmudict():
    assert expand("el") == ("AH", "L")
    assert expand("en") == ("AH", "N")
    assert expand("em") == ("AH", "M")
    assert expand("ax") == ("AH",)
    assert expand("B") == ("B",)


@pytest.mark.parametrize("label", ["XX", "", "q", "B1", "AH3", "a-b+c", "AHH", "pau0"])
def test_unknown_labels_raise(label):
    with pytest.raises(UnknownPhoneError):
        normalise(label)


def test_unknown_label_error_names_label_path_and_line():
    with pytest.raises(UnknownPhoneError) as info:
        normalise("zz", path="/data/utt7.segs", line=12)
    err = info.value
    assert isinstance(err, ValueError)
    assert (err.label, err.path, err.line) == ("zz", "/data/utt7.segs", 12)
    msg = str(err)
    assert "'zz'" in msg and "/data/utt7.segs" in msg and "12" in msg


def test_glottal_stop_message_explains_why():
    with pytest.raises(UnknownPhoneError, match="glottal"):
        normalise("q")


@given(st.text(max_size=6))
def test_normalise_either_returns_a_phone_or_raises_unknown(label):
    try:
        out = normalise(label)
    except UnknownPhoneError as err:
        assert err.label == label
    else:
        assert out in PHONES
        key = label.strip().lower()
        assert key in ALIASES or key[:-1] in ALIASES


def test_is_vowel():
    assert ph.is_vowel("ax") and ph.is_vowel("OY1")
    assert not ph.is_vowel("M") and not ph.is_vowel("pau")
