"""The 2.5D avatar's core (paper Section 6): the shipped mesh and correspondences, adapting
the mesh to a talker, and Eq. 6-7 (no OpenGL here; see test_avatar_render.py)."""
import json

import numpy as np
import pytest

from core.avatar import (CorrespondenceError, RBFDeformer, adapt_mesh, canonical_mesh,
                         check_correspondence, correspondence_for, load_correspondence,
                         load_mesh, phi)
from core.avatar.correspondence import DATA_DIR
from core.model import FaceModel
from core.sample import astronaut_face, perturbed_set
from core.shape import ibug68, mouth38
from core.shape.landmarks import MOUTH_FROM_IBUG


@pytest.fixture(scope="module")
def model():
    image, shape, scheme = astronaut_face()
    images, shapes = perturbed_set(image, shape, n=24, seed=5)
    return FaceModel.train(images, shapes, scheme=scheme, max_appearance_modes=8)


# ----------------------------------------------------------------------------- mesh
def test_shipped_mesh_is_the_canonical_face_made_frontal_and_symmetric():
    m = canonical_mesh()
    assert (m.n_vertices, len(m.triangles)) == (468, 898)
    assert "Apache License" in m.licence
    # the OBJ in ../shared is turned ~11.6 degrees; the shipped one mirrors onto itself
    assert m.mirror_error() < 1e-4
    mi = m.mirror_index()
    assert np.array_equal(mi[mi], np.arange(468))          # an involution
    assert 20 <= int((mi == np.arange(468)).sum()) <= 40     # the midline vertices
    # +y up, +z towards the viewer: the nose tip (most forward) is above the chin
    nose, chin = np.argmax(m.vertices[:, 2]), np.argmin(m.vertices[:, 1])
    assert m.vertices[nose, 1] > m.vertices[chin, 1] + 5
    # one disc: a single outline loop (eyes and mouth are covered)
    assert [len(l) for l in m.boundary_loops()] == [36]


def test_mesh_file_errors_name_the_file(tmp_path):
    bad = tmp_path / "face.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
    with pytest.raises(ValueError, match="face.obj.*outside"):
        load_mesh(bad)
    bad.write_text("v 0 0 zero\n")
    with pytest.raises(ValueError, match="face.obj, line 1"):
        load_mesh(bad)


# ----------------------------------------------------------------------------- correspondence
def test_shipped_correspondences_load_and_pass_their_checks():
    m = canonical_mesh()
    c = correspondence_for("ibug68")
    assert c.n_points == 68 and len(set(c.vertices.tolist())) == 68
    stats = check_correspondence(c, m, ibug68())
    assert stats["max_mirror_error"] < 1e-4 and stats["max_midline_offset"] < 1e-4
    # anatomy: nose tip is the most forward landmark vertex, chin the lowest, the right
    # mouth corner (48) on the subject's right (mesh -x), brows above eyes above the mouth
    P = m.vertices[c.vertices]
    assert np.argmax(P[:, 2]) == 30 and np.argmin(P[:, 1]) == 8
    assert P[48, 0] < 0 < P[54, 0]
    assert P[17:27, 1].min() > P[36:48, 1].max() > P[48:68, 1].max()
    # mouth38 is ibug68's subset, pair for pair
    c38 = correspondence_for("mouth38")
    assert np.array_equal(c38.vertices, c.vertices[list(MOUTH_FROM_IBUG)])
    check_correspondence(c38, m, mouth38())


def test_broken_correspondences_are_refused_with_the_point_named(tmp_path):
    m, s = canonical_mesh(), ibug68()
    c = correspondence_for("ibug68")
    with pytest.raises(CorrespondenceError, match="vertex .* several points"):
        check_correspondence(c.with_vertex(5, int(c.vertices[6])), m, s)
    # swapping the two mouth corners breaks the mirror check but not uniqueness
    swapped = c.with_vertex(48, int(c.vertices[49])).with_vertex(49, int(c.vertices[48]))
    with pytest.raises(CorrespondenceError, match="mirror points"):
        check_correspondence(swapped, m, s)
    # the nose tip moved off the midline (onto a free vertex beside it)
    with pytest.raises(CorrespondenceError, match="nose_tip is on the midline"):
        check_correspondence(c.with_vertex(30, 187), m, s)
    path = tmp_path / "c.json"
    d = json.loads((DATA_DIR / "ibug68.json").read_text())
    d["vertices"] = d["vertices"][:60]
    path.write_text(json.dumps(d))
    with pytest.raises(CorrespondenceError, match="c.json: 60 vertices for the 68 points"):
        correspondence_for("ibug68", path=path)
    path.write_text("{")
    with pytest.raises(CorrespondenceError, match="c.json: not valid JSON"):
        load_correspondence(path)
    c.save(path)
    assert np.array_equal(load_correspondence(path).vertices, c.vertices)


# ----------------------------------------------------------------------------- Eq. 6-7
def test_eq7_reproduces_constrained_displacements_and_equals_its_direct_evaluation():
    rng = np.random.default_rng(0)
    V = rng.uniform(0, 200, size=(300, 3))
    idx = rng.choice(300, 40, replace=False)
    d = RBFDeformer(V, idx)
    u = rng.normal(0, 3, size=(40, 3))
    D = d.displacements(u)
    np.testing.assert_allclose(D[idx], u, atol=1e-9)            # f(p_i) = u_i, Eq. 6
    c = d.coefficients(u)
    np.testing.assert_allclose(d.evaluate(V, c), D, atol=1e-8)  # Eq. 7 by the sum itself
    np.testing.assert_allclose(d.evaluate(V[idx], c), u, atol=1e-8)
    # the batched per-frame product gives the same meshes
    U = rng.normal(0, 3, size=(5, 40, 2))
    many = d.deform_many(U)
    np.testing.assert_allclose(many[3], d.deform(U[3]), atol=1e-4)
    np.testing.assert_allclose(many[3, :, :2] - V[:, :2], d.displacements(U[3]), atol=1e-3)
    assert phi(64.0) == pytest.approx(np.exp(-1))


