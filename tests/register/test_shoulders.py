"""Shoulders placed from the trunk (``JointSpec.trunk_lateral_ratio``, ``register._shoulder``).

An arm chain that segmentation stops at the elbow (the upper arm against the
trunk) put the ``along`` shoulder an arm's length back from the wrist along
the forearm's line, 0.1-0.5 m off; the trunk rule (``RegisterParams.trunk_joints``,
on by default) reads it off the trunk's top, the neck and the subject's left
axis instead. Each test also runs the former rule (``trunk_joints=False``) and
checks that it is worse.
"""

import dataclasses

import numpy as np
import pytest

import register
import segment
import synth
from capture import EigenbodyError
from register._joints import estimate_joints

VOXEL_M = 0.02


def _standing_trunk():
    """Trunk 0.9 -> 1.5 m (pelvis -> neck end), head chain above it, legs below."""
    z = np.linspace(0.0, 1.0, 20)[:, None]
    trunk = np.array([0.0, 0.0, 0.9]) + z * np.array([0.0, 0.0, 0.6])
    head = np.array([0.0, 0.0, 1.56]) + z * np.array([0.0, 0.0, 0.2])
    legs = {s: np.array([x, 0.0, 0.80]) + z * np.array([0.0, 0.0, -0.75])
            for s, x in (("left_leg", -0.09), ("right_leg", 0.09))}
    return {"trunk": trunk, "head": head, **legs}


def test_a_forearm_chain_does_not_move_the_shoulder():
    model = register.default_body_model()
    sh = next(j for j in model.joints if j.name == "left_shoulder")
    stature = 1.75
    skel = _standing_trunk()
    # the subject faces +y, so its left is -x; the upper arm hangs inside the trunk's voxels and
    # the chain is the forearm alone, from the elbow (1.12 m, beside the waist) forwards to the hand
    elbow = np.array([-0.20, 0.0, 1.12])
    t = np.linspace(0.0, 1.0, 15)[:, None]
    skel["left_arm"] = elbow + t * np.array([0.05, 0.32, 0.05])
    left = np.array([-1.0, 0.0, 0.0])
    params = register.RegisterParams()
    assert params.trunk_joints  # the default
    got = estimate_joints(model, skel, stature, params, left_axis=left, body_stature_m=stature)
    neck = got["neck"]
    anchor = 0.5 * (skel["trunk"][-1] + neck)
    want = anchor + sh.trunk_up_ratio * stature * np.array([0.0, 0.0, 1.0]) \
        + sh.trunk_lateral_ratio * stature * left
    assert np.allclose(got["left_shoulder"], want, atol=1e-9)
    # synth's default subject has its shoulder 0.03 stature below the neck base and 0.1 stature
    # out: within 3 cm of that here, while the arm-length rule puts it in front of the belly
    truth = np.array([-0.10 * stature, 0.0, 1.5 + 0.013 * stature - 0.03 * stature])
    assert np.linalg.norm(got["left_shoulder"] - truth) < 0.03
    off = estimate_joints(model, skel, stature, dataclasses.replace(params, trunk_joints=False),
                          left_axis=left, body_stature_m=stature)
    assert np.linalg.norm(off["left_shoulder"] - truth) > 0.15
    # where the arm chain stops does not move it
    skel2 = {**skel, "left_arm": skel["left_arm"][5:]}
    got2 = estimate_joints(model, skel2, stature, params, left_axis=left, body_stature_m=stature)
    assert np.allclose(got2["left_shoulder"], got["left_shoulder"])


def test_without_a_left_axis_the_side_comes_from_the_arm():
    model = register.default_body_model()
    stature = 1.75
    skel = _standing_trunk()
    t = np.linspace(0.0, 1.0, 15)[:, None]
    skel["right_arm"] = np.array([0.22, 0.0, 1.40]) + t * np.array([0.05, 0.0, -0.5])
    params = register.RegisterParams()
    got = estimate_joints(model, skel, stature, params, left_axis=None, body_stature_m=stature)
    sh = got["right_shoulder"]
    assert sh[0] > 0.15 and abs(sh[1]) < 1e-9 and 1.4 < sh[2] < 1.5
    # the trunk's chord gives up: a bowing trunk carries its shoulders along
    bowed = {k: v @ np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]]).T for k, v in skel.items()}
    got_b = estimate_joints(model, bowed, stature, params, left_axis=None, body_stature_m=stature)
    rot = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])
    assert np.allclose(got_b["right_shoulder"], rot @ sh, atol=1e-9)


def test_trunk_rule_fields_are_checked():
    d = register.default_body_model()
    bad = dataclasses.replace(d.joints[0], trunk_lateral_ratio=0.1)  # head_top: a distal joint
    with pytest.raises(EigenbodyError, match="trunk_lateral_ratio"):
        dataclasses.replace(d, joints=(bad,) + d.joints[1:])
    sh = next(j for j in d.joints if j.name == "left_shoulder")
    with pytest.raises(EigenbodyError, match="trunk_anchor_joint"):
        dataclasses.replace(d, joints=tuple(dataclasses.replace(j, trunk_anchor_joint="left_elbow")
                                            if j is sh else j for j in d.joints))
    with pytest.raises(EigenbodyError, match="trunk_weight"):
        dataclasses.replace(d, joints=tuple(dataclasses.replace(j, trunk_weight=0.0)
                                            if j is sh else j for j in d.joints))


# exact voxels of synth poses where the arm-length rule put the shoulders 6-33 cm off (measured:
# default stand 80 / 80 mm, hands_on_hips 63 / 63, random_subject(1) hands_clasped 289 / 327;
# trunk rule 28 / 28, 20 / 20, 35 / 35)
CASES = [(None, "stand"), (None, "hands_on_hips"), (1, "hands_clasped")]


@pytest.mark.parametrize("subject_seed,pose", CASES)
def test_shoulders_on_exact_voxels_of_poses_with_the_upper_arm_at_the_trunk(subject_seed, pose):
    subject = synth.default_subject() if subject_seed is None else synth.random_subject(subject_seed)
    body = synth.pose_body(subject, pose)
    origin, occ, _ = synth.voxelize_body(body, VOXEL_M)
    idx = np.argwhere(occ).astype(np.int64)
    seg = segment.segment_nodes(idx, origin + VOXEL_M * idx)
    errs = {}
    for on, params in ((True, register.RegisterParams()),
                       (False, register.RegisterParams(trunk_joints=False))):
        reg = register.register(seg, params=params)
        assert reg.ok, reg.message
        missing = [s for s in ("left_shoulder", "right_shoulder") if s not in reg.joints_world]
        if missing:
            pytest.skip(f"segment/register found no arm for {missing} ({reg.message[:120]})")
        errs[on] = [float(np.linalg.norm(reg.joints_world[s] - body.joints_world[s]))
                    for s in ("left_shoulder", "right_shoulder")]
    assert max(errs[True]) < 0.045, f"default (trunk rule): {errs[True]}, arm-length rule: {errs[False]}"
    # the case is one where the arm-length rule was far off (else this test shows nothing)
    assert min(errs[False]) > 0.06, errs
