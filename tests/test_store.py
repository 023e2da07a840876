"""The project store: round trips, kinds, arrays, schema and migrations, corruption, a killed
writer, and the import of a freshly built sample."""
import json
import os
import signal
import sqlite3
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

import core.store.project as store
from core.speech import Alignment, Segment, Word
from core.store import FIXED, OCCLUDED, Project, StoreError, arrays_hash

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def proj(tmp_path):
    p = Project.create(tmp_path / "proj")
    yield p
    p.close()


def _clip(p: Project, name: str = "clip", n: int = 1000):
    return p.add_media_record(name, kind="video", path=p.directory / f"{name}.mp4", n_frames=n,
                              fps=25.0, width=256, height=256)


def _pts(seed: int = 0, n: int = 68) -> np.ndarray:
    return np.random.default_rng(seed).uniform(0, 255, (n, 2))


# ------------------------------------------------------------------------ lifecycle
def test_create_open_round_trip(tmp_path):
    d = tmp_path / "proj"
    with Project.create(d) as p:
        m = _clip(p, n=34)
        p.set_media_attributes(m, split="train")
        p.set_landmarks(m.id, 3, _pts())
    assert (d / "project.sqlite").is_file() and (d / "arrays").is_dir()
    with Project.open(d) as p:
        (m2,) = p.media()
        assert (m2.name, m2.kind, m2.n_frames, m2.fps, m2.width) == ("clip", "video", 34, 25.0, 256)
        assert m2.path == "clip.mp4" and p.media_path(m2) == d.resolve() / "clip.mp4"
        assert m2.attributes == {"split": "train"} and p.get_media("clip") == m2
        np.testing.assert_array_equal(p.get_landmarks(m2.id, 3).points, _pts())
        assert p.schema_version == store.SCHEMA_VERSION


def test_create_refuses_non_empty_and_existing(tmp_path):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x.txt").write_text("x")
    with pytest.raises(StoreError, match="not empty") as e:
        Project.create(tmp_path / "full")
    assert str(tmp_path / "full") in str(e.value)
    Project.create(tmp_path / "p").close()
    with pytest.raises(StoreError, match="already a project"):
        Project.create(tmp_path / "p")


def test_open_missing_or_not_a_project(tmp_path):
    with pytest.raises(StoreError, match="no such project folder") as e:
        Project.open(tmp_path / "nowhere")
    assert str(tmp_path / "nowhere") in str(e.value)
    (tmp_path / "empty").mkdir()
    with pytest.raises(StoreError, match="not a workbench project"):
        Project.open(tmp_path / "empty")
    other = tmp_path / "other"
    other.mkdir()
    sqlite3.connect(other / "project.sqlite").execute("CREATE TABLE t (x)").connection.close()
    with pytest.raises(StoreError, match="not a workbench project") as e:
        Project.open(other)
    assert str(other / "project.sqlite") in str(e.value)


def test_corrupt_database_is_refused_naming_the_file(tmp_path):
    d = tmp_path / "proj"
    Project.create(d).close()
    for f in d.glob("project.sqlite*"):
        f.unlink()
    (d / "project.sqlite").write_bytes(np.random.default_rng(0).bytes(8192))
    with pytest.raises(StoreError) as e:
        Project.open(d)
    assert str(d / "project.sqlite") in str(e.value) and "corrupt" in str(e.value)


def test_wal_full_sync_and_foreign_keys(proj):
    raw = sqlite3.connect(proj.db_path)
    assert raw.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    raw.close()
    assert proj._conn.execute("PRAGMA synchronous").fetchone()[0] == 2  # FULL
    assert proj._conn.execute("PRAGMA foreign_keys").fetchone()[0] == 1
    m = _clip(proj)
    proj.set_landmarks(m.id, 0, _pts())
    proj.remove_media(m)  # cascades
    assert proj._conn.execute("SELECT count(*) FROM landmarks").fetchone()[0] == 0


