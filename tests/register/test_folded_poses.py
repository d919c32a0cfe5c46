"""Folded poses: the thighs inside the trunk's segment (RegisterParams.proximal_fill).

Sitting and crouching, the thighs lie against the belly and segmentation
leaves only the shins (with the feet) for the legs; the thighs' voxels are the
trunk's. A stick figure crouching, its thigh chains dropped (their voxels
unassigned, then filled from the nearest chain, mostly the trunk), stands in
for that.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import register
from capture import EigenbodyError


def _crouching(human):
    """Trunk, head, arms (A pose) lowered so that the pelvis is at 0.45 m; per leg (left,
    then right) a thigh forward from the hip to the knee and a shin down to the floor with
    the foot forward. Chains 4 and 6 are the thighs."""
    ch = [(poly + [0, 0, -0.50], r) for poly, r in human("A")[:4]]
    for sgn in (-1, 1):
        hip, knee = np.array([0.10 * sgn, 0.0, 0.45]), np.array([0.11 * sgn, 0.40, 0.47])
        ankle, toe = np.array([0.11 * sgn, 0.36, 0.09]), np.array([0.11 * sgn, 0.53, 0.05])
        ch.append((np.array([hip, knee]), 0.075))
        ch.append((np.array([knee, ankle, toe]), 0.055))
    return ch


# the shins' proximal ends (the knees) meet the trunk's segment, which holds the thighs
_KNEES = ((4, 0, 0, 0, 0.9), (5, 0, 0, 0, 0.9))


def _leg_share(reg, truth, chain):
    """Share of the truth chain's nodes labelled as either leg."""
    ids = register.HUMAN.label_ids
    m = truth == chain
    lab = reg.labels[m]
    return float(np.isin(lab, [ids["left_leg"], ids["right_leg"]]).mean())


def test_thighs_in_the_trunk_go_to_the_shins_legs(make_seg, human):
    seg, truth, _pieces = make_seg(_crouching(human), link_m=0.25, drop=(4, 6), extra_links=_KNEES)
    assert len(seg.segments) == 6
    # the fill alone (its joint rule, proximal_fill_joints, is tested below)
    on = register.register(seg, params=register.RegisterParams(proximal_fill_joints=False))
    off = register.register(seg, params=register.RegisterParams(proximal_fill=False,
                                                                proximal_fill_joints=False))
    for reg in (on, off):
        legs = {reg.best.terms["parts"][n]["segments"][0] for n in ("left_leg", "right_leg")}
        assert legs == {4, 5}, reg.message  # the shins play the legs
        assert reg.best.terms["parts"]["left_leg"]["z_length"] < -2.0
    assert "folded limbs" in on.message and "folded limbs" not in off.message
    filled = on.info["fill"]["proximal_fill"]
    assert set(filled) == {"left_leg", "right_leg"} and min(filled.values()) > 0
    for thigh in (4, 6):
        before, after = _leg_share(off, truth, thigh), _leg_share(on, truth, thigh)
        assert after > 0.5 and after > before + 0.1, (thigh, before, after)
    # the trunk's own voxels stay the trunk's (the ball around the knee stays in the thigh)
    trunk = truth == 0
    assert (on.labels[trunk] == register.HUMAN.label_ids["trunk"]).mean() > 0.9
    # skeleton and joints are not touched
    for j, p in off.joints_world.items():
        assert np.allclose(on.joints_world[j], p)


def test_complete_legs_are_left_alone(make_seg, human):
    """Standing: the legs' chains reach the crotch (z_length near 0), nothing is filled."""
    seg, _truth, _pieces = make_seg(human("A"), link_m=0.25)
    on = register.register(seg)
    off = register.register(seg, params=register.RegisterParams(proximal_fill=False))
    assert on.info["fill"]["proximal_fill"] == {}
    assert np.array_equal(on.labels, off.labels)


def test_the_thickness_gate(make_seg, human):
    """A leg thicker than ``proximal_fill_max_z_thickness`` allows (a piece of the trunk
    taken for a leg) is not given the trunk's voxels: with the gate at 0, of the two shins
    (z_thickness -0.25 and +0.18) only the thinner one is filled."""
    seg, _truth, _pieces = make_seg(_crouching(human), link_m=0.25, drop=(4, 6), extra_links=_KNEES)
    reg = register.register(seg, params=register.RegisterParams(proximal_fill_max_z_thickness=0.0))
    zt = {n: reg.best.terms["parts"][n]["z_thickness"] for n in ("left_leg", "right_leg")}
    thin = {n for n, z in zt.items() if z <= 0.0}
    assert len(thin) == 1, zt
    assert set(reg.info["fill"]["proximal_fill"]) == thin


