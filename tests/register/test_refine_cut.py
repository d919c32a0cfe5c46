"""The arms' caps in the junction label refinement (``PartSpec.junction_keep_behind_radii``).

``register._refine`` gives a part's own voxels behind the plane across its bone
at the proximal joint to the root. The upper arm ends in a rounded cap around
the shoulder joint (synth: a sphere of the shoulder's radius), so with the
shoulder placed where it is (``RegisterParams.trunk_joints``) that plane cut the
cap off and handed it to the trunk; the human arms keep their own voxels up to
``junction_keep_behind_radii`` tube radii behind the joint.
"""

import dataclasses

import numpy as np
import pytest

import register
import synth
from capture import PART_IDS, EigenbodyError
from register._refine import refine_junction_labels

ARMS = (PART_IDS["left_arm"], PART_IDS["right_arm"])


def _without_keep(model):
    return dataclasses.replace(model, parts=tuple(
        dataclasses.replace(p, junction_keep_behind_radii=None) for p in model.parts))


def test_human_arms_keep_their_cap_and_legs_do_not():
    m = register.default_body_model()
    keep = {p.name: p.junction_keep_behind_radii for p in m.parts}
    assert keep["left_arm"] == keep["right_arm"] == 1.5
    assert keep["trunk"] is None and keep["head"] is None
    assert keep["left_leg"] is None and keep["right_leg"] is None
    assert register.RegisterParams().trunk_joints


def test_keep_behind_field_is_checked():
    m = register.default_body_model()
    with pytest.raises(EigenbodyError, match="root"):
        dataclasses.replace(m, parts=(dataclasses.replace(m.parts[0], junction_keep_behind_radii=1.0),)
                            + m.parts[1:])
    arm = next(i for i, p in enumerate(m.parts) if p.name == "left_arm")
    parts = list(m.parts)
    parts[arm] = dataclasses.replace(parts[arm], junction_keep_behind_radii=-1.0)
    with pytest.raises(EigenbodyError, match="junction_keep_behind_radii"):
        dataclasses.replace(m, parts=tuple(parts))
    # the JSON field is read, absent = None
    import json

    d = json.loads(register.builtin_model_path("human").read_text())
    d["parts"][arm]["junction_keep_behind_radii"] = 0.75
    del d["parts"][arm + 1]["junction_keep_behind_radii"]
    got = register.body_model_from_dict(d)
    assert got.part("left_arm").junction_keep_behind_radii == 0.75
    assert got.part("right_arm").junction_keep_behind_radii is None


def _trunk_and_arm(voxel_m=0.01):
    """A box trunk and a horizontal capsule arm (radius 4.5 cm) whose cap lies behind the joint.

    Returns points (n, 3), node indices (n, 3), fill labels (the arm's own voxels,
    its cap included, are the arm's), truth (capsule = arm), the arm's skeleton
    curve and the shoulder joint.
    """
    r = 0.045
    joint = np.array([0.20, 0.0, 1.42])
    hand = np.array([0.70, 0.0, 1.42])
    lo = np.array([-0.16, -0.11, 0.95])
    hi = np.array([0.76, 0.11, 1.55])
    n = np.rint((hi - lo) / voxel_m).astype(int) + 1
    idx = np.stack(np.meshgrid(*[np.arange(k) for k in n], indexing="ij"), axis=-1).reshape(-1, 3)
    pts = lo + voxel_m * idx
    box = np.all((pts >= [-0.15, -0.10, 1.0]) & (pts <= [0.17, 0.10, 1.5]), axis=1)
    u = np.clip((pts - joint) @ (hand - joint) / np.sum((hand - joint) ** 2), 0.0, 1.0)
    capsule = np.linalg.norm(pts - (joint + u[:, None] * (hand - joint)), axis=1) <= r
    keep = box | capsule
    pts, idx, capsule = pts[keep], idx[keep], capsule[keep]
    truth = np.where(capsule, PART_IDS["left_arm"], PART_IDS["trunk"]).astype(np.uint8)
    fill = truth.copy()
    # the arm's chain also grew 8-14 cm behind the joint into the trunk (3-5 radii): not its cap
    grown = (np.linalg.norm(pts[:, 1:] - joint[1:], axis=1) <= 0.03) & (pts[:, 0] >= 0.06) \
        & (pts[:, 0] <= 0.12)
    fill[grown] = PART_IDS["left_arm"]
    curve = joint + np.linspace(0.05, 1.0, 12)[:, None] * (hand - joint)
    return pts, idx, fill, truth, grown, curve, joint


@pytest.mark.parametrize("depth_test", [True, False])
def test_cap_behind_the_joint_stays_the_arms(depth_test):
    pts, idx, fill, truth, grown, curve, joint = _trunk_and_arm()
    model = register.default_body_model()
    params = register.RegisterParams(junction_depth_test=depth_test)
    behind = (truth == PART_IDS["left_arm"]) & (pts[:, 0] < joint[0] - 0.005)  # the cap
    assert behind.sum() > 100
    ni, sp = (idx, 0.01) if depth_test else (None, 0.0)
    got = {}
    for name, m in (("keep", model), ("plane", _without_keep(model))):
        lab, info = refine_junction_labels(pts, fill, m, {"left_arm": curve},
                                           {"left_shoulder": joint}, 1.75, params, ni, sp)
        assert info["radius_m"]["left_arm"] < 0.05, info
        got[name] = lab
    # with the plane alone the cap went to the trunk; with the keep it stays the arm's
    assert np.mean(got["plane"][behind] == PART_IDS["trunk"]) > 0.9
    assert np.mean(got["keep"][behind] == PART_IDS["left_arm"]) > 0.98
    # voxels of the arm's chain further behind than the keep (grown into the trunk) go back
    assert np.all(got["keep"][grown] == PART_IDS["trunk"])
    assert np.mean(got["keep"] == truth) > np.mean(got["plane"] == truth)
    assert np.mean(got["keep"] == truth) > 0.999


# the oracle frames where the plane through the trunk rule's shoulder cut the arms' caps off
# (measured, truth segmentation at 3 cm: arms' label accuracy with the keep 1.000 / 0.989,
# with the plane alone 0.921 / 0.876; whole body 0.978 / 0.981 against 0.969 / 0.968)
@pytest.mark.parametrize("pose,heading", [("star", 130.0), ("run", 130.0)])
def test_oracle_arms_keep_their_caps_with_the_trunk_shoulder(oracle_seg, pose, heading):
    body = synth.pose_body(synth.default_subject(), pose, (0.0, 0.0, 0.0), heading)
    seg, _o, _occ, tl, _pieces = oracle_seg(body, 0.03)
    arm = np.isin(tl, ARMS)
    acc = {}
    for name, m in (("keep", register.default_body_model()),
                    ("plane", _without_keep(register.default_body_model()))):
        reg = register.register(seg, m)
        assert reg.ok, reg.message
        for s in ("left_shoulder", "right_shoulder"):
            assert np.linalg.norm(reg.joints_world[s] - body.joints_world[s]) < 0.04, (name, s)
        acc[name] = (float(np.mean(reg.labels[arm] == tl[arm])), float(np.mean(reg.labels == tl)))
    assert acc["keep"][0] > 0.98 and acc["keep"][1] > 0.975, acc
    assert acc["plane"][0] < 0.95, acc  # the case shows the cut (else this test shows nothing)
