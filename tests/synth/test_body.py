"""Mannequin, poses and ground truth (no rendering)."""

import json

import numpy as np
import pytest

import synth
from capture import JOINTS, PART_IDS, PARTS, EigenbodyError


def test_subjects_are_seeded_and_within_ranges():
    assert synth.random_subject(7) == synth.random_subject(7)
    assert synth.random_subject(7) != synth.random_subject(8)
    for kind in ("adult", "child"):
        for seed in range(20):
            s = synth.random_subject(seed, kind)
            assert s.kind == kind
            for k, (lo, hi) in synth.SUBJECT_RANGES[kind].items():
                assert lo - 1e-3 <= getattr(s, k) <= hi + 1e-3, (k, getattr(s, k))
    kinds = {synth.random_subject(i, "any").kind for i in range(40)}
    assert kinds == {"adult", "child"}
    with pytest.raises(EigenbodyError, match="kind"):
        synth.random_subject(0, "alien")
    with pytest.raises(EigenbodyError, match="stature_m"):
        synth.Subject(stature_m=5.0)


def test_library_has_the_required_poses_and_classes():
    need = {
        "open": {"t_pose", "a_pose", "star", "walk", "run", "reach_up"},
        "contact": {"hands_on_hips", "arms_crossed", "hand_on_head", "arms_at_sides",
                    "hands_clasped", "hand_on_knee"},
        "other": {"sit", "kneel", "crouch", "lean", "leg_raised"},
    }
    assert len(synth.POSES) >= 15
    assert set(synth.POSE_CLASS) == set(synth.POSES)
    for cls, names in need.items():
        assert names <= {n for n, c in synth.POSE_CLASS.items() if c == cls}, cls
    for name, pose in synth.POSES.items():
        assert pose.name == name
        for k, v in pose.angles_deg.items():
            lo, hi = synth.DOF_LIMITS_DEG[k]
            assert lo <= v <= hi
        assert bool(pose.contacts) == (synth.POSE_CLASS[name] == "contact")


@pytest.mark.parametrize("name", list(synth.POSES))
def test_every_pose_stands_on_the_floor_with_all_joints(name):
    s = synth.default_subject()
    body = synth.pose_body(s, name, position_m=(0.4, -0.2, 0.0), heading_deg=25.0)
    assert set(JOINTS) <= set(body.joints_world)
    lo, hi = body.bounds()
    assert lo[2] == pytest.approx(0.0, abs=1e-9)
    assert 0.4 < hi[2] < 1.3 * s.stature_m
    np.testing.assert_allclose(body.joints_world["pelvis"][:2], [0.4, -0.2], atol=1e-9)
    assert {sol.part for sol in body.solids} == set(PARTS)
    # Fitted contact angles stay within their limits.
    for k, v in body.pose.angles_deg.items():
        lo_d, hi_d = synth.DOF_LIMITS_DEG[k]
        assert lo_d - 1e-6 <= v <= hi_d + 1e-6, (k, v)


def test_standing_height_is_stature_and_heading_convention():
    s = synth.Subject(stature_m=1.62)
    b = synth.pose_body(s, "stand")
    assert b.joints_world["head_top"][2] == pytest.approx(1.62, abs=0.01)
    for h in (0.0, 90.0, 210.0):
        b = synth.pose_body(s, "stand", heading_deg=h)
        fwd = np.array([-np.sin(np.radians(h)), np.cos(np.radians(h)), 0.0])
        toe = b.solid("left_foot").b_world - b.solid("left_foot").a_world
        toe[2] = 0
        assert toe / np.linalg.norm(toe) @ fwd > 0.99
        # Left is the subject's own: left = up x forward.
        left = np.cross([0.0, 0.0, 1.0], fwd)
        d = b.joints_world["left_hip"] - b.joints_world["right_hip"]
        assert d @ left > 0.9 * np.linalg.norm(d)


