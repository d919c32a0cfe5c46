"""Junction label refinement: voxels between a limb's chain and its proximal joint."""

from __future__ import annotations

import os

import numpy as np
import pytest

import register
from register._refine import distance_to_polyline, refine_junction_labels


def test_distance_to_polyline():
    poly = np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, 1.0, 0]])
    pts = np.array([[0.5, 0.2, 0.0], [1.3, 0.5, 0.0], [-1.0, 0.0, 0.0], [1.0, 2.0, 0.0]])
    d, s = distance_to_polyline(pts, poly)
    np.testing.assert_allclose(d, [0.2, 0.3, 1.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(s, [0.5, 1.5, 0.0, 2.0], atol=1e-12)


def _trunk_and_leg(step=0.01):
    """A trunk cylinder (r 0.12, z 0..0.5) and a leg cylinder (r 0.06) from the hip joint down."""
    g = np.arange(-0.2, 0.2 + 1e-9, step)
    z = np.arange(-0.6, 0.5 + 1e-9, step)
    x, y, zz = np.meshgrid(g, g, z, indexing="ij")
    p = np.stack([x.ravel(), y.ravel(), zz.ravel()], axis=1)
    hip = np.array([0.07, 0.0, 0.02])
    in_trunk = (np.hypot(p[:, 0], p[:, 1]) <= 0.12) & (p[:, 2] >= 0.0)
    r_leg = np.hypot(p[:, 0] - hip[0], p[:, 1] - hip[1])
    in_leg = (r_leg <= 0.06) & (p[:, 2] <= hip[2])
    keep = in_trunk | in_leg
    p, in_leg, r_leg = p[keep], in_leg[keep], r_leg[keep]
    truth = np.where(in_leg, 5, 1).astype(np.uint8)          # leg up to the hip joint
    chain_stop = -0.08                                         # segmentation's leg chain stops lower
    labels = np.where(in_leg & (p[:, 2] < chain_stop), 5, 1).astype(np.uint8)
    skel = {"trunk": np.array([[0.0, 0, 0.0], [0.0, 0, 0.5]]),
            "left_leg": np.array([[hip[0], 0, chain_stop], [hip[0], 0, -0.6]])}
    return p, labels, truth, skel, {"left_hip": hip}


def test_leg_takes_its_top_up_to_the_hip_joint():
    p, labels, truth, skel, joints = _trunk_and_leg()
    model = register.default_body_model()
    params = register.RegisterParams()
    new, info = refine_junction_labels(p, labels, model, skel, joints, 1.7, params)
    gap = (truth == 5) & (labels != 5)                        # the leg's top the fill gave the trunk
    assert gap.sum() > 300
    assert np.mean(new[gap] == 5) > 0.85, info
    assert np.mean(new == truth) > np.mean(labels == truth) + 0.5 * gap.mean()
    # trunk voxels above the hip plane or off the leg's tube stay trunk
    assert np.all(new[(truth == 1) & (p[:, 2] > 0.03)] == 1)
    assert 0.05 < info["radius_m"]["left_leg"] <= 0.06
    assert info["to_part"]["left_leg"] == int(np.count_nonzero((new == 5) & (labels != 5)))
    # off: labels unchanged
    same, _ = refine_junction_labels(p, labels, model, skel, joints, 1.7,
                                     register.RegisterParams(junction_region_ratio=0.0))
    np.testing.assert_array_equal(same, labels)


def test_a_fat_tube_is_left_alone():
    """A bone far from its voxels (wrong joint) gives a huge radius: the junction is skipped."""
    p, labels, truth, skel, joints = _trunk_and_leg()
    model = register.default_body_model()
    skel = dict(skel, left_leg=skel["left_leg"] + [0.4, 0.0, 0.0])
    new, info = refine_junction_labels(p, labels, model, skel, {"left_hip": joints["left_hip"] + [0.4, 0, 0]},
                                       1.7, register.RegisterParams())
    assert "left_leg" in info["skipped"]
    np.testing.assert_array_equal(new, labels)


@pytest.mark.parametrize("pose", ["t_pose", "star"])
def test_refinement_raises_label_accuracy_on_synth(pose):
    """segment + register on a voxelized synth body, refinement on and off (2 cm voxels)."""
    os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
    import carve
    import segment
    import synth

    body = synth.pose_body(synth.random_subject(1), pose, (0.1, -0.1, 0.0), 200.0)
    origin, occ, lab = synth.voxelize_body(body, 0.02)
    seg = segment.segment_grid(carve.VoxelGrid(origin, 0.02, occ))
    truth = lab[tuple(seg.node_index.T)]
    off = register.register(seg, params=register.RegisterParams(junction_region_ratio=0.0))
    on = register.register(seg)
    assert on.best.assignment == off.best.assignment
    acc_off, acc_on = np.mean(off.labels == truth), np.mean(on.labels == truth)
    # measured: t_pose 0.959 -> 0.977, star 0.954 -> 0.979
    assert acc_on > acc_off + 0.01, (acc_off, acc_on)
    leg_truth = np.isin(truth, (5, 6))
    assert np.mean(on.labels[leg_truth] == truth[leg_truth]) > np.mean(off.labels[leg_truth] == truth[leg_truth])


def test_depth_test_keeps_voxels_deep_inside_the_root():
    """The leg's tube runs into a wide pelvis: its voxels there lie deeper in the body than the
    tube explains (inside something larger), so they stay the root's; off, the tube takes them."""
    g = np.arange(-0.3, 0.3 + 1e-9, 0.02)
    z = np.arange(-0.6, 0.5 + 1e-9, 0.02)
    x, y, zz = np.meshgrid(g, g, z, indexing="ij")
    idx = np.stack(np.meshgrid(np.arange(len(g)), np.arange(len(g)), np.arange(len(z)), indexing="ij"),
                   axis=-1).reshape(-1, 3)
    p = np.stack([x.ravel(), y.ravel(), zz.ravel()], axis=1)
    hip = np.array([0.07, 0.0, 0.02])
    pelvis = (np.hypot(p[:, 0], p[:, 1]) <= 0.25) & (p[:, 2] >= -0.12)
    leg = (np.hypot(p[:, 0] - hip[0], p[:, 1] - hip[1]) <= 0.06) & (p[:, 2] <= hip[2])
    keep = pelvis | leg
    p, idx, pelvis, leg = p[keep], idx[keep], pelvis[keep], leg[keep]
    labels = np.where(leg & ~pelvis, 5, 1).astype(np.uint8)
    skel = {"trunk": np.array([[0.0, 0, 0.0], [0.0, 0, 0.5]]),
            "left_leg": np.array([[hip[0], 0, -0.14], [hip[0], 0, -0.6]])}
    model = register.default_body_model()
    kw = dict(node_index=idx, spacing_m=0.02)
    on, _ = refine_junction_labels(p, labels, model, skel, {"left_hip": hip}, 1.7,
                                   register.RegisterParams(), **kw)
    off, _ = refine_junction_labels(p, labels, model, skel, {"left_hip": hip}, 1.7,
                                    register.RegisterParams(junction_depth_test=False), **kw)
    inside_pelvis = leg & pelvis & (p[:, 2] > -0.08)
    assert inside_pelvis.sum() > 50
    assert np.mean(off[inside_pelvis] == 5) > 0.8
    assert np.mean(on[inside_pelvis] == 1) > 0.8
    # the free part of the leg is untouched either way
    free = leg & ~pelvis
    assert np.all(on[free] == 5) and np.all(off[free] == 5)