# ------------------------------------------------------------------------ landmarks
def test_landmarks_round_trip_with_nan_and_flags(proj):
    m = _clip(proj)
    pts = _pts(1)
    pts[[3, 40]] = np.nan
    pts[7, 1] = np.nan  # half a point missing: the whole point is unplaced
    flags = np.zeros(68, np.uint8)
    flags[5], flags[6], flags[3] = OCCLUDED, OCCLUDED | FIXED, FIXED
    proj.set_landmarks(m.id, 12, pts, flags=flags, source="hand")
    got = proj.get_landmarks(m.id, 12)
    assert np.isnan(got.points[[3, 7, 40]]).all() and got.points.dtype == np.float64
    ok = ~np.isnan(pts).any(axis=1)
    np.testing.assert_array_equal(got.points[ok], pts[ok])
    np.testing.assert_array_equal(got.flags, flags)
    assert (got.provenance, got.kind, got.scheme, got.source, got.frame) == (
        "manual", "user", "ibug68", "hand", 12)
    proj.set_landmarks(m.id, 12, _pts(2), provenance="corrected")  # replaces
    again = proj.get_landmarks(m.id, 12)
    np.testing.assert_array_equal(again.points, _pts(2))
    assert again.provenance == "corrected" and not again.flags.any() and again.updated >= got.updated
    assert proj.delete_landmarks(m.id, 12) is True
    assert proj.get_landmarks(m.id, 12) is None and proj.delete_landmarks(m.id, 12) is False


def test_predictions_never_overwrite_user_landmarks(proj):
    m = _clip(proj)
    user = _pts(1)
    proj.set_landmarks(m.id, 5, user)
    proj.set_landmarks(m.id, 5, _pts(2), provenance="predicted")
    proj.set_many_landmarks([(m.id, f, _pts(3)) for f in range(10)], provenance="predicted")
    proj.set_landmarks(m.id, 5, _pts(4), provenance="ground_truth")
    np.testing.assert_array_equal(proj.get_landmarks(m.id, 5).points, user)
    assert proj.get_landmarks(m.id, 5).provenance == "manual"
    np.testing.assert_array_equal(proj.get_landmarks(m.id, 5, "predicted").points, _pts(3))
    np.testing.assert_array_equal(proj.get_landmarks(m.id, 5, "truth").points, _pts(4))
    assert proj.best_landmarks(m.id, 5).kind == "user"
    assert proj.best_landmarks(m.id, 6).kind == "predicted"
    assert proj.best_landmarks(m.id, 20) is None
    assert list(proj.annotated_frames(m.id)) == [5]
    assert len(proj.annotated_frames(m.id, "predicted")) == 10
    proj.delete_landmarks(m.id, 5)
    np.testing.assert_array_equal(proj.best_landmarks(m.id, 5).points, _pts(3))


def test_annotated_frames_sorted_and_iterated(proj):
    a, b = _clip(proj, "a"), _clip(proj, "b")
    frames = np.random.default_rng(0).permutation(500)[:60]
    for f in frames:
        proj.set_landmarks(a.id, int(f), _pts(int(f)))
    proj.set_landmarks(b.id, 3, _pts())
    got = proj.annotated_frames(a.id)
    assert got.dtype == np.int64 and list(got) == sorted(frames.tolist())
    assert proj.annotated_frames("b").tolist() == [3]
    assert proj.annotated_frames(a.id, "predicted").shape == (0,)
    sets = list(proj.iter_landmarks(a.id))
    assert [s.frame for s in sets] == sorted(frames.tolist())
    np.testing.assert_array_equal(sets[0].points, _pts(int(sets[0].frame)))
    assert [(s.media_id, s.frame) for s in proj.iter_landmarks()][-1] == (b.id, 3)
    fr, pts = proj.landmarks_array(a.id)
    assert pts.shape == (60, 68, 2) and list(fr) == list(got)


