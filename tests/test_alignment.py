"""Tests for core.speech.alignment: the Alignment model and the TextGrid / HTK / CSV / .segs
formats."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.speech import (PHONES, SILENCE, Alignment, AlignmentError, AlignmentFormatError, Segment,
                         UnknownPhoneError, Word, read_alignment, read_csv_alignment, read_lab,
                         read_segs_alignment, read_textgrid, write_alignment, write_csv_alignment,
                         write_lab, write_textgrid)


def _example() -> Alignment:
    p = [(0.0, 0.2, "SIL"), (0.2, 0.25, "HH"), (0.25, 0.31, "AH"), (0.31, 0.38, "L"),
         (0.38, 0.52, "OW"), (0.52, 0.70, "SIL"), (0.70, 0.78, "W"), (0.78, 0.9, "ER"),
         (0.9, 0.96, "L"), (0.96, 1.02, "D"), (1.02, 1.3, "SIL")]
    return Alignment(tuple(Segment(a, b, ph) for a, b, ph in p),
                     (Word(0.2, 0.52, "hello"), Word(0.70, 1.02, "world")))


def _same(a: Alignment, b: Alignment, tol: float) -> None:
    assert [s.phone for s in a.phones] == [s.phone for s in b.phones]
    np.testing.assert_allclose([(s.start, s.end) for s in a.phones],
                               [(s.start, s.end) for s in b.phones], atol=tol, rtol=0)


# ----------------------------------------------------------------------------- the model
def test_duration_phone_at_and_centres():
    al = _example().validate()
    assert al.duration == pytest.approx(1.3)
    assert al.phone_at(0.0).phone == "SIL"
    assert al.phone_at(0.2).phone == "HH"          # boundaries belong to the next phone
    assert al.phone_at(0.249).phone == "HH"
    assert al.phone_at(1.3).phone == "SIL"         # the last segment includes its end
    assert al.phone_at(1.31) is None and al.phone_at(-0.01) is None
    np.testing.assert_allclose(al.phone_centres()[:2], [0.1, 0.225])
    assert al.phone_centres().shape == (len(al.phones),)
    assert Alignment(()).duration == 0.0 and Alignment(()).phone_at(0.0) is None


def test_lists_are_converted_to_tuples():
    al = Alignment([Segment(0, 1, "AA")], [Word(0, 1, "ah")])
    assert isinstance(al.phones, tuple) and isinstance(al.words, tuple)


@pytest.mark.parametrize("phones, words, match", [
    ([(0, 0.1, "SIL"), (0.15, 0.2, "AA")], (), "gap"),
    ([(0, 0.1, "SIL"), (0.05, 0.2, "AA")], (), "overlap"),
    ([(0, 0.1, "SIL"), (0.1, 0.05, "AA")], (), "after end"),
    ([(0, 0.1, "SIL"), (0.1, 0.2, "XX")], (), "not in"),
    ([(-0.1, 0.1, "SIL")], (), "negative"),
    ([(0, float("nan"), "SIL")], (), "non-finite"),
    ([(0, 0.3, "AA")], [Word(0, 0.2, "a"), Word(0.1, 0.3, "b")], "before the previous"),
    ([(0, 0.3, "AA")], [Word(0.1, 0.5, "a")], "outside"),
])
def test_validate_rejects(phones, words, match):
    al = Alignment(tuple(Segment(*p) for p in phones), tuple(words))
    with pytest.raises(AlignmentError, match=match):
        al.validate()


def test_validate_tolerates_sub_millisecond_jitter():
    Alignment((Segment(0, 0.1, "SIL"), Segment(0.1005, 0.2, "AA"))).validate()


# ----------------------------------------------------------------------------- round trips
def test_textgrid_round_trip(tmp_path):
    al = _example()
    path = tmp_path / "x.TextGrid"
    write_textgrid(path, al)
    text = path.read_text(encoding="utf-8")
    assert 'name = "words"' in text and 'name = "phones"' in text and 'text = "sil"' in text
    back = read_textgrid(path)
    _same(al, back, 1e-9)
    assert [(w.word, w.start, w.end) for w in back.words] == \
        [(w.word, w.start, w.end) for w in al.words]
    assert [p.name for p in tmp_path.iterdir()] == ["x.TextGrid"]  # no temp files left


def test_textgrid_short_format_and_mfa_tier_names(tmp_path):
    from praatio import textgrid

    tg = textgrid.Textgrid()
    tg.addTier(textgrid.IntervalTier("spk1 - words", [(0.1, 0.4, "hi")], 0, 0.5))
    tg.addTier(textgrid.IntervalTier("spk1 - phones", [(0.1, 0.2, "HH"), (0.2, 0.4, "AY1")],
                                     0, 0.5))
    path = tmp_path / "short.TextGrid"
    tg.save(str(path), format="short_textgrid", includeBlankSpaces=True)
    al = read_textgrid(path)
    assert [s.phone for s in al.phones] == ["SIL", "HH", "AY", "SIL"]   # blanks -> SIL
    assert al.phones[-1].end == pytest.approx(0.5)
    assert [w.word for w in al.words] == ["hi"]


def test_textgrid_explicit_tier_names(tmp_path):
    from praatio import textgrid

    tg = textgrid.Textgrid()
    tg.addTier(textgrid.IntervalTier("mylabels", [(0.0, 0.3, "sil"), (0.3, 0.5, "b")], 0, 0.5))
    path = tmp_path / "named.TextGrid"
    tg.save(str(path), format="long_textgrid", includeBlankSpaces=True)
    with pytest.raises(AlignmentFormatError, match="no phone tier") as exc:
        read_textgrid(path)
    assert "mylabels" in str(exc.value) and str(path) in str(exc.value)
    assert [s.phone for s in read_textgrid(path, phone_tier="mylabels").phones] == ["SIL", "B"]
    with pytest.raises(AlignmentFormatError, match="no tier named 'words'"):
        read_textgrid(path, phone_tier="mylabels", word_tier="words")


def test_lab_round_trip_to_100ns(tmp_path):
    al = Alignment((Segment(0.0, 0.12345678, "SIL"), Segment(0.12345678, 0.3, "AA"),
                    Segment(0.3, 0.31, "SIL")))
    path = tmp_path / "x.lab"
    write_lab(path, al)
    assert path.read_text().splitlines()[0] == "0 1234568 sil"
    _same(al, read_lab(path), 0.5e-7)


def test_csv_round_trip(tmp_path):
    al = _example()
    path = tmp_path / "x.csv"
    write_csv_alignment(path, al)
    assert path.read_text().splitlines()[0] == "start,end,phone"
    _same(al, read_csv_alignment(path), 1e-6)


@pytest.mark.parametrize("ext", [".TextGrid", ".textgrid", ".lab", ".csv"])
def test_dispatch_round_trip(tmp_path, ext):
    al = _example()
    write_alignment(tmp_path / f"a{ext}", al)
    _same(al, read_alignment(tmp_path / f"a{ext}"), 1e-6)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.integers(1, 400_000), st.sampled_from(PHONES)), min_size=1,
                max_size=30))
def test_property_round_trips(tmp_path_factory, items):
    t, segs = 0.0, []
    for dur, ph in items:  # durations in 100 ns .. 40 ms
        segs.append(Segment(t, t + dur * 1e-7, ph))
        t += dur * 1e-7
    al = Alignment(tuple(segs)).validate()
    d = tmp_path_factory.mktemp("rt")
    write_lab(d / "a.lab", al)
    _same(al, read_lab(d / "a.lab"), 1e-7)
    write_csv_alignment(d / "a.csv", al)
    _same(al, read_csv_alignment(d / "a.csv"), 1e-6)


# ----------------------------------------------------------------------------- known answers
def test_lab_units_known_answer(tmp_path):
    path = tmp_path / "h.lab"
    path.write_text("0 2000000 sil\n2000000 3500000 ax -123.4 word\n\n")
    al = read_lab(path)
    assert [(s.start, s.end, s.phone, s.label) for s in al.phones] == [
        (0.0, 0.2, "SIL", "sil"), (0.2, 0.35, "AH", "ax")]


def test_lab_gap_filled_with_silence_and_first_alternative_only(tmp_path):
    path = tmp_path / "g.lab"
    path.write_text("1000000 2000000 b\n3000000 4000000 iy\n///\n0 9 zz\n")
    al = read_lab(path)
    assert [(s.start, s.end, s.phone) for s in al.phones] == [
        (0.0, 0.1, "SIL"), (0.1, 0.2, "B"), (0.2, 0.3, "SIL"), (0.3, 0.4, "IY")]


def test_segs_import(tmp_path):
    (tmp_path / "u.segs").write_text("#\n0.2000 100 pau\n0.2500 100 hh\n0.4000 100 ax\n")
    (tmp_path / "u.words").write_text("0.200000 0.400000 ha\n")
    al = read_alignment(tmp_path / "u.segs")
    assert [s.phone for s in al.phones] == ["SIL", "HH", "AH"]
    assert al.phones[2].label == "ax" and al.words == (Word(0.2, 0.4, "ha"),)
    (tmp_path / "bad.segs").write_text("#\n0.2 100 pau\n0.1 100 hh\n")
    with pytest.raises(AlignmentFormatError) as exc:
        read_segs_alignment(tmp_path / "bad.segs")
    assert exc.value.line == 3 and "bad.segs" in str(exc.value)


# ----------------------------------------------------------------------------- malformed input
@pytest.mark.parametrize("name, content, line, match", [
    ("a.lab", "0 100000 sil\n100000 2.5e6 aa\n", 2, "integers"),
    ("b.lab", "0 100000 sil\n300000 200000 aa\n", 2, "after end"),
    ("c.lab", "0 100000 sil\n50000 200000 aa\n", 2, "overlaps"),
    ("d.lab", "0 100000 sil\n200000 aa\n", 2, "both"),
    ("e.lab", "#!MLF!#\n", 1, "MLF"),
    ("f.lab", "0 100000 sil\n\x00\x01\x02\xff", 2, "binary"),
    ("g.lab", "0 100000 sil\n\xff\xfe\xfa junk", 2, "UTF"),
    ("a.csv", "start,end,phone\n0,0.1,sil\n0.1,abc,aa\n", 3, "times"),
    ("b.csv", "begin,finish,label\n0,0.1,sil\n", 1, "header"),
    ("c.csv", "start,end,phone\n0,0.1,sil\n0.05,0.2,aa\n", 3, "overlaps"),
    ("d.csv", "start,end,phone\n0,0.1,sil\n0.3,0.2,aa\n", 3, "after end"),
    ("j.TextGrid", "\x00\x17\x9c garbage", 1, "binary"),
])
def test_malformed_files_name_file_and_line(tmp_path, name, content, line, match):
    path = tmp_path / name
    path.write_bytes(content.encode("latin-1"))
    with pytest.raises(AlignmentFormatError, match=match) as exc:
        read_alignment(path)
    assert exc.value.path == str(path) and exc.value.line == line
    assert str(exc.value).startswith(f"{path}, line {line}: ")


@pytest.mark.parametrize("name, content, line", [
    ("u.lab", "0 100000 sil\n100000 200000 qq\n", 2),
    ("u.csv", "start,end,phone\n0,0.1,sil\n0.1,0.2,B1\n", 3),
])
def test_unknown_phone_names_file_and_line(tmp_path, name, content, line):
    path = tmp_path / name
    path.write_text(content)
    with pytest.raises(UnknownPhoneError) as exc:
        read_alignment(path)
    assert exc.value.path == str(path) and exc.value.line == line


def test_textgrid_unknown_phone_has_line(tmp_path):
    path = tmp_path / "u.TextGrid"
    write_textgrid(path, _example())
    text = path.read_text().replace('text = "ER"', 'text = "zzz"')
    path.write_text(text)
    with pytest.raises(UnknownPhoneError) as exc:
        read_textgrid(path)
    assert exc.value.path == str(path)
    assert text.splitlines()[exc.value.line - 1].strip() == 'text = "zzz"'



@pytest.mark.parametrize("content, match", [
    ("just some text\n", "not a Praat TextGrid"),
    ('File type = "ooTextFile"\nObject class = "TextGrid"\nxmin = 0\nxmax = oops\n', "malformed"),
])
def test_textgrid_malformed(tmp_path, content, match):
    path = tmp_path / "m.TextGrid"
    path.write_text(content)
    with pytest.raises(AlignmentFormatError, match=match) as exc:
        read_textgrid(path)
    assert str(path) in str(exc.value)


def test_empty_and_unknown_extension(tmp_path):
    (tmp_path / "e.lab").write_text("\n")
    with pytest.raises(AlignmentFormatError, match="no phone segments"):
        read_lab(tmp_path / "e.lab")
    (tmp_path / "x.json").write_text("{}")
    with pytest.raises(AlignmentFormatError, match="extension"):
        read_alignment(tmp_path / "x.json")
    with pytest.raises(AlignmentFormatError, match="extension"):
        write_alignment(tmp_path / "x.segs", _example())  # .segs is import-only


def test_silence_written_as_sil_everywhere(tmp_path):
    al = Alignment((Segment(0, 0.1, SILENCE), Segment(0.1, 0.2, "AA")))
    write_lab(tmp_path / "s.lab", al)
    assert "sil" in (tmp_path / "s.lab").read_text().split()
    write_textgrid(tmp_path / "s.TextGrid", al)
    assert 'text = "sil"' in (tmp_path / "s.TextGrid").read_text()
