"""Rendering with pyrender on OSMesa: agreement with capture.Camera, labels, noise, captures."""

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

import cv2
import numpy as np
import pytest

import synth
from capture import PART_IDS, Camera, EigenbodyError

pytest.importorskip("pyrender", reason="rendering tests need pyrender with OSMesa")


def _ray_mask(cam: Camera, centre, radius):
    """Pixels whose ray (through the distorted pixel centre) meets the sphere."""
    u, v = np.meshgrid(np.arange(cam.width), np.arange(cam.height))
    o, d = cam.backproject(np.stack([u.ravel(), v.ravel()], axis=1))
    w = centre - o
    t = np.sum(w * d, axis=1)
    miss = np.linalg.norm(w - t[:, None] * d, axis=1)
    return ((miss < radius) & (t > 0)).reshape(cam.height, cam.width)


def _ball(centre, radius):
    c = np.asarray(centre, dtype=np.float64)
    return synth.RoundCone("ball", "trunk", c, c, radius, radius)


def test_sphere_renders_where_camera_project_says():
    rig = synth.ring_rig(3, 200, 150, fov_deg=50.0, radius_m=3.0, look_at_m=(0.0, 0.0, 1.0))
    centre, radius = np.array([0.15, -0.1, 1.05]), 0.25
    sil, lab = synth.render_solids([_ball(centre, radius)], rig)
    for cam in rig:
        m = sil[cam.name]
        vv, uu = np.nonzero(m)
        # Centre: the disc's centroid vs Camera.project of the sphere centre
        # (off-axis the image is a slight ellipse: compare with the ray-cast
        # mask's centroid, which has the same offset, and with project).
        ref = _ray_mask(cam, centre, radius)
        rv, ru = np.nonzero(ref)
        proj = cam.project(centre[None])[0]
        assert abs(uu.mean() - ru.mean()) < 0.25 and abs(vv.mean() - rv.mean()) < 0.25
        assert np.hypot(uu.mean() - proj[0], vv.mean() - proj[1]) < 1.0
        # Radius: equivalent-disc radius vs the pinhole prediction.
        dist = np.linalg.norm(cam.to_camera(centre[None])[0])
        r_pred = cam.K[0, 0] * radius / np.sqrt(dist**2 - radius**2)
        assert abs(np.sqrt(m.sum() / np.pi) - r_pred) < 1.0
        # Pixel by pixel, renders and rays disagree only on the rim.
        assert (m ^ ref).sum() < 0.3 * 2 * np.pi * np.sqrt(ref.sum() / np.pi)
        np.testing.assert_array_equal(lab[cam.name] > 0, m)


def test_sphere_on_the_optical_axis_has_exact_centre_and_radius():
    cam = synth.look_at_camera("c", [0.0, -3.0, 1.0], [0.0, 0.0, 1.0],
                               [[180.0, 0.0, 97.3], [0.0, 180.0, 71.6], [0.0, 0.0, 1.0]], 200, 150)
    sil, _ = synth.render_solids([_ball([0.0, 0.0, 1.0], 0.3)], cam, labels=False)
    vv, uu = np.nonzero(sil["c"])
    assert uu.mean() == pytest.approx(97.3, abs=0.15)
    assert vv.mean() == pytest.approx(71.6, abs=0.15)
    r_pred = 180.0 * 0.3 / np.sqrt(9.0 - 0.09)
    assert np.sqrt(sil["c"].sum() / np.pi) == pytest.approx(r_pred, abs=0.5)


def test_distorted_render_agrees_with_camera_projection():
    dist = (-0.25, 0.08, 0.001, -0.0005, 0.0)
    rig = synth.ring_rig(2, 200, 150, fov_deg=70.0, radius_m=3.0, look_at_m=(0.0, 0.0, 1.0), dist=dist)
    centre, radius = np.array([0.7, 0.3, 1.5]), 0.3  # off-centre, where distortion is strong
    sil, _ = synth.render_solids([_ball(centre, radius)], rig)
    plain = synth.ring_rig(2, 200, 150, fov_deg=70.0, radius_m=3.0, look_at_m=(0.0, 0.0, 1.0))
    sil0, _ = synth.render_solids([_ball(centre, radius)], plain)
    for cam in rig:
        ref = _ray_mask(cam, centre, radius)
        m = sil[cam.name]
        assert ref.sum() > 200
        rim_px = 2 * np.pi * np.sqrt(ref.sum() / np.pi)
        assert (m ^ ref).sum() < 0.3 * rim_px
        # ... and distortion really moved it: the undistorted render is elsewhere.
        assert (sil0[cam.name] ^ ref).sum() > 3 * (m ^ ref).sum()


def _body_points(body, rng, n=4000):
    lo, hi = body.bounds()
    pts = rng.uniform(lo, hi, (n * 4, 3))
    return pts[body.inside(pts)][:n]


