import json

import cv2
import numpy as np
import pytest

from core.media import VideoReader, probe
from core.sample import build_sample, inner_gap
from core.shape import read_pts
from core.speech import festival_available, read_lab, read_textgrid
from workbench.cli import main

pytestmark = pytest.mark.skipif(not festival_available(), reason="Festival is not installed")


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    d = tmp_path_factory.mktemp("sample") / "proj"
    manifest = build_sample(d, seed=7, limit=5, n_annotated=12, workers=2)
    return d, manifest


def _sentences(manifest):
    return manifest["sources"][0]["sentences"]


def test_same_seed_same_landmarks_other_seed_differs(project, tmp_path):
    d, manifest = project
    again = build_sample(tmp_path / "again", seed=7, limit=5, n_annotated=12, workers=1)
    other = build_sample(tmp_path / "other", seed=8, limit=5, n_annotated=12, workers=1)
    for s in _sentences(manifest):
        a = np.load(d / s["truth"])["landmarks"]
        b = np.load(tmp_path / "again" / s["truth"])["landmarks"]
        np.testing.assert_array_equal(a, b)
        c = np.load(tmp_path / "other" / s["truth"])["landmarks"]
        assert a.shape != c.shape or not np.allclose(a, c)
    assert again["annotated"] == manifest["annotated"]


def test_audio_and_video_agree_and_phones_cover_the_audio(project):
    d, manifest = project
    fps = manifest["fps"]
    for s in _sentences(manifest):
        info = probe(d / s["video"])
        assert info.has_audio and info.fps == pytest.approx(25.0)
        assert info.n_frames == s["n_frames"]
        assert abs(info.n_frames / fps - info.audio_duration) <= 1 / fps
        for al in (read_textgrid(d / s["textgrid"]), read_lab(d / s["lab"])):
            phones = al.phones
            assert phones[0].start == pytest.approx(0, abs=1e-6)
            assert all(abs(a.end - b.start) < 1e-3 for a, b in zip(phones, phones[1:]))
            assert abs(phones[-1].end - info.audio_duration) <= 1 / fps
            assert phones[0].phone == "SIL" and phones[-1].phone == "SIL"
        assert (d / s["video"]).with_suffix(".txt").read_text().strip() == s["text"]


def test_landmarks_stay_inside_the_frame(project):
    d, manifest = project
    h, w = manifest["frame_size"]
    for s in _sentences(manifest):
        lm = np.load(d / s["truth"])["landmarks"]
        assert lm.shape == (s["n_frames"], 68, 2)
        assert (lm >= 0).all() and (lm[..., 0] <= w - 1).all() and (lm[..., 1] <= h - 1).all()


def _centres(d, manifest, phones):
    out = []
    for s in _sentences(manifest):
        al = read_textgrid(d / s["textgrid"])
        for seg in al.phones:
            if seg.phone in phones:
                out.append((s, min(int(round((seg.start + seg.end) / 2 * manifest["fps"])),
                                   s["n_frames"] - 1)))
    return out


def test_lips_close_at_bilabial_centres(project):
    d, manifest = project
    largest = max(max(inner_gap(f) for f in np.load(d / s["truth"])["landmarks"])
                  for s in _sentences(manifest))
    centres = _centres(d, manifest, {"P", "B", "M"})
    assert len(centres) >= 5
    gaps = [inner_gap(np.load(d / s["truth"])["landmarks"][i]) for s, i in centres]
    assert np.mean(gaps) < 0.1 * largest, (np.mean(gaps), largest)


def test_open_and_closed_phones_differ_in_the_mouth_pixels(project):
    d, manifest = project

    def mouth_pixels(s, i):
        lm = np.load(d / s["truth"])["landmarks"][i]
        with VideoReader(d / s["video"]) as r:
            img = r.frame(i).astype(float)
        x0, y0 = np.floor(lm[48:60].min(0)).astype(int)
        x1, y1 = np.ceil(lm[48:60].max(0)).astype(int)
        c = ((x0 + x1) // 2, (y0 + y1) // 2)
        return img[c[1] - 8:c[1] + 8, c[0] - 15:c[0] + 15]

    open_ = [mouth_pixels(s, i) for s, i in _centres(d, manifest, {"AA", "AE", "AY", "AW"})[:6]]
    closed = [mouth_pixels(s, i) for s, i in _centres(d, manifest, {"P", "B", "M"})[:6]]
    assert open_ and closed
    between = np.mean([np.abs(a - b).mean() for a in open_ for b in closed])
    within = np.mean([np.abs(a - b).mean() for a in closed for b in closed if a is not b])
    assert between > 25 and between > 2 * within, (between, within)


def test_annotated_frames_stand_in_for_a_person(project):
    d, manifest = project
    ann = manifest["annotated"]
    assert len(ann) == 12
    errs = []
    for a in ann:
        s = next(s for s in _sentences(manifest) if s["id"] == a["sentence"])
        assert s["split"] == "train"
        truth = np.load(d / s["truth"])["landmarks"][a["frame"]]
        pts = read_pts(d / a["points"])
        errs.append(np.linalg.norm(pts - truth, axis=1))
        png = cv2.cvtColor(cv2.imread(str(d / a["image"])), cv2.COLOR_BGR2RGB)
        with VideoReader(d / s["video"]) as r:
            np.testing.assert_array_equal(png, r.frame(a["frame"]))
    e = np.concatenate(errs)
    assert 0.5 < np.sqrt(np.mean(e ** 2)) < 1.5  # about one pixel of hand-placement noise


def test_manifest_readme_and_the_real_clip(project):
    d, manifest = project
    on_disk = json.loads((d / "project.json").read_text())
    assert on_disk["seed"] == 7 and on_disk["sources"][1]["name"] == "carphone"
    assert {s["split"] for s in _sentences(manifest)} == {"train", "test"}
    assert "truth.npz" in (d / "README.txt").read_text()
    car = probe(d / on_disk["sources"][1]["video"])
    assert (car.width, car.height, car.n_frames, car.has_audio) == (176, 144, 120, False)
    hand = on_disk["sources"][1]["annotated"]
    assert [a["frame"] for a in hand] == [0, 40, 60, 80, 119]
    for a in hand:
        pts = read_pts(d / a["points"])
        assert pts.shape == (68, 2) and (pts >= 0).all() and (pts[:, 0] < 176).all()


def test_contact_sheet(project, tmp_path):
    d, _ = project
    out = tmp_path / "sheet.png"
    assert main(["sample", str(d), "--contact-sheet", str(out), "-q"]) == 0
    img = cv2.imread(str(out))
    assert img is not None and img.shape[0] > 200 and img.std() > 20


def test_missing_festival_is_a_clear_error(tmp_path, monkeypatch, capsys):
    empty = tmp_path / "bin"
    empty.mkdir()
    monkeypatch.setenv("PATH", str(empty))
    with pytest.raises(Exception, match="apt-get install festival") as exc:
        build_sample(tmp_path / "p", limit=2)
    assert not isinstance(exc.value, (TypeError, AttributeError))
    assert main(["sample", str(tmp_path / "p2"), "--limit", "2", "-q"]) == 2
    err = capsys.readouterr().err
    assert "apt-get install festival festvox-kallpc16k festlex-cmu" in err
    assert not (tmp_path / "p").exists() and not (tmp_path / "p2").exists()
    assert not any(p.name.startswith(".building-") for p in tmp_path.iterdir())