def test_bad_landmarks_refused_naming_media_and_frame(proj):
    m = _clip(proj, "talk", n=10)
    with pytest.raises(StoreError, match=r"media 'talk' frame 4: 38 points, but scheme 'ibug68'"):
        proj.set_landmarks(m.id, 4, _pts(n=38))
    proj.set_landmarks(m.id, 4, _pts(n=38), scheme="mouth38")
    for kwargs, msg in [({"provenance": "guess"}, "provenance"),
                        ({"flags": np.full(68, 4, np.uint8)}, "bits"),
                        ({"flags": np.zeros(3, np.uint8)}, "flags must be"),
                        ({"scheme": "nope"}, "unknown landmark scheme")]:
        with pytest.raises(StoreError, match=msg):
            proj.set_landmarks(m.id, 2, _pts(), **kwargs)
    with pytest.raises(StoreError, match="frame 10: frame out of range"):
        proj.set_landmarks(m.id, 10, _pts())
    with pytest.raises(StoreError, match="infinite"):
        proj.set_landmarks(m.id, 1, np.full((68, 2), np.inf))
    with pytest.raises(StoreError, match="no media 99"):
        proj.set_landmarks(99, 1, _pts())
    assert proj.annotated_frames(m.id).tolist() == [4]


def test_bulk_write_chunks(proj):
    m = _clip(proj, n=3000)
    rows = [(m.id, f, _pts(f)) for f in range(7)] + [(m.id, 7, _pts(n=5))]
    with pytest.raises(StoreError, match="frame 7"):
        proj.set_many_landmarks(rows, provenance="predicted", chunk=3)
    assert proj.annotated_frames(m.id, "predicted").tolist() == list(range(6))  # 2 chunks
    n = proj.set_many_landmarks(((m.id, f, _pts(f), np.full(68, FIXED)) for f in range(2500)),
                                provenance="predicted")
    assert n == 2500 and len(proj.annotated_frames(m.id, "predicted")) == 2500
    assert proj.get_landmarks(m.id, 999, "predicted").flags.tolist() == [FIXED] * 68


def test_worker_thread_uses_its_own_connection(proj):
    m = _clip(proj)
    errors = []

    def work():
        try:
            with proj.reopen() as mine:
                mine.set_many_landmarks([(m.id, f, _pts(f)) for f in range(50)])
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(exc)
    t = threading.Thread(target=work)
    t.start()
    t.join()
    assert not errors and len(proj.annotated_frames(m.id, "predicted")) == 50


# ------------------------------------------------------------------ arrays, models, rest
def test_arrays_dedup_by_content_hash(proj):
    a = {"x": np.arange(12.0).reshape(3, 4), "names": np.array(["a", "bc"]), "k": np.int64(3)}
    h1 = proj.put_arrays(**a)
    h2 = proj.put_arrays(k=np.int64(3), names=np.array(["a", "bc"]), x=np.arange(12.0).reshape(3, 4))
    assert h1 == h2 == arrays_hash(a) and len(list(proj.arrays_dir.glob("*.npz"))) == 1
    assert proj.put_arrays(x=np.arange(12.0).reshape(4, 3)) != h1  # shape is content
    assert proj.put_arrays(x=np.arange(12, dtype=np.float32).reshape(3, 4)) != h1
    got = proj.get_arrays(h1)
    assert got.keys() == a.keys() and all(np.array_equal(got[k], a[k]) for k in a)
    with pytest.raises(StoreError, match="Python objects"):
        proj.put_arrays(bad=np.array([{}], dtype=object))
    with pytest.raises(StoreError, match="not an array hash"):
        proj.get_arrays("../../etc/passwd")
    path = proj.arrays_dir / f"{h1}.npz"
    other = proj.arrays_dir / f"{proj.put_arrays(y=np.zeros(3))}.npz"
    path.write_bytes(other.read_bytes())
    with pytest.raises(StoreError, match="does not match its hash"):
        proj.get_arrays(h1)