def test_proximal_fill_ratio_is_checked():
    d = json.loads(register.builtin_model_path("human").read_text())
    legs = [p for p in d["parts"] if p["name"].endswith("_leg")]
    assert all(p["proximal_fill_ratio"] == 0.15 for p in legs)
    assert register.HUMAN.parts[0].proximal_fill_ratio is None
    bad = json.loads(json.dumps(d))
    bad["parts"][0]["proximal_fill_ratio"] = 0.1
    with pytest.raises(EigenbodyError, match="root has no 'proximal_fill_ratio'"):
        register.body_model_from_dict(bad, "bad")
    bad = json.loads(json.dumps(d))
    legs = [p for p in bad["parts"] if p["name"] == "left_leg"]
    legs[0]["proximal_fill_ratio"] = -1
    with pytest.raises(EigenbodyError, match="proximal_fill_ratio must be a number > 0"):
        register.body_model_from_dict(bad, "bad")


def test_folded_legs_get_their_hips_and_knees_from_the_fill(make_seg, human):
    """``proximal_fill_joints``: with the thighs in the trunk's segment the legs' chains are
    the shins, whose proximal ends (the knees) the joint rules took for the hips; from the
    filled thighs the hips come back to the pelvis, the knees stay at the knees, and the
    legs' skeleton curves start at the hips. (The stick figure's thin thighs give the legs
    less than ``proximal_fill_joints_min_share`` of the nodes: the rule is run with the
    share at 0, and the default's gate is checked at the end.)"""
    seg, _truth, _pieces = make_seg(_crouching(human), link_m=0.25, drop=(4, 6), extra_links=_KNEES)
    on = register.register(seg, params=register.RegisterParams(proximal_fill_joints_min_share=0.0))
    off = register.register(seg, params=register.RegisterParams(proximal_fill_joints=False))
    assert set(on.info["fill"]["proximal_fill_joints"]) == {"left_leg", "right_leg"}, on.message
    assert off.info["fill"]["proximal_fill_joints"] == {}
    assert "hip and knee from the fill" in on.message
    assert np.array_equal(on.labels, off.labels)  # labels are the fill's, unchanged
    for side in ("left", "right"):
        # the side the registration named, matched to the stick figure's (x: left -, right +)
        sgn = 1 if on.joints_world[f"{side}_ankle"][0] > 0 else -1
        hip, knee = np.array([0.10 * sgn, 0.0, 0.45]), np.array([0.11 * sgn, 0.40, 0.47])
        err = {name: (np.linalg.norm(on.joints_world[f"{side}_{name}"] - p),
                      np.linalg.norm(off.joints_world[f"{side}_{name}"] - p))
               for name, p in (("hip", hip), ("knee", knee))}
        assert err["hip"][0] < 0.12 and err["hip"][1] > 0.25, err  # off: at the knee
        assert err["knee"][0] < 0.10, err
        assert np.linalg.norm(on.skeleton_world[f"{side}_leg"][0] - on.joints_world[f"{side}_hip"]) < 1e-9
    assert np.allclose(on.joints_world["pelvis"],
                       (on.joints_world["left_hip"] + on.joints_world["right_hip"]) / 2)
    # the defaults: no share gate, and these fills reach up the thighs (the reach gate passes)
    assert register.RegisterParams().proximal_fill_joints_min_share == 0.0
    dflt = register.register(seg)
    assert set(dflt.info["fill"]["proximal_fill_joints"]) == {"left_leg", "right_leg"}
    for j, p in on.joints_world.items():
        assert np.allclose(dflt.joints_world[j], p)
    # a share gate above these fills (45-50 of the nodes) leaves the joints alone
    share = max(dflt.info["fill"]["proximal_fill"].values()) / seg.n_nodes
    gated = register.register(seg, params=register.RegisterParams(
        proximal_fill_joints_min_share=share + 0.01))
    assert gated.info["fill"]["proximal_fill_joints"] == {}
    for j, p in off.joints_world.items():
        assert np.allclose(gated.joints_world[j], p)