@pytest.mark.parametrize("name", list(synth.POSES))
def test_every_pose_renders_inside_the_images(name, small_rig):
    body = synth.pose_body(synth.default_subject(), name)
    sil, lab = synth.render(body, small_rig)
    rng = np.random.default_rng(0)
    pts = _body_points(body, rng, 1000)
    for cam in small_rig:
        m = sil[cam.name]
        assert m.dtype == bool and m.shape == (cam.height, cam.width)
        assert m.sum() > 150, cam.name
        assert not (m[0].any() or m[-1].any() or m[:, 0].any() or m[:, -1].any()), "touches border"
        np.testing.assert_array_equal(lab[cam.name] > 0, m)
        # Points inside the body project onto the silhouette (to within the
        # half pixel by which a pixel centre can miss a thin limb).
        uv = np.round(cam.project(pts)).astype(int)
        grown = cv2.dilate(m.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
        assert grown[uv[:, 1], uv[:, 0]].all()
        assert m[uv[:, 1], uv[:, 0]].mean() > 0.95


@pytest.fixture(scope="module")
def small_rig():
    return synth.ring_rig(2, 160, 120, start_deg=30.0)


def test_label_images_show_the_visible_part(small_rig):
    body = synth.pose_body(synth.default_subject(), "t_pose")
    _, lab = synth.render(body, small_rig)
    for cam in small_rig:
        ids = set(np.unique(lab[cam.name])) - {0}
        assert ids == set(PART_IDS.values())
    # Project each joint region's nearest-camera point: hands are arm-coloured.
    cam = small_rig[0]
    for side in ("left", "right"):
        c = body.solid(f"{side}_forearm")
        mid = 0.5 * (c.a_world + c.b_world)
        u, v = np.round(cam.project(mid[None])[0]).astype(int)
        assert lab[cam.name][v, u] == PART_IDS[f"{side}_arm"]


def test_rendering_is_deterministic(small_rig):
    body = synth.pose_body(synth.random_subject(1), synth.random_pose(np.random.default_rng(4)))
    a = synth.render(body, small_rig)
    b = synth.render(body, small_rig)
    for n in small_rig.names:
        np.testing.assert_array_equal(a[0][n], b[0][n])
        np.testing.assert_array_equal(a[1][n], b[1][n])


def test_synthesize_same_seed_same_capture():
    rig = synth.ring_rig(3, 96, 72)
    kw = dict(subject=4, rig=rig, frames=2, noise="erode=1,holes=2,speckle=0.01,corrupt=1", seed=9)
    a = synth.synthesize("random", **kw)
    b = synth.synthesize("random", **kw)
    c = synth.synthesize("random", **dict(kw, seed=10))
    assert a.metadata["synth"] == b.metadata["synth"]
    differs = False
    for i in range(2):
        fa, fb, fc = a.frame(i), b.frame(i), c.frame(i)
        assert fa.truth["pose"] == fb.truth["pose"]
        for n in rig.names:
            np.testing.assert_array_equal(fa.silhouettes[n], fb.silhouettes[n])
            differs |= not np.array_equal(fa.silhouettes[n], fc.silhouettes[n])
    assert differs


def test_lazy_capture_renders_the_same_frames():
    rig = synth.ring_rig(2, 64, 48)
    kw = dict(subject=6, rig=rig, frames=3, noise="holes=2,speckle=0.01", seed=3)
    eager = synth.synthesize("walk_cycle", **kw)
    lazy = synth.synthesize("walk_cycle", lazy=True, **kw)
    assert lazy.frame_ids == eager.frame_ids and dict(lazy.metadata) == dict(eager.metadata)
    for i in (2, 0, 2):
        a, b = eager.frame(i), lazy.frame(i)
        assert a.truth["pose"] == b.truth["pose"]
        for n in rig.names:
            np.testing.assert_array_equal(a.silhouettes[n], b.silhouettes[n])


def test_noise_models_do_what_they_say():
    rig = synth.ring_rig(4, 120, 90)
    clean = synth.synthesize("a_pose", rig=rig, seed=2)
    f0 = clean.frame(0)
    area = {n: f0.silhouettes[n].sum() for n in rig.names}

    er = synth.synthesize("a_pose", rig=rig, seed=2, noise=synth.Noise(erode_px=1)).frame(0)
    di = synth.synthesize("a_pose", rig=rig, seed=2, noise={"dilate_px": 1}).frame(0)
    for n in rig.names:
        assert er.silhouettes[n].sum() < area[n] < di.silhouettes[n].sum()
        assert not (er.silhouettes[n] & ~f0.silhouettes[n]).any()

    holes = synth.synthesize("a_pose", rig=rig, seed=2, noise="holes=5,hole_radius=2").frame(0)
    for n in rig.names:
        lost = (f0.silhouettes[n] & ~holes.silhouettes[n]).sum()
        assert lost > 5 and not (holes.silhouettes[n] & ~f0.silhouettes[n]).any()

    sp = synth.synthesize("a_pose", rig=rig, seed=2, noise="speckle=0.02").frame(0)
    flipped = np.mean([(sp.silhouettes[n] ^ f0.silhouettes[n]).mean() for n in rig.names])
    assert 0.01 < flipped < 0.03

    cap = synth.synthesize("a_pose", rig=rig, seed=2, noise="drop=1")
    (dropped,) = cap.metadata["synth"]["dropped_cameras"]
    assert cap.rig.names == rig.names and not cap.frame(0).silhouettes[dropped].any()
    cap = synth.synthesize("a_pose", rig=rig, seed=2, noise="drop=1,drop_mode=remove")
    (dropped,) = cap.metadata["synth"]["dropped_cameras"]
    assert dropped not in cap.rig.names and len(cap.rig) == 3

    cap = synth.synthesize("a_pose", rig=rig, seed=2, noise="corrupt=1")
    (bad,) = cap.metadata["synth"]["corrupted_cameras"]
    f = cap.frame(0)
    inter = (f.silhouettes[bad] & f0.silhouettes[bad]).sum()
    assert inter < 0.7 * area[bad]
    for n in rig.names:
        if n != bad:
            np.testing.assert_array_equal(f.silhouettes[n], f0.silhouettes[n])
    with pytest.raises(EigenbodyError, match="cannot drop"):
        synth.synthesize("a_pose", rig=rig, noise="drop=3,corrupt=2")
    with pytest.raises(EigenbodyError, match="unknown noise"):
        synth.Noise.parse("blur=3")


def test_sequences_move_smoothly_and_keep_truth():
    rig = synth.ring_rig(2, 64, 48)
    cap = synth.synthesize("touch_head", rig=rig, frames=9, label_arrays=False)
    names = cap.metadata["synth"]["poses"]
    assert names[0] == "stand" and names[-1] == "hand_on_head" and len(names) == 9
    wrists = [np.array(cap.frame(i).truth["joints_world"]["right_wrist"]) for i in range(9)]
    steps = [np.linalg.norm(b - a) for a, b in zip(wrists, wrists[1:], strict=False)]
    assert max(steps) < 0.35 and wrists[-1][2] > wrists[0][2] + 0.6
    last = synth.body_from_truth(cap.frame(8).truth)
    assert min(last.contacts_made().values()) > 0
    walk = synth.synthesize("walk_cycle", rig=rig, frames=4, label_arrays=False)
    assert walk.metadata["synth"]["poses"][0] == "walk"


def test_shaded_images_and_trimesh_export(tmp_path):
    rig = synth.ring_rig(2, 80, 60)
    cap = synth.synthesize("wave", rig=rig, images=True, label_arrays=False)
    f = cap.frame(0)
    for n in rig.names:
        img = f.images[n]
        assert img.shape == (60, 80, 3) and img.dtype == np.uint8
        assert np.all(img[~f.silhouettes[n]] == 255)  # white background
        assert (img[f.silhouettes[n]] < 250).any(axis=-1).mean() > 0.9
    assert "truth" not in f.truth.get("arrays", {})
    mesh = synth.pose_body(synth.default_subject(), "wave").to_trimesh()
    assert mesh.faces.shape[0] > 1000
    mesh.export(tmp_path / "body.ply")
    assert (tmp_path / "body.ply").stat().st_size > 1000


def test_pictures_are_written(tmp_path):
    import cv2

    gallery = synth.save_pose_gallery(tmp_path / "g.png", poses=["t_pose", "sit"], cols=2, size=(80, 100))
    img = cv2.imread(gallery)
    assert img is not None and img.shape[1] == 160 and (img < 200).any()
    cap = synth.synthesize("star", rig=synth.ring_rig(3, 64, 48))
    prev = cv2.imread(synth.save_capture_preview(cap, tmp_path / "p.png"))
    assert prev is not None and prev.shape[0] > 100
    # The part colours are in the picture.
    col = synth.PART_COLORS_RGB[3][::-1].astype(int)  # left arm, BGR
    assert (np.abs(prev.astype(int) - col).sum(axis=2) < 30).any()


def test_capture_truth_holds_label_images_matching_silhouettes():
    rig = synth.ring_rig(2, 80, 60)
    cap = synth.synthesize("hands_clasped", subject=3, rig=rig, perturb=1.0, seed=5)
    f = cap.frame(0)
    for n in rig.names:
        lab = f.truth["arrays"][f"labels_{n}"]
        assert lab.dtype == np.uint8
        np.testing.assert_array_equal(lab > 0, f.silhouettes[n])
    # The perturbed calibration differs from the rendered one, which is recorded.
    true = cap.metadata["synth"]["true_rig"]["cameras"][0]
    assert not np.allclose(true["R"], cap.rig[0].R)
    assert cap.metadata["synth"]["subject"]["seed"] == 3
