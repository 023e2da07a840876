"""Tests for core.shape.formats: iBUG .pts, LJSON v1/v2/v3, CSV, dispatch and errors."""
from __future__ import annotations

import json
import os
import pickle
from dataclasses import FrozenInstanceError

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import core.media.atomic
from core.shape import (LANDMARK_EXTENSIONS, LandmarkFormatError, LandmarkGroup, check_point_count,
                        read_csv, read_landmarks, read_ljson, read_pts, write_csv, write_landmarks,
                        write_ljson, write_pts)

HYP = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

coords = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
point_arrays = st.integers(0, 70).flatmap(lambda n: arrays(np.float64, (n, 2), elements=coords))


@st.composite
def arrays_with_missing(draw):
    pts = draw(point_arrays)
    if len(pts):
        missing = draw(st.lists(st.integers(0, len(pts) - 1), max_size=len(pts)))
        pts[missing] = np.nan
    return pts


def put(tmp_path, name, content):
    """Write ``content`` (str written as raw UTF-8, or bytes) to tmp_path/name."""
    p = tmp_path / name
    p.write_bytes(content.encode("utf-8") if isinstance(content, str) else content)
    return p


def assert_points_equal(a, b, atol=1e-6):
    assert a.shape == b.shape and a.dtype == np.float64
    np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
    np.testing.assert_allclose(a, b, atol=atol, rtol=1e-12, equal_nan=True)


def no_temp_files(folder):
    return [p.name for p in folder.iterdir() if p.name.endswith(".tmp")] == []


def expect_error(path, line=None, contains=()):
    """Context manager: read_* must raise LandmarkFormatError naming file and line."""
    class _Check:
        def __enter__(self):
            self.cm = pytest.raises(LandmarkFormatError)
            self.info = self.cm.__enter__()
            return self.info

        def __exit__(self, *exc):
            handled = self.cm.__exit__(*exc)
            err = self.info.value
            msg = str(err)
            assert path.name in msg, msg
            assert err.path is not None and os.fspath(path) == err.path
            if line is not None:
                assert err.line == line, msg
                assert f"line {line}:" in msg, msg
            for text in contains:
                assert text in msg, msg
            return handled
    return _Check()


# --------------------------------------------------------------------------- error class
def test_error_message_format_and_attributes():
    err = LandmarkFormatError("faces/img01.pts", 7, "expected two numbers 'x y', got '12.5'")
    assert str(err) == "faces/img01.pts, line 7: expected two numbers 'x y', got '12.5'"
    assert isinstance(err, ValueError)
    assert (err.path, err.line) == ("faces/img01.pts", 7)
    assert err.problem == "expected two numbers 'x y', got '12.5'"
    assert str(LandmarkFormatError("a.csv", None, "file is empty")) == "a.csv: file is empty"
    again = pickle.loads(pickle.dumps(err))
    assert str(again) == str(err)


def test_check_point_count():
    check_point_count(np.zeros((68, 2)), 68)
    with pytest.raises(LandmarkFormatError) as info:
        check_point_count(np.zeros((66, 2)), 68, path="faces/img01.pts", scheme="ibug68")
    assert str(info.value).startswith("faces/img01.pts")
    assert "has 66 points, the scheme 'ibug68' expects 68" in str(info.value)
    with pytest.raises(LandmarkFormatError, match="has 3 points, expected 5"):
        check_point_count(np.zeros((3, 2)), 5)


# --------------------------------------------------------------------------- .pts
@HYP
@given(pts=point_arrays)
def test_pts_round_trip(tmp_path, pts):
    p = tmp_path / "rt.pts"
    write_pts(p, pts)
    assert_points_equal(read_pts(p), pts)
    assert p.read_text().endswith("}\n")


def test_pts_is_one_based_on_disk(tmp_path):
    p = put(tmp_path, "one.pts", "version: 1\nn_points: 2\n{\n1 1\n10.5 20.25\n}\n")
    np.testing.assert_array_equal(read_pts(p), [[0.0, 0.0], [9.5, 19.25]])
    write_pts(p, np.array([[0.0, 0.0], [0.1234567, 99.0]]))
    lines = p.read_text().splitlines()
    assert lines[:3] == ["version: 1", "n_points: 2", "{"] and lines[-1] == "}"
    assert [float(v) for v in lines[3].split()] == [1.0, 1.0]
    assert abs(read_pts(p)[1, 0] - 0.1234567) < 1e-9


