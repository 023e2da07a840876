
import json

import numpy as np
import pytest

from core.media import Cancelled
from core.model import FORMAT_VERSION, FaceModel, ModelError, ModelFormatError, ShapeModel
from core.sample import astronaut_face, perturbed_set
from core.shape import Similarity, mouth38


@pytest.fixture(scope="module")
def face():
    image, shape, scheme = astronaut_face()
    images, shapes = perturbed_set(image, shape, n=40, seed=3)
    model = FaceModel.train(images, shapes, scheme=scheme)
    return image, shape, scheme, model


def test_shape_model_recovers_known_modes_and_poses():
    rng = np.random.default_rng(0)
    base = rng.normal(size=(30, 2))
    base -= base.mean(0)
    # two deformation modes orthogonal to the similarity directions of the base shape
    sim = np.stack([base.ravel(), (base[:, ::-1] * [-1, 1]).ravel(),
                    np.tile([1.0, 0.0], 30), np.tile([0.0, 1.0], 30)], axis=1)
    q, _ = np.linalg.qr(np.c_[sim, rng.normal(size=(60, 2))])
    m1, m2 = q[:, 4].reshape(30, 2), q[:, 5].reshape(30, 2)
    shapes = []
    for _ in range(25):
        s = base + rng.normal() * 0.05 * m1 + rng.normal() * 0.02 * m2
        pose = Similarity(rng.uniform(50, 80), rng.uniform(-0.3, 0.3), *rng.uniform(100, 200, 2))
        shapes.append(pose.apply(s))
    model, fitted = ShapeModel.train(np.stack(shapes), variance=0.999)
    assert model.n_modes == 2
    for s, pose in zip(shapes, fitted):
        pose2, p = model.project(s)
        np.testing.assert_allclose(pose2.apply(model.instance(p)), s, atol=1e-6)
        np.testing.assert_allclose(pose.apply(model.instance(p)), s, atol=1e-6)
    # the modes are the generating deformations (up to sign), in the model frame
    for m, mode in zip((m1, m2), model.modes):
        assert abs(np.sum(m * mode)) > 0.99


def test_project_then_instance_reconstructs_the_annotated_photo(face):
    image, shape, _, model = face
    pose, p, q = model.project(image, shape)
    # landmarks: within 1 px RMS (the photo's own shape is inside the training range)
    rms = np.sqrt(np.mean(np.sum((model.landmarks(pose, p) - shape) ** 2, axis=1)))
    assert rms < 1.0, rms
    # pixels: render onto the photo; inside the face the error stays small (8 grey levels)
    out = model.render(pose, p, q, background=image)
    warp = model.appearance.warp
    face_mask = warp.from_base(np.ones(warp.n_pixels, np.float32), model.landmarks(pose, p),
                               image.shape[:2])[1]
    err = np.abs(out.astype(float) - image.astype(float))[face_mask].mean()
    assert err < 8.0, err
    # and the mean appearance alone is clearly worse, so q carries the face
    mean_out = model.render(pose, p, None, background=image)
    assert np.abs(mean_out.astype(float) - image)[face_mask].mean() > err
    assert (out[~face_mask] == image[~face_mask]).all()


def test_instance_and_modes_move_the_mouth(face):
    _, _, scheme, model = face
    lm0, app0 = model.instance()
    assert app0.shape[:2] == model.appearance.warp.mask.shape
    p = np.zeros(model.shape.n_modes)
    p[0] = 2 * model.shape.pca.sd[0]
    lm1, _ = model.instance(p)
    moved = np.linalg.norm(lm1 - lm0, axis=1)
    lips = list(scheme.groups["outer_lip"]) + list(scheme.groups["inner_lip"])
    brows = list(scheme.groups["brow_right"])
    assert moved[lips].mean() > 3 * moved[brows].mean()


def test_mismatched_point_counts_are_refused(face):
    image, shape, scheme, model = face
    with pytest.raises(ModelError, match="67 points"):
        FaceModel.train([image, image], [shape, shape[:-1]], scheme=scheme)
    with pytest.raises(ModelError, match="expected 38"):
        FaceModel.train([image], [shape], scheme=mouth38())
    with pytest.raises(ModelError, match="has 38 points"):
        model.project(image, shape[:38])
    bad = shape.copy()
    bad[5] = np.nan
    with pytest.raises(ModelError, match="missing"):
        FaceModel.train([image, image], [shape, bad])


def test_save_load_round_trip(face, tmp_path):
    image, shape, _, model = face
    path = tmp_path / "m.npz"
    model.save(path)
    back = FaceModel.load(path)
    assert back.summary() == model.summary()
    assert back.scheme == model.scheme
    np.testing.assert_array_equal(back.appearance.pca.components, model.appearance.pca.components)
    pose, p, q = model.project(image, shape)
    np.testing.assert_array_equal(back.render(pose, p, q, background=image),
                                  model.render(pose, p, q, background=image))
    assert back.metadata["n_frames"] == 40


def test_bad_model_files_are_refused_clearly(face, tmp_path):
    _, _, _, model = face
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(ModelFormatError, match="junk.npz"):
        FaceModel.load(junk)
    with pytest.raises(ModelFormatError, match="no such"):
        FaceModel.load(tmp_path / "missing.npz")
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, format=np.array([{"a": 1}], dtype=object))
    with pytest.raises(ModelFormatError, match="pickle"):
        FaceModel.load(pickled)
    good = tmp_path / "good.npz"
    model.save(good)
    with np.load(good) as z:
        arrays = dict(z)
    arrays["format_version"] = np.int64(FORMAT_VERSION + 1)
    newer = tmp_path / "newer.npz"
    np.savez(newer, **arrays)
    with pytest.raises(ModelFormatError, match="newer"):
        FaceModel.load(newer)
    del arrays["appearance_components"]
    arrays["format_version"] = np.int64(FORMAT_VERSION)
    np.savez(tmp_path / "partial.npz", **arrays)
    with pytest.raises(ModelFormatError, match="appearance_components"):
        FaceModel.load(tmp_path / "partial.npz")


def test_training_reports_progress_and_can_be_cancelled(face):
    image, shape, scheme, _ = face
    images, shapes = perturbed_set(image, shape, n=20, seed=5)
    seen = []
    FaceModel.train(images, shapes, scheme=scheme, progress=lambda f, m: seen.append(f))
    assert seen[0] == 0.0 and seen[-1] == 1.0 and seen == sorted(seen)
    with pytest.raises(Cancelled):
        FaceModel.train(images, shapes, scheme=scheme, cancel=lambda: len(seen) > 0)


def test_metadata_is_json_and_explains_variance(face):
    _, _, _, model = face
    json.dumps(model.metadata)
    s = model.summary()
    assert 0.95 <= sum(s["shape_explained"]) <= 1.0 + 1e-9
    assert 0.95 <= sum(s["appearance_explained"]) <= 1.0 + 1e-9
    assert s["shape_modes"] >= 2 and s["appearance_modes"] >= 2

