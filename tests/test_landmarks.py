import json

import numpy as np
import pytest

from core.shape import (SchemeError, get_scheme, ibug68, load_scheme, mouth38,
                        scheme_for_point_count)


def test_ibug68_structure():
    s = ibug68()
    assert s.n_points == 68
    covered = sorted(i for idx in s.groups.values() for i in idx)
    assert covered == list(range(68))  # every point in exactly one group
    perm = s.mirror_permutation()
    assert (perm[perm] == np.arange(68)).all()
    assert perm[0] == 16 and perm[48] == 54 and perm[8] == 8 and perm[36] == 45
    # closed contours: eyes and lips; open: jaw
    closed = {c.name: c.closed for c in s.contours}
    assert closed["outer_lip"] and closed["inner_lip"] and not closed["jaw"]
    assert len(s.edges()) == 16 + 4 + 4 + 3 + 4 + 6 + 6 + 12 + 8


def test_mirror_of_a_symmetric_shape_is_itself():
    s = ibug68()
    rng = np.random.default_rng(0)
    pts = rng.uniform(10, 90, size=(68, 2))
    perm = s.mirror_permutation()
    for a in range(68):  # make it symmetric about x = 49.5 (width 100)
        b = perm[a]
        if a < b:
            pts[b] = [99 - pts[a, 0], pts[a, 1]]
        elif a == b:
            pts[a, 0] = 49.5
    np.testing.assert_allclose(s.mirror(pts, 100), pts)


def test_mouth_scheme_is_the_visible_articulators_subset():
    m = mouth38()
    assert m.n_points == 38
    assert set(m.groups) == {"jaw", "nose_base", "outer_lip", "inner_lip"}
    assert [len(m.groups[g]) for g in ("jaw", "nose_base", "outer_lip", "inner_lip")] == [13, 5, 12, 8]
    pts68 = np.arange(136, dtype=float).reshape(68, 2)
    sub = m.from_source(pts68)
    np.testing.assert_array_equal(sub[0], pts68[2])
    np.testing.assert_array_equal(sub[-1], pts68[67])
    assert m.point_names[13 + 5] == "mouth_corner_right"
    assert scheme_for_point_count(38).name == "mouth38"
    assert get_scheme("mouth").name == "mouth38"


def test_scheme_json_round_trip(tmp_path):
    for s in (ibug68(), mouth38()):
        path = tmp_path / f"{s.name}.json"
        s.save(path)
        assert load_scheme(path) == s


def test_malformed_scheme_files_name_the_file(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(SchemeError, match="bad.json"):
        load_scheme(bad)
    d = ibug68().to_dict()
    d["contours"][0]["indices"].append(99)
    bad.write_text(json.dumps(d))
    with pytest.raises(SchemeError, match="bad.json.*99"):
        load_scheme(bad)
    with pytest.raises(SchemeError, match="unknown scheme"):
        get_scheme("nope")