@pytest.mark.parametrize("content", [
    "version: 1\nn_points:  2\n{\n1 2\n3 4\n}\n",              # two spaces
    "version:\t1\nn_points:\t2\n{\n1\t2\n3 \t 4\n}\n",         # tabs
    "version: 1\r\nn_points: 2\r\n{\r\n1 2\r\n3 4\r\n}\r\n",   # CRLF
    "\ufeffversion: 1\nn_points: 2\n{\n1 2\n3 4\n}\n",         # UTF-8 BOM
    "version: 1\nn_points: 2\n{\n1 2\n3 4\n}",                 # no trailing newline
    "\nversion: 1\n\nn_points: 2\n\n{\n  1 2  \n\n3 4\n}\n\n  \n",  # blank lines, indents
    "version: 1\rn_points: 2\r{\r1 2\r3 4\r}\r",               # old Mac CR
    "version: 1\nn_points: 2\n{\n1.0e0 2.00\n+3 4.\n}\n",        # number spellings
])
def test_pts_tolerant_parsing(tmp_path, content):
    p = put(tmp_path, "tolerant.pts", content)
    np.testing.assert_array_equal(read_pts(p), [[0.0, 1.0], [2.0, 3.0]])


PTS_BAD = [
    # (content, line, substrings)
    ("{\n1 2\n}\n", 1, ["n_points"]),                                            # missing header
    ("version: 1\n1 2\n}\n", 2, ["1 2"]),                                        # no n_points, no brace
    ("version: 1\nn_points: 6.5\n{\n1 2\n}\n", 2, ["n_points", "6.5"]),
    ("version: 1\nn_points: lots\n{\n1 2\n}\n", 2, ["lots"]),
    ("version: 1\nn_points: 3\n{\n1 2\n3 4\n}\n", 2, ["3", "2", "n_points"]),    # count mismatch
    ("version: 1\nn_points: 1\n{\n1 2\n3 4\n}\n", 2, ["says 1", "2 points"]),
    ("version: 1\nn_points: 2\n{\n1 2\n3 abc\n}\n", 5, ["3 abc"]),              # non-numeric
    ("version: 1\nn_points: 1\n{\nnan 2\n}\n", 4, ["nan 2"]),
    ("version: 1\nn_points: 1\n{\n1 2 3\n}\n", 4, ["1 2 3"]),
    ("version: 1\nn_points: 1\n{\n1,2\n}\n", 4, []),
    ("version: 1\nn_points: 1\n1 2\n}\n", 3, ["'{'"]),                          # missing '{'
    ("version: 1\nn_points: 1\n{\n1 2\n", 4, ["'}'"]),                          # missing '}'
    ("version: 1\nn_points: 1\n", None, ["'{'"]),
    ("version: 1\nn_points: 1\n{\n1 2\n}\nextra stuff\n", 6, ["after", "extra stuff"]),
    ("version: 1\nn_points: 1\nn_points: 1\n{\n1 2\n}\n", 3, ["duplicate"]),
    ("", None, ["empty"]),
    ("  \n\n\t\n", None, ["empty"]),
    (b"version: 1\nn_points: 1\n{\n\xff\xfe 2\n}\n", 4, ["UTF-8"]),
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + bytes(range(256)), 3, ["binary"]),
]


@pytest.mark.parametrize("content,line,contains", PTS_BAD)
def test_pts_malformed(tmp_path, content, line, contains):
    p = put(tmp_path, "bad_face.pts", content)
    with expect_error(p, line, contains):
        read_pts(p)


def test_pts_single_number_message(tmp_path):
    p = put(tmp_path, "img01.pts", "version: 1\nn_points: 2\n{\n1 2\n\n12.5\n}\n")
    with pytest.raises(LandmarkFormatError) as info:
        read_pts(p)
    assert str(info.value) == f"{p}, line 6: expected two numbers 'x y', got '12.5'"


def test_write_pts_nan_is_refused_and_old_file_kept(tmp_path):
    p = tmp_path / "face.pts"
    good = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0], [7.0, 8.0]])
    write_pts(p, good)
    before = p.read_bytes()
    bad = good.copy()
    bad[[1, 3]] = np.nan
    with pytest.raises(ValueError) as info:
        write_pts(p, bad)
    assert not isinstance(info.value, LandmarkFormatError)
    assert "1, 3" in str(info.value) and "face.pts" in str(info.value)
    assert p.read_bytes() == before
    assert no_temp_files(tmp_path)


