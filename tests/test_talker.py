import numpy as np
import pytest

from core.sample import (CONTROLS, NEUTRAL, Style, SyntheticTalker, astronaut_face, controls_at,
                         controls_to_shape, head_motion, inner_gap, phone_target)
from core.speech import Segment

FPS = 100.0


def _segs(phones, dur=0.12):
    t, out = 0.0, []
    for p in phones:
        d = 0.25 if p == "SIL" else dur
        out.append(Segment(t, t + d, p))
        t += d
    return out


def _at_centre(segs, C, k):
    s = segs[k]
    return C[int(round((s.start + s.end) / 2 * FPS))]


@pytest.fixture(scope="module")
def talker():
    image, lm, _ = astronaut_face()
    return SyntheticTalker(image, lm)


def test_controls_are_deterministic_and_bounded():
    segs = _segs(["SIL", "B", "AA", "T", "UW", "SIL"])
    t = np.arange(int(segs[-1].end * FPS)) / FPS
    a = controls_at(segs, t, Style(), np.random.default_rng(3))
    b = controls_at(segs, t, Style(), np.random.default_rng(3))
    c = controls_at(segs, t, Style(), np.random.default_rng(4))
    assert a.shape == (len(t), len(CONTROLS))
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)  # jitter follows the seed
    assert (a[:, 0] >= 0).all() and (a[:, 0] <= 1).all()


def test_context_changes_how_a_phone_is_realised():
    """Coarticulation: /t/ between rounded vowels is rounded, between spread vowels spread."""
    t_round = _segs(["SIL", "UW", "T", "UW", "SIL"])
    t_spread = _segs(["SIL", "IY", "T", "IY", "SIL"])
    style = Style(jitter=0.0)
    times = np.arange(int(t_round[-1].end * FPS)) / FPS
    r = _at_centre(t_round, controls_at(t_round, times, style), 2)
    s = _at_centre(t_spread, controls_at(t_spread, times, style), 2)
    i_round, i_spread = CONTROLS.index("round"), CONTROLS.index("spread")
    assert r[i_round] - s[i_round] > 0.3
    assert s[i_spread] - r[i_spread] > 0.3
    # ... while a bilabial closes in any context (strong closure dominance)
    for ctx in (["AA", "B", "AA"], ["UW", "B", "IY"], ["IY", "M", "AE"]):
        segs = _segs(["SIL", *ctx, "SIL"], dur=0.08)
        c = _at_centre(segs, controls_at(segs, np.arange(int(segs[-1].end * FPS)) / FPS, style), 2)
        assert c[CONTROLS.index("closure")] > 0.85, ctx


def test_bilabial_closes_the_lips_and_open_vowel_opens_them(talker):
    segs = _segs(["SIL", "AA", "B", "AA", "SIL"], dur=0.1)
    times = np.arange(int(segs[-1].end * FPS)) / FPS
    C = controls_at(segs, times, Style(jitter=0.0))
    gaps = np.array([inner_gap(talker.shape(c)) for c in C])
    g_b = inner_gap(talker.shape(_at_centre(segs, C, 2)))
    g_aa = inner_gap(talker.shape(_at_centre(segs, C, 1)))
    assert g_b < 0.1 * gaps.max()
    assert g_aa > 0.6 * gaps.max() and g_aa > 10


def test_shapes_render_inside_the_frame_and_mouth_pixels_follow_the_shape(talker):
    rng = np.random.default_rng(0)
    head = head_motion(50, 25, rng)
    assert np.abs(head[:, 0]).max() < 0.03 and np.abs(head[:, 1:3]).max() < 3
    closed = phone_target("M")[0]
    open_ = phone_target("AA")[0]
    img_c, lm_c = talker.render(closed, head[10], np.random.default_rng(1))
    img_o, lm_o = talker.render(open_, head[10], np.random.default_rng(1))
    for lm in (lm_c, lm_o):
        assert (lm >= 0).all() and (lm[:, 0] < 256).all() and (lm[:, 1] < 256).all()
    # inside the open inner lip: dark cavity and teeth, very unlike the closed lips there
    import cv2
    mask = np.zeros((256, 256), np.uint8)
    cv2.fillPoly(mask, [np.round(lm_o[60:68]).astype(np.int32)], 1)
    m = mask.astype(bool)
    diff = np.abs(img_o.astype(float) - img_c.astype(float))[m].mean()
    assert m.sum() > 300 and diff > 40
    # far from the mouth (forehead) the two frames agree up to noise
    assert np.abs(img_o[20:50, 100:156].astype(float) - img_c[20:50, 100:156]).mean() < 3
    # same controls and noise seed: the same pixels
    again, _ = talker.render(closed, head[10], np.random.default_rng(1))
    np.testing.assert_array_equal(again, img_c)


def test_neutral_shape_is_close_to_the_photo(talker):
    s = controls_to_shape(talker.rest, NEUTRAL)
    moved = np.linalg.norm(s - talker.rest, axis=1)
    assert moved[:48].max() < 3.0      # jaw, brows, eyes, nose barely move at rest
    with pytest.raises(ValueError):
        talker.render(np.zeros(4))