def _folded_leg(ring: bool):
    """A left shin chain (knee (0, 0.4, 0.5) down to the ankle, the foot forward) and the
    points of a fill: along the thigh to a hip at (0.1, 0, 0.45), or (``ring``) only
    around the knee, within 0.1 m (a sitting leg's fill: its thigh stays in the trunk)."""
    rng = np.random.default_rng(0)
    knee, ankle, toe = np.array([0.0, 0.4, 0.5]), np.array([0.0, 0.4, 0.09]), np.array([0.0, 0.55, 0.05])
    t = np.linspace(0, 1, 30)[:, None]
    curve = np.vstack([knee + t * (ankle - knee), ankle + t[1:] * (toe - ankle)])
    joints = {"left_ankle": ankle, "left_hip": knee.copy(), "left_knee": knee + [0, 0, -0.1]}
    if ring:
        pts = knee + rng.uniform(-0.1, 0.1, (60, 3)) * [1, 1, 0.5]
    else:
        pts = knee + rng.uniform(0, 1, (60, 1)) * (np.array([0.1, 0.0, 0.45]) - knee)
        pts = pts + rng.normal(0, 0.02, pts.shape)
    return {"left_leg": curve}, joints, {"left_leg": pts}


def test_a_fill_that_only_rings_the_knee_leaves_the_joints_alone():
    """``proximal_fill_joints_min_reach``: sitting (sit s3), the fill covers the knee and
    the shin's top, not the thigh; towards those points the hip went to the shin's side. A
    fill along the thigh gets the hip near the truth; a ring round the knee is left alone
    under the default, and at reach 0 its hip lands on the far side of the knee."""
    from register._joints import folded_limb_joints

    stature = 1.7
    hip_truth = np.array([0.1, 0.0, 0.45])
    for ring in (False, True):
        skel, joints, pts = _folded_leg(ring)
        res = {reach: folded_limb_joints(register.HUMAN, skel, joints, pts, {"left_leg": 60}, 300,
                                         stature, register.RegisterParams(
                                             proximal_fill_joints_min_reach=reach))
               for reach in (register.RegisterParams().proximal_fill_joints_min_reach, 0.0)}
        for reach, (_sk, jo, info) in res.items():
            if ring and reach > 0:
                assert info == {}
                for j, p in joints.items():
                    assert np.allclose(jo[j], p)
            else:
                assert set(info) == {"left_leg"}
                assert np.linalg.norm(jo["left_knee"] - [0.0, 0.4, 0.5]) < 0.02
                err = np.linalg.norm(jo["left_hip"] - hip_truth)
                assert (err > 0.3) if ring else (err < 0.06), (ring, reach, jo["left_hip"])


def test_a_sitting_legs_hip_comes_from_the_root_curve():
    """``proximal_fill_joints_root_thigh``: sitting (sit s1, sit s3), the fill rings the knee
    and the thigh is the first stretch of the root's skeleton curve, which starts at the knee.
    The hip goes a thigh (0.47 * 0.46 * stature) along that curve from the knee, then the
    lateral step; without the field (or where no end of the root's curve is near the knee)
    the leg keeps its joints."""
    from register._joints import folded_limb_joints

    stature, left = 1.7, np.array([1.0, 0.0, 0.0])
    hip_truth = np.array([0.1, 0.0, 0.45])
    skel, joints, pts = _folded_leg(ring=True)
    t = np.linspace(0, 1, 40)[:, None]
    sitting = np.vstack([[0.0, 0.38, 0.5] + t * ([0.0, 0.0, 0.45] - np.array([0.0, 0.38, 0.5])),
                         [0.0, 0.0, 0.45] + t[1:] * [0.0, 0.0, 0.55]])  # knee -> pelvis -> neck
    standing = np.array([0.0, 0.0, 0.9]) + t * [0.0, 0.0, 0.55]  # pelvis far above the knee
    res = {}
    for name, root in (("sitting", sitting), ("standing", standing)):
        for on in (True, False):
            res[name, on] = folded_limb_joints(
                register.HUMAN, {**skel, "trunk": root}, joints, pts, {"left_leg": 60}, 300, stature,
                register.RegisterParams(proximal_fill_joints_root_thigh=on), left_axis=left)
    assert register.RegisterParams().proximal_fill_joints_root_thigh
    _sk, jo, info = res["sitting", True]
    assert info["left_leg"]["hip_from"] == "root_curve"
    assert np.linalg.norm(jo["left_knee"] - [0.0, 0.4, 0.5]) < 0.02
    assert np.linalg.norm(jo["left_hip"] - hip_truth) < 0.06, jo["left_hip"]
    assert np.linalg.norm(_sk["left_leg"][0] - jo["left_hip"]) < 1e-9
    for key in (("sitting", False), ("standing", True), ("standing", False)):
        _sk, jo, info = res[key]
        assert info == {}, key
        assert np.linalg.norm(jo["left_hip"] - hip_truth) > 0.3  # at the shin's top