@pytest.mark.parametrize("writer,ext", [(write_pts, "pts"), (write_csv, "csv"), (write_ljson, "ljson")])
def test_failed_write_is_atomic(tmp_path, monkeypatch, writer, ext):
    """A crash during the write (here: fsync fails) leaves the old file and no temp file."""
    p = tmp_path / f"face.{ext}"
    writer(p, np.array([[1.0, 2.0]]))
    before = p.read_bytes()

    def boom(fd):
        raise OSError("disk on fire")
    monkeypatch.setattr(core.media.atomic.os, "fsync", boom)
    with pytest.raises(OSError, match="disk on fire"):
        writer(p, np.array([[5.0, 6.0], [7.0, 8.0]]))
    assert p.read_bytes() == before
    assert no_temp_files(tmp_path)


def test_writers_reject_bad_arrays(tmp_path):
    for bad in (np.zeros((3, 3)), np.zeros(4), [[1.0, np.inf]], [["a", "b"]]):
        for writer in (write_pts, write_csv, write_ljson):
            with pytest.raises(ValueError):
                writer(tmp_path / "x.out", bad)
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- LJSON
LJSON_V2 = """{
    "version": 2,
    "labels": [
        {"label": "chin", "mask": [0, 1, 2]},
        {"label": "leye", "mask": [3, 4]}
    ],
    "landmarks": {
        "connectivity": [[0, 1], [1, 2], [3, 4]],
        "points": [
            [987.9485071892709, 1294.1142092274872],
            [96.78188790959075, 1246.8784017112353],
            [null, null],
            [303.2297533797871, 167.20280133976166],
            null
        ]
    }
}
"""

LJSON_V1 = """{
    "groups": [
        {
            "connectivity": [[0, 1], [1, 2], [2, 3]],
            "label": "chin",
            "landmarks": [
                {"point": [987.9485071892709, 1294.1142092274872]},
                {"point": [96.78188790959075, 1246.8784017112353]},
                {"point": [null, null]},
                {"point": [303.2297533797871, 167.20280133976166]}
            ]
        },
        {
            "connectivity": [[0, 1]],
            "label": "leye",
            "landmarks": [
                {"point": [null, null]},
                {"point": [10.0, 20.0]}
            ]
        }
    ],
    "version": 1
}
"""


def test_ljson_v2_hand_written(tmp_path):
    groups = read_ljson(put(tmp_path, "face.ljson", LJSON_V2))
    assert list(groups) == ["LJSON"]
    g = groups["LJSON"]
    assert isinstance(g, LandmarkGroup)
    assert g.points.shape == (5, 2)
    # on disk [y, x]; in memory x, y
    np.testing.assert_allclose(g.points[0], [1294.1142092274872, 987.9485071892709])
    np.testing.assert_allclose(g.points[3], [167.20280133976166, 303.2297533797871])
    assert np.isnan(g.points[2]).all() and np.isnan(g.points[4]).all()
    np.testing.assert_array_equal(g.connectivity, [[0, 1], [1, 2], [3, 4]])
    assert list(g.labels) == ["chin", "leye"]
    np.testing.assert_array_equal(g.labels["chin"], [0, 1, 2])
    np.testing.assert_array_equal(g.labels["leye"], [3, 4])


@pytest.mark.parametrize("text", [LJSON_V1, LJSON_V1.replace('    "version": 1\n', '    "_": 0\n')])
def test_ljson_v1_hand_written_is_flattened(tmp_path, text):
    groups = read_ljson(put(tmp_path, "face_v1.json", text))
    assert list(groups) == ["LJSON"]
    g = groups["LJSON"]
    assert g.points.shape == (6, 2)
    np.testing.assert_allclose(g.points[1], [1246.8784017112353, 96.78188790959075])
    np.testing.assert_allclose(g.points[5], [20.0, 10.0])
    assert np.isnan(g.points[[2, 4]]).all()
    # leye connectivity is relative to its own group: offset by the 4 chin points
    np.testing.assert_array_equal(g.connectivity, [[0, 1], [1, 2], [2, 3], [4, 5]])
    assert list(g.labels) == ["chin", "leye"]
    np.testing.assert_array_equal(g.labels["chin"], [0, 1, 2, 3])
    np.testing.assert_array_equal(g.labels["leye"], [4, 5])
    np.testing.assert_allclose(read_landmarks(tmp_path / "face_v1.json"), g.points, equal_nan=True)