def test_eq7_is_smooth_between_constrained_vertices_and_fades_far_away():
    # two constrained points 40 px apart moving differently: the field along the segment
    # goes from one displacement to the other without jumps or overshoot
    V = np.array([[0.0, 0, 0], [40, 0, 0], [400, 0, 0]]
                 + [[t, 0, 0] for t in np.linspace(0, 40, 81)])
    d = RBFDeformer(V, [0, 1, 2])
    u = np.array([[1.0, 0, 0], [3.0, 0, 0], [0, 0, 0]])
    f = d.displacements(u)[3:, 0]
    assert f[0] == pytest.approx(1) and f[-1] == pytest.approx(3)
    assert np.abs(np.diff(f)).max() < 0.2                      # 0.5 px steps: no jump
    assert f.min() > 0.5 and f.max() < 3.5                     # no wild overshoot
    far = RBFDeformer(np.array([[0.0, 0, 0], [1000, 0, 0]]), [0])
    assert abs(far.displacements([[5.0, 0, 0]])[1, 0]) < 5 * np.exp(-10)


# ----------------------------------------------------------------------------- adapting
def test_adapted_mesh_sits_on_the_mean_shape_and_follows_the_shape_model(model):
    a = adapt_mesh(model)
    ref = model.reference_points
    np.testing.assert_allclose(a.rest[a.constrained, :2], ref, atol=1e-9)   # p(0) on the mean
    assert a.residual < 0.1 * np.ptp(ref[:, 0])            # the similarity fits the face
    assert abs(a.pitch) < 30 and a.similarity.scale > 1
    # depth is the generic mesh's, scaled to the model's pixels: nose ahead of the cheeks
    assert a.rest[a.constrained[30], 2] - a.rest[a.constrained[0], 2] > 0.1 * np.ptp(ref[:, 0])
    # texture coordinates: where the vertex lies on the mean shape; inside weights 1 there
    np.testing.assert_allclose(a.texcoords[a.constrained], ref, atol=1e-9)
    # inside weights: the texture on the face, fading into skin across its outline
    assert (a.inside[a.constrained[27:]] > 0.99).all()        # nose, eyes, mouth
    jaw = a.inside[a.constrained[:17]]
    assert (jaw > 0.1).all() and np.median(jaw) < 0.9
    assert 0.6 < float(np.mean(a.inside > 0.99)) < 1.0 and a.inside.min() == 0.0
    # a frame: the constrained vertices are the model's landmarks for that p (Eq. 1, 6)
    rng = np.random.default_rng(2)
    P = rng.normal(size=(4, model.shape.n_modes)) * np.sqrt(model.shape.pca.eigenvalues)
    V = a.vertices(P)
    for i in range(4):
        want = model.landmarks(model.reference, P[i])
        np.testing.assert_allclose(V[i][a.constrained, :2], want, atol=1e-3)
        np.testing.assert_allclose(V[i][:, 2], a.rest[:, 2], atol=1e-4)   # 2.5D: depth held


def test_leave_one_out_shortcut_and_scale_effect(model):
    from core.avatar.checks import scale_effect

    a = adapt_mesh(model)
    rng = np.random.default_rng(4)
    P = rng.normal(size=(3, model.shape.n_modes)) * np.sqrt(model.shape.pca.eigenvalues)
    U = a.landmarks(P) - a.mean_landmarks[None]
    rows = scale_effect(a, U, lengths=(16, 64, 256))
    # Rippa's shortcut equals refitting without the point, for one point done by hand
    i, L = 48, 64.0
    keep = np.delete(np.arange(68), i)
    d = RBFDeformer(a.rest[a.constrained[keep]], np.arange(67), L)
    pred = d.evaluate(a.rest[a.constrained[[i]]], d.coefficients(U[0, keep]))[0]
    C = a.rest[a.constrained]
    inv = np.linalg.inv(np.exp(-np.linalg.norm(C[:, None] - C[None], axis=2) / L))
    loo = (inv @ U[0])[i] / inv[i, i]
    np.testing.assert_allclose(loo, U[0, i] - pred, atol=1e-6)
    # a longer scale reaches further over the face; at 64 px about half of it
    assert rows[0]["reach_px"] < rows[1]["reach_px"] < rows[2]["reach_px"]
    assert 0.2 < rows[1]["reach_face"] < 1.5
    assert rows[1]["pighin"] and not rows[0]["pighin"]


def test_a_mouth38_model_adapts_through_the_shipped_subset():
    image, shape, _ = astronaut_face()
    images, shapes = perturbed_set(image, shape, n=16, seed=6)
    s38 = mouth38()
    m = FaceModel.train(images, [s38.from_source(s) for s in shapes], scheme=s38,
                        max_appearance_modes=4)
    a = adapt_mesh(m)
    assert a.correspondence.scheme == "mouth38" and len(a.constrained) == 38
    np.testing.assert_allclose(a.rest[a.constrained, :2], m.reference_points, atol=1e-9)
    # the upper face has no appearance: skin there, texture on the mouth
    brow = canonical_mesh().vertices[:, 1] > 2.5
    assert (a.inside[brow] == 0).all() and (a.inside[a.constrained[13:]] > 0.99).all()