def test_random_sampler_respects_joint_limits_and_is_seeded():
    a = synth.random_pose(np.random.default_rng(3))
    b = synth.random_pose(np.random.default_rng(3))
    assert dict(a.angles_deg) == dict(b.angles_deg)
    rng = np.random.default_rng(0)
    lo = np.array([v[0] for v in synth.DOF_LIMITS_DEG.values()])
    hi = np.array([v[1] for v in synth.DOF_LIMITS_DEG.values()])
    vecs = np.array([synth.random_pose(rng).vector_deg() for _ in range(60)])
    assert np.all(vecs >= lo) and np.all(vecs <= hi)
    # It explores the ranges rather than sitting at rest.
    assert np.all(vecs.std(axis=0) > 0.5)
    body = synth.pose_body(synth.default_subject(), synth.random_pose(rng))
    assert body.bounds()[0][2] == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(EigenbodyError, match="outside its limits"):
        synth.Pose("bad", {"left_knee_flex": -20.0})


@pytest.mark.parametrize("seed", [0, 11])
def test_points_inside_each_part_get_that_part(seed):
    body = synth.pose_body(synth.random_subject(seed, "any"), "walk", heading_deg=40.0)
    rng = np.random.default_rng(seed)
    for solid in body.solids:
        lo, hi = solid.bounds()
        pts = rng.uniform(lo, hi, size=(3000, 3))
        pts = pts[solid.inside(pts)]
        others = [o for o in body.solids if o.part != solid.part]
        alone = ~np.any([o.inside(pts) for o in others], axis=0)
        pts = pts[alone]
        assert len(pts) > 50, solid.name
        labels = body.label_points(pts)
        assert np.all(labels == PART_IDS[solid.part]), solid.name
    assert np.all(body.inside(body.solids[0].center_world[None]))


def test_outside_points_get_the_nearest_part_never_zero():
    body = synth.pose_body(synth.default_subject(), "t_pose")
    hand = body.solid("right_hand")
    tip = hand.center_world + hand.axes_world[:, 2] * (-hand.radii_m[2] - 0.05)
    above = body.joints_world["head_top"] + [0.0, 0.0, 0.1]
    lab = body.label_points(np.array([tip, above]))
    assert lab.tolist() == [PART_IDS["right_arm"], PART_IDS["head"]]
    assert not body.inside(np.array([tip, above])).any()
    rng = np.random.default_rng(0)
    lo, hi = body.bounds()
    assert np.all(body.label_points(rng.uniform(lo - 0.5, hi + 0.5, (2000, 3))) > 0)


def test_label_points_is_the_argmin_of_signed_distance():
    """The culled labeller equals the brute-force rule on points near and far."""
    body = synth.pose_body(synth.random_subject(3, "any"), "arms_crossed", heading_deg=33.0)
    lo, hi = body.bounds()
    pts = np.random.default_rng(0).uniform(lo - 0.3, hi + 0.3, size=(20000, 3))
    d = body.sdf(pts)
    held = np.stack([s.inside(pts) for s in body.solids], axis=1)
    d = np.where(held, np.minimum(d, -1e-12), np.maximum(d, 1e-12))
    np.testing.assert_array_equal(body.label_points(pts, chunk=7000), body.part_ids[np.argmin(d, axis=1)])
    np.testing.assert_array_equal(body.inside(pts), held.any(axis=1))


def test_solid_distances_are_euclidean_outside():
    rng = np.random.default_rng(2)
    R, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    R *= np.sign(np.linalg.det(R))
    solids = [synth.Ellipsoid("e", "trunk", np.array([0.1, 0.2, 1.0]), R, np.array([0.02, 0.05, 0.1])),
              synth.RoundCone("c", "trunk", np.array([0.0, 0.0, 1.0]), np.array([0.3, 0.1, 1.2]), 0.06, 0.03)]
    for s in solids:
        v, _ = s.mesh(n_around=200, n_cap=60, n_len=100)  # vertices lie on the surface
        q = rng.uniform(*s.bounds(), size=(200, 3)) + rng.normal(0, 0.1, (200, 3))
        q = q[~s.inside(q)]
        brute = np.min(np.linalg.norm(q[:, None] - v[None], axis=2), axis=1)
        np.testing.assert_allclose(s.sdf(q), brute, atol=2.5e-3)  # vertex spacing
        assert np.all(s.sdf(q) <= brute + 1e-9)