def test_ljson_v3_groups_and_round_trip(tmp_path):
    face = LandmarkGroup(np.array([[1.5, 2.5], [np.nan, np.nan], [-3.0, 4e5]]),
                         [[0, 1], [1, 2]], {"outline": [0, 1, 2], "tip": np.array([2])})
    mouth = LandmarkGroup(np.array([[10.0, 20.0]]))
    p = tmp_path / "multi.ljson"
    write_ljson(p, {"face": face, "mouth": mouth})
    doc = json.loads(p.read_text())
    assert doc["version"] == 3 and list(doc["groups"]) == ["face", "mouth"]
    assert doc["groups"]["face"]["landmarks"]["points"][0] == [2.5, 1.5]  # [y, x] on disk
    assert doc["groups"]["face"]["landmarks"]["points"][1] == [None, None]
    back = read_ljson(p)
    assert list(back) == ["face", "mouth"]
    assert_points_equal(back["face"].points, face.points, atol=0)
    np.testing.assert_array_equal(back["face"].connectivity, [[0, 1], [1, 2]])
    assert list(back["face"].labels) == ["outline", "tip"]
    np.testing.assert_array_equal(back["face"].labels["tip"], [2])
    assert back["mouth"].connectivity.shape == (0, 2) and back["mouth"].labels == {}
    np.testing.assert_array_equal(read_landmarks(p, group="mouth"), [[10.0, 20.0]])
    with pytest.raises(LandmarkFormatError, match="no landmark group 'nose'"):
        read_landmarks(p, group="nose")


@HYP
@given(pts=arrays_with_missing())
def test_ljson_round_trip_array(tmp_path, pts):
    p = tmp_path / "rt.ljson"
    write_ljson(p, pts)
    groups = read_ljson(p)
    assert list(groups) == ["LJSON"]
    assert_points_equal(groups["LJSON"].points, pts, atol=0)
    assert groups["LJSON"].connectivity.shape == (0, 2)


def test_landmark_group_is_frozen_and_validated():
    g = LandmarkGroup([[1.0, 2.0], [3.0, 4.0]], [[0, 1]], {"all": np.array([True, True])})
    np.testing.assert_array_equal(g.labels["all"], [0, 1])
    with pytest.raises(FrozenInstanceError):
        g.points = np.zeros((2, 2))
    with pytest.raises(ValueError):
        g.points[0, 0] = 5.0
    with pytest.raises(ValueError):
        LandmarkGroup([[1.0, 2.0]], [[0, 1]])          # edge index out of range
    with pytest.raises(ValueError):
        LandmarkGroup([[1.0, 2.0]], labels={"a": [3]})  # mask out of range
    with pytest.raises(ValueError):
        LandmarkGroup([[1.0, 2.0]], [[0.5, 0]])         # non-integer edge


def v3(points, connectivity=None, labels=None):
    lms = {"points": points}
    if connectivity is not None:
        lms["connectivity"] = connectivity
    return json.dumps({"version": 3, "groups": {"g": {"landmarks": lms, "labels": labels or []}}})


