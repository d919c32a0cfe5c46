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
    on = register.register(seg)
    off = register.register(seg, params=register.RegisterParams(proximal_fill=False))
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
    # the gate: these fills (45-50 of the nodes) are below the default share
    gated = register.register(seg)
    share = max(gated.info["fill"]["proximal_fill"].values()) / seg.n_nodes
    assert share < register.RegisterParams().proximal_fill_joints_min_share
    assert gated.info["fill"]["proximal_fill_joints"] == {}
    for j, p in off.joints_world.items():
        assert np.allclose(gated.joints_world[j], p)