def test_models_tracks_codebooks(proj, tmp_path):
    from core.model import FaceModel, save_model
    from core.sample import astronaut_face, perturbed_set
    im, sh, sc = astronaut_face()
    ims, shs = perturbed_set(im, sh, n=12, seed=0)
    model = FaceModel.train(ims, shs, scheme=sc, resolution=40.0)
    row = proj.add_model(model, "tiny")
    save_model(model, tmp_path / "m.npz")
    row2 = proj.add_model(tmp_path / "m.npz", "tiny-again", metadata={"note": 1})
    assert row.file_hash == row2.file_hash and row2.metadata == {"note": 1}
    assert [r.name for r in proj.models()] == ["tiny", "tiny-again"]
    back = proj.load_model(row)
    np.testing.assert_array_equal(back.shape.mean_shape, model.shape.mean_shape)
    with pytest.raises(StoreError, match="already exists"):
        proj.add_model(model, "tiny")
    with pytest.raises(StoreError, match="cannot add model"):
        (tmp_path / "junk.npz").write_bytes(b"junk")
        proj.add_model(tmp_path / "junk.npz", "junk")
    m = _clip(proj)
    t = proj.add_track(m, {"params": np.zeros((5, 3))}, model=row, settings={"iters": 5})
    assert proj.tracks(m.id) == [t] and proj.get_arrays(t.arrays_hash)["params"].shape == (5, 3)
    cb = proj.add_codebook("cb", {"centres": np.ones((4, 2))}, settings={"k": 4})
    assert proj.codebooks() == [cb]


def test_alignment_round_trip(proj):
    m = _clip(proj)
    al = Alignment((Segment(0.0, 0.1, "SIL", "sil"), Segment(0.1, 0.25, "AH", "ax")),
                   (Word(0.1, 0.25, "a"),))
    assert proj.get_alignment(m.id) is None
    proj.set_alignment(m.id, al, "hand")
    assert proj.get_alignment(m.id) == al and proj.alignment_source(m.id) == "hand"
    proj.set_alignment(m.id, Alignment(al.phones[:1]), "again")
    assert proj.get_alignment(m.id).words == () and proj.alignment_source(m.id) == "again"


def test_media_files_paths_and_frames(proj, tmp_path):
    import cv2

    from core.sample import carphone_path
    folder = proj.directory / "frames"
    folder.mkdir()
    imgs = [np.random.default_rng(i).integers(0, 255, (20, 30, 3), dtype=np.uint8) for i in range(3)]
    for i, im in enumerate(imgs):
        cv2.imwrite(str(folder / f"f{i:02d}.png"), im[..., ::-1])
    m = proj.add_image_folder(folder)
    assert (m.name, m.kind, m.n_frames, m.width, m.height, m.path) == ("frames", "images", 3, 30, 20, "frames")
    np.testing.assert_array_equal(proj.read_frame(m, 2), imgs[2])
    with pytest.raises(StoreError, match="has no frame 3"):
        proj.read_frame(m, 3)
    v = proj.add_video(carphone_path(), "outside")
    assert Path(v.path).is_absolute() and v.n_frames > 0 and v.fps > 0
    assert proj.read_frame("outside", 1).shape == (v.height, v.width, 3)
    (tmp_path / "bad.mp4").write_bytes(b"not a video")
    with pytest.raises(StoreError, match="cannot add video") as e:
        proj.add_video(tmp_path / "bad.mp4")
    assert str(tmp_path / "bad.mp4") in str(e.value)
    with pytest.raises(StoreError, match="already exists"):
        proj.add_video(carphone_path(), "outside")


# ------------------------------------------------------------------ schema, migrations
def _raw(path):
    return sqlite3.connect(path, isolation_level=None)