LJSON_BAD = [
    ('{\n  "version": 2,\n  "landmarks": {"points": [[1, 2]]\n  "labels": []\n}\n', 4, ["invalid JSON"]),
    ('{"version": 2, "landmarks": {"points": [[1, 2],]}}', 1, ["invalid JSON"]),
    ('{"version": 4, "groups": {}}', None, ["version", "4"]),
    ('{"version": "2", "groups": {}}', None, ["version"]),
    ('{"landmarks": {"points": []}}', None, ["version"]),
    ('[[1, 2]]', None, ["object"]),
    ('{"version": 2, "landmarks": {"points": [[1, 2, 3]]}}', None, ["pair", "points[0]"]),
    ('{"version": 2, "landmarks": {"points": [5]}}', None, ["pair"]),
    ('{"version": 2, "landmarks": {"points": [["a", 1]]}}', None, ["number"]),
    ('{"version": 2, "landmarks": {"points": [[NaN, 1]]}}', None, ["NaN"]),
    ('{"version": 2, "landmarks": {"points": [[1e999, 1]]}}', None, ["number"]),
    ('{"version": 2, "landmarks": {}}', None, ["points"]),
    ('{"version": 2}', None, ["landmarks"]),
    (v3([[1, 2], [3, 4]], [[0, 2]]), None, ["index 2 out of range", "connectivity"]),
    (v3([[1, 2], [3, 4]], [[0, -1]]), None, ["out of range"]),
    (v3([[1, 2], [3, 4]], [[0, 1.0]]), None, ["integer"]),
    (v3([[1, 2], [3, 4]], [[0, 1, 1]]), None, ["pair"]),
    (v3([[1, 2]], None, [{"label": "a", "mask": [0, 1]}]), None, ["index 1 out of range", "mask"]),
    (v3([[1, 2]], None, [{"label": "a"}]), None, ["mask"]),
    (v3([[1, 2]], None, [{"label": "a", "mask": [0]}, {"label": "a", "mask": [0]}]), None, ["duplicate"]),
    ('{"version": 3, "groups": [1]}', None, ["groups"]),
    ('{"version": 1, "groups": [{"label": "c", "landmarks": [{"point": [1, 2]}],'
     ' "connectivity": [[0, 1]]}]}', None, ["out of range"]),
    ('{"version": 1, "groups": [{"label": "c", "landmarks": [[1, 2]]}]}', None, ["object"]),
    ('{"version": 1, "groups": [{"landmarks": []}]}', None, ["label"]),
    ('[' * 100000, None, ["invalid JSON"]),
    (b'{"version": 2, "landmarks": {"points": [["\xff", 1]]}}', 1, ["UTF-8"]),
    ("", None, ["empty"]),
]


@pytest.mark.parametrize("content,line,contains", LJSON_BAD)
def test_ljson_malformed(tmp_path, content, line, contains):
    p = put(tmp_path, "broken.ljson", content)
    with expect_error(p, line, contains):
        read_ljson(p)


# --------------------------------------------------------------------------- CSV
@HYP
@given(pts=arrays_with_missing(), with_names=st.booleans())
def test_csv_round_trip(tmp_path, pts, with_names):
    p = tmp_path / "rt.csv"
    names = [f"pt, {k} \"q\"" for k in range(len(pts))] if with_names else None
    write_csv(p, pts, names=names)
    assert_points_equal(read_csv(p), pts, atol=0)
    assert p.read_text().startswith("index,name,x,y\n")


def test_csv_layout_and_variants(tmp_path):
    p = tmp_path / "a.csv"
    write_csv(p, [[1.5, 2.0], [np.nan, np.nan]], names=["nose tip", ""])
    assert p.read_text() == "index,name,x,y\n0,nose tip,1.5,2.0\n1,,,\n"
    variants = {
        "header.csv": "index,name,x,y\n0,,1,2\n1,chin,3.5,4\n",
        "spaces.csv": "\ufeffIndex, Name, X, Y\r\n0, , 1 , 2\r\n\r\n1,chin,3.5,4",
        "bare.csv": "1,2\n3.5,4\n",
        "xy.csv": "x,y\n1,2\n3.5,4\n",
    }
    for name, text in variants.items():
        np.testing.assert_array_equal(read_csv(put(tmp_path, name, text)), [[1.0, 2.0], [3.5, 4.0]])
    missing = read_csv(put(tmp_path, "m.csv", "1,2\n,\n"))
    assert np.isnan(missing[1]).all() and missing[0, 0] == 1.0
    assert read_csv(put(tmp_path, "h.csv", "index,name,x,y\n")).shape == (0, 2)


CSV_BAD = [
    ("index,name,x,y\n0,a,1,2\n1,b,3\n", 3, ["expected 4 columns"]),           # ragged
    ("index,name,x,y\n0,a,1,2\n1,b,3,4,5\n", 3, ["columns"]),
    ("1,2\n3,4,5\n", 2, ["expected 2 columns"]),
    ("1,2\n3\n", 2, ["columns"]),
    ("index,name,x,y\n0,a,1,2\n1,b,three,4\n", 3, ["'three'"]),             # non-numeric
    ("1,2\n\n3,nan\n", 3, ["'nan'"]),
    ("index,name,x,y\n0,a,1,\n", 2, ["both"]),                                # half missing
    ("index,name,x,y\n0,a,1,2\n2,b,3,4\n", 3, ["index 1"]),                   # index order
    ("index,name,x,y\nzero,a,1,2\n", 2, ["index"]),
    ("a,b,c\n1,2,3\n", 1, ["header"]),
    ('index,name,x,y\n0,"unterminated,1,2\n', None, ["CSV"]),
    ("", None, ["empty"]),
    (b"\x00\x01\x02", 1, ["binary"]),
]