def test_truth_round_trips_through_json():
    body = synth.pose_body(synth.random_subject(5, "child"), "hands_on_hips", (1.0, 2.0, 0.0), 30.0)
    d = json.loads(json.dumps(body.to_truth()))
    back = synth.body_from_truth(d)
    assert set(d["joints_world"]) == set(JOINTS)
    assert back.subject == body.subject
    assert back.pose.name == "hands_on_hips"
    pts = np.random.default_rng(1).uniform(*body.bounds(), size=(5000, 3))
    np.testing.assert_array_equal(back.label_points(pts), body.label_points(pts))
    np.testing.assert_array_equal(back.inside(pts), body.inside(pts))
    with pytest.raises(EigenbodyError, match="solids"):
        synth.body_from_truth({"joints_world": d["joints_world"]})


def test_voxelize_follows_grid_conventions():
    body = synth.pose_body(synth.default_subject(), "a_pose", (0.3, 0.1, 0.0), 15.0)
    vs = 0.02
    origin, occ, lab = synth.voxelize_body(body, vs)
    assert occ.dtype == bool and lab.dtype == np.uint8 and occ.shape == lab.shape
    np.testing.assert_allclose(origin / vs, np.round(origin / vs), atol=1e-9)
    ijk = np.argwhere(np.ones(occ.shape, bool))
    centres = origin + vs * ijk
    np.testing.assert_array_equal(occ.ravel(), body.inside(centres))
    inside = occ.ravel()
    np.testing.assert_array_equal(lab.ravel()[inside], body.label_points(centres[inside]))
    assert np.all(lab.ravel()[~inside] == 0)
    # Every part is there, and the body volume is that of an adult (55-95 litres).
    assert set(np.unique(lab[occ])) == set(PART_IDS.values())
    assert 0.055 < occ.sum() * vs**3 < 0.095
    # A one-voxel margin of background all round.
    assert not occ[0].any() and not occ[-1].any() and not occ[:, :, -1].any()


@pytest.mark.parametrize("subject", [synth.default_subject(), synth.random_subject(2, "child"),
                                     synth.random_subject(9, "adult")], ids=["default", "child", "adult9"])
def test_contact_poses_really_touch(subject):
    for name, cls in synth.POSE_CLASS.items():
        if cls != "contact":
            continue
        body = synth.pose_body(subject, name)
        made = body.contacts_made()
        assert made and min(made.values()) > 0.002, (name, made)
        if name in ("hands_on_hips", "hand_on_head", "hand_on_knee", "arms_at_sides"):
            # ... and no contact that was not asked for: the arms stay apart.
            assert body.penetration_m("right_hand", "left_arm") < -0.05, name
            assert body.penetration_m("left_forearm", "right_arm") < -0.05, name


def test_open_poses_keep_hands_off_the_trunk():
    for name in ("t_pose", "a_pose", "star", "reach_up"):
        body = synth.pose_body(synth.default_subject(), name)
        for side in ("left", "right"):
            assert body.penetration_m(f"{side}_hand", "trunk") < -0.05, name
            assert body.penetration_m(f"{side}_forearm", "trunk") < -0.02, name


def test_poses_do_not_pass_through_the_body():
    """Open and other library poses, and random poses, keep limbs out of the body."""
    subject = synth.default_subject()
    for name, cls in synth.POSE_CLASS.items():
        if cls != "contact":
            assert not synth.self_intersections(subject, synth.POSES[name].angles_deg), name
    rng = np.random.default_rng(1)
    for _ in range(5):
        assert not synth.self_intersections(subject, synth.random_pose(rng).angles_deg)
    # The check does see a forearm pushed into the trunk.
    bad = {"right_shoulder_plane": 180.0, "right_shoulder_elev": 20.0, "right_elbow_flex": 90.0}
    assert any("right_" in a or "right_" in b for a, b in synth.self_intersections(subject, bad))


def test_mirror_pose_mirrors_the_body():
    walk = synth.POSES["walk"]
    a = synth.pose_body(synth.default_subject(), walk)
    b = synth.pose_body(synth.default_subject(), synth.mirror_pose(walk))
    M = np.diag([-1.0, 1.0, 1.0])
    for j in JOINTS:
        other = j.replace("left", "@").replace("right", "left").replace("@", "right")
        np.testing.assert_allclose(M @ a.joints_world[j], b.joints_world[other], atol=1e-9)