def test_v0_database_is_migrated(tmp_path):
    d = tmp_path / "old"
    d.mkdir()
    c = _raw(d / "project.sqlite")
    c.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
    c.executemany("INSERT INTO meta VALUES (?, ?)", [("format", store.FORMAT), ("schema_version", "0")])
    c.close()
    with Project.open(d) as p:
        assert p.schema_version == store.SCHEMA_VERSION and p.media() == []
        tables = {r[0] for r in p._conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        assert {"media", "image_files", "landmarks", "models", "tracks", "alignments",
                "codebooks"} <= tables
        p.set_landmarks(_clip(p).id, 0, _pts())


def test_registered_migration_applies_and_rolls_back(tmp_path, monkeypatch):
    d = tmp_path / "proj"
    with Project.create(d) as p:
        p.set_landmarks(_clip(p).id, 7, _pts())
    v = store.SCHEMA_VERSION

    def broken(conn):
        conn.execute("ALTER TABLE media ADD COLUMN colour TEXT")
        raise ValueError("halfway")
    monkeypatch.setattr(store, "MIGRATIONS", store.MIGRATIONS + [broken])
    monkeypatch.setattr(store, "SCHEMA_VERSION", v + 1)
    with pytest.raises(StoreError, match=f"migration from schema version {v} to {v + 1} "
                                         "failed.*halfway"):
        Project.open(d)
    c = _raw(d / "project.sqlite")
    assert c.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone()[0] == str(v)
    assert "colour" not in [r[1] for r in c.execute("PRAGMA table_info(media)")]
    c.close()

    def add_colour(conn):
        conn.execute("ALTER TABLE media ADD COLUMN colour TEXT NOT NULL DEFAULT 'grey'")
    monkeypatch.setattr(store, "MIGRATIONS", store.MIGRATIONS[:v] + [add_colour])
    with Project.open(d) as p:
        assert p.schema_version == v + 1
        assert p._conn.execute("SELECT colour FROM media").fetchone()[0] == "grey"
        np.testing.assert_array_equal(p.get_landmarks(1, 7).points, _pts())


def test_version_1_project_gains_detected_and_accepted_landmarks(tmp_path, monkeypatch):
    """A project written before proposals existed (schema 1) opens, its landmarks kept, and
    then holds automatic proposals (kind ``detected``) and accepted ones (user ``accepted``)."""
    d = tmp_path / "proj"
    with monkeypatch.context() as m:
        m.setattr(store, "MIGRATIONS", store.MIGRATIONS[:1])
        m.setattr(store, "SCHEMA_VERSION", 1)
        with Project.create(d) as p:
            p.set_landmarks(_clip(p).id, 7, _pts(), provenance="corrected")
            with pytest.raises(StoreError):
                p.set_landmarks(1, 8, _pts(), provenance="detected")
    with Project.open(d) as p:
        assert p.schema_version == store.SCHEMA_VERSION
        old = p.get_landmarks(1, 7)
        assert old.provenance == "corrected" and np.array_equal(old.points, _pts())
        p.set_landmarks(1, 8, _pts() + 1, provenance="detected", source="dlib")
        p.set_landmarks(1, 8, _pts() + 2, provenance="accepted")
        assert p.get_landmarks(1, 8, "detected").provenance == "detected"
        assert p.get_landmarks(1, 8).provenance == "accepted"
        assert list(p.annotated_frames(1)) == [7, 8]          # proposals are not annotations
        assert list(p.annotated_frames(1, "detected")) == [8]


def test_newer_schema_is_refused(tmp_path):
    d = tmp_path / "proj"
    Project.create(d).close()
    c = _raw(d / "project.sqlite")
    c.execute("UPDATE meta SET value = '7' WHERE key = 'schema_version'")
    c.close()
    with pytest.raises(StoreError, match="schema version 7 is newer than this program reads") as e:
        Project.open(d)
    assert str(d / "project.sqlite") in str(e.value)


# ------------------------------------------------------------------------ crash safety
_WRITER = """
import sys, time
import numpy as np
from core.store import Project
p = Project.open(sys.argv[1])
mid = p.get_media("clip").id
base = np.arange(136, dtype=float).reshape(68, 2)
for i in range(500):
    p.set_landmarks(mid, i, base + i * 0.5, source="crash test")
    print(i, flush=True)
    time.sleep(0.002)  # keep the writer alive until it is killed, even on a fast disk
"""


def test_killed_writer_loses_nothing_that_returned(tmp_path):
    d = tmp_path / "proj"
    with Project.create(d) as p:
        _clip(p)
    env = dict(os.environ, PYTHONPATH=str(REPO))
    child = subprocess.Popen([sys.executable, "-c", _WRITER, str(d)], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, cwd=REPO, env=env)
    printed = []
    for line in child.stdout:
        printed.append(int(line))
        if len(printed) == 200:
            os.kill(child.pid, signal.SIGKILL)
            break
    rest, err = child.communicate(timeout=30)
    printed += [int(x) for x in rest.split()]
    assert child.returncode == -signal.SIGKILL, err
    assert printed == list(range(len(printed))) and len(printed) < 500
    base = np.arange(136, dtype=float).reshape(68, 2)
    with Project.open(d) as p:
        frames = p.annotated_frames("clip").tolist()
        assert frames[:len(printed)] == printed and len(frames) <= len(printed) + 1
        for i in frames:
            np.testing.assert_array_equal(p.get_landmarks("clip", i).points, base + i * 0.5)


# ------------------------------------------------------------------------ the sample
@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    from core.sample import build_sample
    from core.speech import festival_available
    if not festival_available():
        pytest.skip("Festival is not installed")
    d = tmp_path_factory.mktemp("sample") / "s"
    return d, build_sample(d, seed=0, limit=3, n_annotated=8, workers=1)


def test_import_sample_in_place(sample):
    from core.shape import read_pts
    from core.speech import read_textgrid
    d, manifest = sample
    sentences = manifest["sources"][0]["sentences"]
    with Project.create_from_sample(d) as p:
        media = {m.name: m for m in p.media()}
        assert sorted(media) == sorted([s["id"] for s in sentences] + ["carphone"])
        assert media["carphone"].path == "carphone/carphone_pristine.mp4"
        for s in sentences:
            m = media[s["id"]]
            assert m.path == s["video"] and m.n_frames == s["n_frames"]
            assert m.attributes["split"] == s["split"] and m.attributes["text"] == s["text"]
            assert p.get_alignment(m.id).phones == read_textgrid(d / s["textgrid"]).phones
            frames, truth = p.landmarks_array(m.id, "truth")
            expected = np.load(d / s["truth"])["landmarks"]
            assert frames.tolist() == list(range(len(expected)))
            np.testing.assert_array_equal(truth, expected.astype(np.float64))
        n_user = sum(len(p.annotated_frames(m.id)) for m in media.values() if m.name != "carphone")
        assert n_user == len(manifest["annotated"]) == 8
        hand = manifest["sources"][1]["annotated"]  # the carphone frames placed by hand
        assert p.annotated_frames("carphone").tolist() == [a["frame"] for a in hand]
        for a in manifest["annotated"]:
            got = p.get_landmarks(a["sentence"], a["frame"])
            assert got.provenance == "manual" and got.source == a["points"]
            np.testing.assert_array_equal(got.points, read_pts(d / a["points"]))
        assert {m.attributes.get("split") for m in media.values()} == {"train", "test", None}
        assert p.read_frame(sentences[0]["id"], 0).shape == (256, 256, 3)
        assert json.loads(p.get_meta("sample"))["folder"] == "."
    with Project.create_from_sample(d) as p:  # a second call opens it, no duplicate import
        assert len(p.media()) == len(sentences) + 1


def test_import_sample_elsewhere_is_all_or_nothing(sample, tmp_path):
    d, manifest = sample
    with Project.create(tmp_path / "elsewhere") as p:
        summary = p.import_sample(d)
        n_hand = len(manifest["sources"][1]["annotated"])
        assert summary.media == 4 and summary.user_landmarks == 8 + n_hand and summary.alignments == 3
        assert summary.truth_frames == sum(s["n_frames"] for s in manifest["sources"][0]["sentences"])
        assert all(Path(m.path).is_absolute() for m in p.media())
        with pytest.raises(StoreError, match="already exists"):
            p.import_sample(d)
        assert len(p.media()) == 4
    with Project.create(tmp_path / "other") as p:
        p.add_media_record("carphone", kind="video", path=tmp_path / "x.mp4", n_frames=1)
        with pytest.raises(StoreError, match="'carphone' already exists"):
            p.import_sample(d)
        assert [m.name for m in p.media()] == ["carphone"] and p.get_meta("sample") is None


def test_points_far_outside_the_frame_are_refused(tmp_path):
    """A .pts with every point at (1e7, -5e6) was accepted; a point a little off the frame
    (a jaw point past the edge) is still fine."""
    with Project.create(tmp_path / "p") as p:
        m = _clip(p)
        bad = np.tile([[1e7, -5e6]], (68, 1))
        with pytest.raises(StoreError, match=r"68 points lie far outside the \d+x\d+ frame"):
            p.set_landmarks(m.id, 0, bad)
        near = _pts()
        near[0] = (-5.0, m.height + 3.0)
        p.set_landmarks(m.id, 0, near)
        assert p.get_landmarks(m.id, 0) is not None


def test_version_2_project_gains_faces_and_viewing_tests(tmp_path, monkeypatch):
    """A project of schema 2 opens with its landmarks and then stores faces and viewing tests;
    a viewer cannot rate a stimulus twice, and a rated test cannot be redefined."""
    from core.store.viewing_tests import StimulusRow
    d = tmp_path / "proj"
    with monkeypatch.context() as m:
        m.setattr(store, "MIGRATIONS", store.MIGRATIONS[:2])
        m.setattr(store, "SCHEMA_VERSION", 2)
        with Project.create(d) as p:
            p.set_landmarks(_clip(p).id, 7, _pts(), provenance="corrected")
    with Project.open(d) as p:
        assert p.schema_version == 3 and p.get_landmarks(1, 7) is not None
        f = p.add_face("anna", {"mean_shape": np.ones((68, 2))}, source="anna.png")
        assert p.get_face("anna") == f and p.face_arrays("anna")["mean_shape"].shape == (68, 2)
        with pytest.raises(StoreError, match="already exists"):
            p.add_face("anna", {"mean_shape": np.zeros((68, 2))})
        stims = [StimulusRow("s1", "N=1", "bbaf2n", "stimuli/t/s1.mp4"),
                 StimulusRow("s2", "random", "bbaf2n", "stimuli/t/s2.mp4")]
        t = p.add_viewing_test("t", "naturalness", {"seed": 1}, stims)
        assert t.version == 1
        assert p.add_viewing_test("t", "naturalness", {"seed": 2}, stims,
                                  replace=True).version == 2
        p.start_session("t", "v1", 5, [["s2"], ["s1"]])
        assert p.start_session("t", "v1", 99, [["s1"], ["s2"]]).seed == 5  # resumed, not redrawn
        p.add_rating("t", "v1", "s2", 31.5, replays=1)
        with pytest.raises(StoreError, match="already rated"):
            p.add_rating("t", "v1", "s2", 20)
        with pytest.raises(StoreError, match="no stimulus"):
            p.add_rating("t", "v1", "s9", 20)
        with pytest.raises(StoreError, match="outside 1-50"):
            p.add_rating("t", "v1", "s1", 51)
        with pytest.raises(StoreError, match="cannot be redefined"):
            p.add_viewing_test("t", "naturalness", {}, stims, replace=True)
    with Project.open(d) as p:  # committed: a new connection sees it
        assert [(r.viewer, r.stimulus, r.rating, r.replays) for r in p.ratings("t")] == [
            ("v1", "s2", 31.5, 1)]