@pytest.mark.parametrize("content,line,contains", CSV_BAD)
def test_csv_malformed(tmp_path, content, line, contains):
    p = put(tmp_path, "marks.csv", content)
    with expect_error(p, line, contains):
        read_csv(p)


def test_write_csv_checks_names(tmp_path):
    with pytest.raises(ValueError, match="2 names for 1 points"):
        write_csv(tmp_path / "n.csv", [[1.0, 2.0]], names=["a", "b"])


# --------------------------------------------------------------------------- dispatch
def test_extensions():
    assert LANDMARK_EXTENSIONS == (".pts", ".ljson", ".json", ".csv")


@pytest.mark.parametrize("ext", [".pts", ".ljson", ".json", ".csv", ".PTS"])
def test_dispatch_round_trip(tmp_path, ext):
    pts = np.array([[0.0, 0.0], [12.25, -3.5], [640.0, 480.0]])
    p = tmp_path / f"face{ext}"
    write_landmarks(p, pts)
    assert_points_equal(read_landmarks(p), pts, atol=0)
    assert_points_equal(read_landmarks(str(p)), pts, atol=0)


def test_dispatch_formats_are_really_different(tmp_path):
    pts = np.array([[1.0, 2.0]])
    write_landmarks(tmp_path / "a.pts", pts)
    write_landmarks(tmp_path / "a.csv", pts)
    write_landmarks(tmp_path / "a.ljson", pts)
    assert "n_points: 1" in (tmp_path / "a.pts").read_text()
    assert (tmp_path / "a.csv").read_text().startswith("index,name,x,y")
    assert json.loads((tmp_path / "a.ljson").read_text())["version"] == 3


def test_dispatch_errors(tmp_path):
    unknown = put(tmp_path, "face.txt", "1 2\n")
    with expect_error(unknown, None, ["unknown", "'.txt'", ".pts"]):
        read_landmarks(unknown)
    with expect_error(tmp_path / "face.xml", None, ["unknown"]):
        write_landmarks(tmp_path / "face.xml", np.zeros((1, 2)))
    with expect_error(tmp_path / "noext", None, ["unknown"]):
        read_landmarks(tmp_path / "noext")
    assert not (tmp_path / "face.xml").exists()
    missing = tmp_path / "nowhere.pts"
    with expect_error(missing, None, ["cannot read"]):
        read_landmarks(missing)
    folder = tmp_path / "dir.csv"
    folder.mkdir()
    with expect_error(folder, None, ["cannot read"]):
        read_landmarks(folder)
    empty = put(tmp_path, "empty.ljson", '{"version": 3, "groups": {}}')
    assert read_ljson(empty) == {}
    with expect_error(empty, None, ["no landmark groups"]):
        read_landmarks(empty)
    with pytest.raises(ValueError, match="group="):
        read_landmarks(put(tmp_path, "g.csv", "1,2\n"), group="LJSON")


def test_readers_return_writable_arrays(tmp_path):
    p = tmp_path / "w.ljson"
    write_ljson(p, np.array([[1.0, 2.0]]))
    pts = read_landmarks(p)
    pts[0, 0] = 7.0  # must not raise (LandmarkGroup arrays are read-only, this is a copy)
    assert read_landmarks(p)[0, 0] == 1.0


def test_written_files_get_normal_permissions(tmp_path):
    """Not the 0600 of the temporary file: a new file gets 0666 less the umask, a replaced one
    keeps its mode (user report: exported .pts were unreadable to the group)."""
    import stat

    from core.media.atomic import FILE_MODE

    p = tmp_path / "new.pts"
    write_pts(p, np.array([[1.0, 2.0]]))
    assert stat.S_IMODE(p.stat().st_mode) == FILE_MODE and FILE_MODE & 0o044
    os.chmod(p, 0o640)
    write_pts(p, np.array([[3.0, 4.0]]))
    assert stat.S_IMODE(p.stat().st_mode) == 0o640
