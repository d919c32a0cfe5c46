"""Arms hidden in the trunk's segment, recovered from its lateral slabs (``RegisterParams.hidden_arms``).

A hand-built stick human (``conftest.human_chains``' trunk, head and legs) with
both arms hanging against the trunk's sides: the arms' segments are dropped,
so their voxels are unassigned and the label fill gives them to the trunk,
as segmentation leaves them in the trunk's segment on a carve of
``arms_at_sides`` (docs/segment.md, "Contact poses").
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import register
from capture import PART_IDS, EigenbodyError

# the order of human_chains: trunk, head, left arm, right arm, left leg, right leg
_LEFT_ARM, _RIGHT_ARM = 2, 3


def _conftest():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    import conftest

    return conftest


_ON = dict(hidden_arms=True)  # the defaults
_OFF = register.RegisterParams(hidden_arms=False)


def _arms_at_sides(human):
    chains = human("T")
    for i, sgn in ((_LEFT_ARM, -1), (_RIGHT_ARM, 1)):  # -1: left (-x)
        sh = np.array([0.19 * sgn, 0.0, 1.40])
        chains[i] = (np.array([sh, sh + [0, 0, -0.28], sh + [0, 0, -0.54], sh + [0, 0, -0.66]]), 0.045)
    return chains


@pytest.fixture(scope="module")
def hidden():
    c = _conftest()
    seg, truth, _ = c.build_segmentation(_arms_at_sides(c.human_chains), voxel_m=0.03,
                                         drop=(_LEFT_ARM, _RIGHT_ARM))
    # the arms' voxels join the trunk's segment (segment 0), at the trunk's arc position of their height
    arm = np.isin(truth, (_LEFT_ARM, _RIGHT_ARM))
    trunk = seg.segments[0]
    assert np.all(truth[trunk.nodes] == 0)
    site = np.array(seg.site_t, np.float64)
    site[arm] = np.clip(seg.points_world[arm, 2] - 0.95, 0.0, 0.5)
    seg_id = np.array(seg.segment_id)
    seg_id[arm] = 0
    nodes = np.concatenate([trunk.nodes, np.flatnonzero(arm)])
    trunk = dataclasses.replace(trunk, nodes=nodes, site_t=site[nodes])
    seg = dataclasses.replace(seg, segment_id=seg_id, site_t=site, segments=(trunk,) + seg.segments[1:])
    return seg, truth


def test_off_leaves_the_arms_missing_and_in_the_trunk(hidden):
    seg, truth = hidden
    reg = register.register(seg, params=_OFF)
    assert set(reg.missing_parts) == {"left_arm", "right_arm"}
    arm_nodes = np.isin(truth, (_LEFT_ARM, _RIGHT_ARM))
    # the fill gives the hidden arms to the trunk: the situation the recovery is for
    assert np.mean(reg.labels[arm_nodes] == PART_IDS["trunk"]) > 0.9
    assert "recovered" not in reg.message
    assert reg.info["fill"]["hidden_arms"] == {}


@pytest.mark.parametrize("joints", [True, False])
def test_on_recovers_both_arms_from_the_trunks_sides(hidden, joints):
    seg, truth = hidden
    reg = register.register(seg, params=register.RegisterParams(**_ON, hidden_arm_joints=joints))
    # the candidate is unchanged: no chain plays the arms
    assert set(reg.missing_parts) == {"left_arm", "right_arm"}
    assert "arm recovered from the trunk's side: model prior, not a chain" in reg.message
    assert ("model's proportions" in reg.message) == joints and ("joints missing" in reg.message) != joints
    info = reg.info["fill"]["hidden_arms"]
    for name, k in (("left_arm", _LEFT_ARM), ("right_arm", _RIGHT_ARM)):
        assert info[name]["recovered"], info[name]
        lab = reg.labels == PART_IDS[name]
        precision = float(np.mean(truth[lab] == k))
        recall = float(np.mean(lab[truth == k]))
        assert precision > 0.9, (name, precision)
        # the outer half of a model arm's diameter (hidden_arm_width_scale 0.5), down to 0.35 stature
        assert recall > 0.2, (name, recall)
        assert info[name]["nodes"] == int(lab.sum())
    # the trunk keeps its own voxels
    assert np.mean(reg.labels[truth == 0] == PART_IDS["trunk"]) > 0.9
    for side, sgn in (("left", -1.0), ("right", 1.0)):
        if joints:
            sh, el, wr = (reg.joints_world[f"{side}_{j}"] for j in ("shoulder", "elbow", "wrist"))
            assert np.sign(sh[0]) == sgn and abs(sh[0]) > 0.1
            # hanging along the trunk, at the model's proportions: shoulder above elbow above wrist
            assert sh[2] > el[2] > wr[2]
            assert abs(np.linalg.norm(wr - sh) - 0.33 * reg.stature_m) < 1e-6
            assert f"{side}_arm" in reg.skeleton_world
        else:
            assert f"{side}_wrist" not in reg.joints_world
            assert f"{side}_arm" not in reg.skeleton_world


def test_a_trunk_without_arms_at_its_sides_is_left_alone(human):
    """The width gate: the same body with the arms removed (no voxels) recovers nothing."""
    chains = [c for i, c in enumerate(_arms_at_sides(human)) if i not in (_LEFT_ARM, _RIGHT_ARM)]
    seg, _truth, _ = _conftest().build_segmentation(chains, voxel_m=0.03)
    off = register.register(seg, params=_OFF)
    on = register.register(seg, params=register.RegisterParams(**_ON))
    assert set(on.missing_parts) == {"left_arm", "right_arm"}
    assert np.array_equal(off.labels, on.labels)
    info = on.info["fill"]["hidden_arms"]
    assert info and not any(v["recovered"] for v in info.values())
    assert all("no wider" in v["reason"] for v in info.values())


def test_an_open_pose_is_untouched(make_seg, human):
    seg, _truth, _ = make_seg(human("A"), voxel_m=0.03)
    off = register.register(seg, params=_OFF)
    on = register.register(seg, params=register.RegisterParams(**_ON))
    assert off.missing_parts == () and on.missing_parts == ()
    assert np.array_equal(off.labels, on.labels)
    assert on.info["fill"]["hidden_arms"] == {}
    assert off.message == on.message


def test_the_found_arms_side_is_the_reference(human):
    """One arm found (a T-pose arm), no other arm at all, the width gate lowered so that it passes:
    the missing arm is not recovered, since the trunk is no wider at its side than at the other."""
    chains = human("T")
    chains = [c for i, c in enumerate(chains) if i != _LEFT_ARM]
    seg, _truth, _ = _conftest().build_segmentation(chains, voxel_m=0.03)
    off = register.register(seg, params=_OFF)
    p = register.RegisterParams(**_ON, hidden_arm_min_half_width_ratio=0.03)
    on = register.register(seg, params=p)
    # one arm missing (which name the single arm found gets is decide_sides' business)
    assert len(on.missing_parts) == 1 and on.missing_parts[0] in ("left_arm", "right_arm")
    v = on.info["fill"]["hidden_arms"][on.missing_parts[0]]
    assert v["half_width_ratio"] >= p.hidden_arm_min_half_width_ratio, v
    assert not v["recovered"] and "side of the arm found" in v["reason"], v
    assert np.array_equal(off.labels, on.labels)


def test_no_left_axis_no_recovery(hidden):
    seg, _truth = hidden
    p = register.RegisterParams(**_ON)
    reg = register.register(seg, params=p)
    labels, skel, joints, info = register._hidden.recover_hidden_arms(
        seg.points_world, np.full(seg.n_nodes, PART_IDS["trunk"], np.uint8), register.default_body_model(),
        reg.skeleton_world, reg.joints_world, ("left_arm",), None, reg.stature_m, p)
    assert info == {} and np.all(labels == PART_IDS["trunk"])


def test_bad_quantile_is_a_clear_error():
    with pytest.raises(EigenbodyError, match="hidden_arm_edge_quantile"):
        register.RegisterParams(hidden_arm_edge_quantile=1.5)
