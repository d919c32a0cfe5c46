"""An arm raised onto the head, recovered from the head's side (``RegisterParams.raised_arms``).

A hand-built stick human (``conftest.human_chains``) whose right arm goes up
from the shoulder, past the side of the head, to a hand on top of the head:
its segment is dropped and its voxels join the head's segment, as
segmentation leaves them in the head's piece of the Type 2 remainder on a
carve of ``hand_on_head`` (docs/segment.md, "hand_on_head: diagnosis").
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import register
from capture import PART_IDS

# the order of human_chains: trunk, head, left arm, right arm, left leg, right leg
_HEAD, _LEFT_ARM, _RIGHT_ARM = 1, 2, 3

_OFF = register.RegisterParams(raised_arms=False)
_ON = register.RegisterParams()  # the defaults


def _conftest():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    import conftest

    return conftest


def _raised(sgn):
    """The arm of side ``sgn`` (-1 left, +1 right): up past the head to a hand on its top."""
    sh = np.array([0.19 * sgn, 0.0, 1.40])
    return (np.array([sh, [0.30 * sgn, 0.0, 1.68], [0.12 * sgn, 0.0, 1.78], [0.05 * sgn, 0.0, 1.78]]), 0.045)


def _into_head(seg, truth, chain):
    """The dropped chain's voxels join the head's segment (segment 1: trunk 0, head 1 come first)."""
    head = seg.segments[1]
    assert np.all(truth[head.nodes] == _HEAD)
    arm = truth == chain
    site = np.array(seg.site_t, np.float64)
    site[arm] = np.clip(seg.points_world[arm, 2] - 1.50, 0.0, 0.28)
    seg_id = np.array(seg.segment_id)
    seg_id[arm] = 1
    nodes = np.concatenate([head.nodes, np.flatnonzero(arm)])
    head = dataclasses.replace(head, nodes=nodes, site_t=site[nodes])
    segs = list(seg.segments)
    segs[1] = head
    return dataclasses.replace(seg, segment_id=seg_id, site_t=site, segments=tuple(segs))


@pytest.fixture(scope="module")
def on_head():
    c = _conftest()
    chains = c.human_chains("T")
    chains[_RIGHT_ARM] = _raised(1)
    seg, truth, _ = c.build_segmentation(chains, voxel_m=0.03, drop=(_RIGHT_ARM,))
    return _into_head(seg, truth, _RIGHT_ARM), truth


def test_off_leaves_the_raised_arm_missing_and_in_the_head(on_head):
    seg, truth = on_head
    reg = register.register(seg, params=_OFF)
    assert reg.missing_parts == ("right_arm",)
    # the situation the recovery is for: the arm's voxels are the head's
    assert np.mean(reg.labels[truth == _RIGHT_ARM] == PART_IDS["head"]) > 0.7
    assert "head's side" not in reg.message
    assert reg.info["fill"]["raised_arms"] == {}


def test_on_recovers_the_arm_from_the_heads_side(on_head):
    seg, truth = on_head
    off = register.register(seg, params=_OFF)
    reg = register.register(seg, params=_ON)
    # the candidate is unchanged: no chain plays the arm, and it says so
    assert reg.missing_parts == ("right_arm",)
    assert reg.best.assignment == off.best.assignment
    assert "arm recovered from the head's side (raised onto the head): model prior, not a chain" in reg.message
    assert "labels only, its joints missing" in reg.message
    v = reg.info["fill"]["raised_arms"]["right_arm"]
    assert v["recovered"], v
    assert v["width_ratio"] >= _ON.raised_arm_min_width_ratio
    lab = reg.labels == PART_IDS["right_arm"]
    assert v["nodes"] == int(lab.sum())
    assert float(np.mean(truth[lab] == _RIGHT_ARM)) > 0.95
    assert float(np.mean(lab[truth == _RIGHT_ARM])) > 0.3
    # the head keeps its own voxels; only head-labelled nodes change
    assert np.mean(reg.labels[truth == _HEAD] == PART_IDS["head"]) > 0.95
    changed = reg.labels != off.labels
    assert changed.any() and np.all(off.labels[changed] == PART_IDS["head"])
    # labels only: no skeleton and no joints for the arm
    assert "right_arm" not in reg.skeleton_world
    assert not any(k.startswith("right_") and k.split("_", 1)[1] in ("shoulder", "elbow", "wrist")
                   for k in set(reg.joints_world) - set(off.joints_world))
    assert {k: tuple(v) for k, v in reg.joints_world.items()} == \
        {k: tuple(v) for k, v in off.joints_world.items()}


def test_a_head_without_an_arm_beside_it_is_left_alone(human):
    """The width gate: the same body with the raised arm removed (no voxels) recovers nothing."""
    chains = [c for i, c in enumerate(human("T")) if i != _RIGHT_ARM]
    seg, _truth, _ = _conftest().build_segmentation(chains, voxel_m=0.03)
    off = register.register(seg, params=_OFF)
    on = register.register(seg, params=_ON)
    assert len(on.missing_parts) == 1
    v = on.info["fill"]["raised_arms"][on.missing_parts[0]]
    assert not v["recovered"] and v["reason"] == "head no wider than a head", v
    assert v["width_ratio"] < _ON.raised_arm_min_width_ratio
    assert np.array_equal(off.labels, on.labels)
    assert off.message == on.message


def test_the_arm_on_the_other_side_is_not_taken(human):
    """Side gate: the left arm is raised onto the head (its voxels in the head's segment) and the
    right arm has no voxels at all. The left arm is recovered; the right is not, since the head is
    wide towards the left only."""
    c = _conftest()
    chains = human("T")
    chains[_LEFT_ARM] = _raised(-1)
    chains = chains[:_RIGHT_ARM] + chains[_RIGHT_ARM + 1:]
    seg, truth, _ = c.build_segmentation(chains, voxel_m=0.03, drop=(_LEFT_ARM,))
    seg = _into_head(seg, truth, _LEFT_ARM)
    reg = register.register(seg, params=_ON)
    assert set(reg.missing_parts) == {"left_arm", "right_arm"}
    info = reg.info["fill"]["raised_arms"]
    assert info["left_arm"]["recovered"], info
    assert not info["right_arm"]["recovered"], info
    assert not np.any(reg.labels == PART_IDS["right_arm"])
    lab = reg.labels == PART_IDS["left_arm"]
    assert float(np.mean(truth[lab] == _LEFT_ARM)) > 0.95
    # the right arm tried alone, on the labels before any recovery (the head still holds the left
    # arm, so the width gate passes): the side gate refuses it
    off = register.register(seg, params=_OFF)
    labels, alone = register._raised.recover_raised_arms(
        seg.points_world, off.labels, register.default_body_model(), off.skeleton_world,
        off.joints_world, ("right_arm",), np.asarray(off.info["axes"]["left"]), off.stature_m, _ON)
    v = alone["right_arm"]
    assert v["width_ratio"] >= _ON.raised_arm_min_width_ratio, v
    assert not v["recovered"] and v["reason"] == "head wider on the side away from the arm", v
    assert np.array_equal(labels, off.labels)


def test_an_open_pose_is_untouched(make_seg, human):
    seg, _truth, _ = make_seg(human("A"), voxel_m=0.03)
    off = register.register(seg, params=_OFF)
    on = register.register(seg, params=_ON)
    assert off.missing_parts == () and on.missing_parts == ()
    assert np.array_equal(off.labels, on.labels)
    assert on.info["fill"]["raised_arms"] == {}
    assert off.message == on.message


def test_no_left_axis_no_recovery(on_head):
    seg, _truth = on_head
    reg = register.register(seg, params=_ON)
    labels, info = register._raised.recover_raised_arms(
        seg.points_world, np.full(seg.n_nodes, PART_IDS["head"], np.uint8), register.default_body_model(),
        reg.skeleton_world, reg.joints_world, ("right_arm",), None, reg.stature_m, _ON)
    assert info == {} and np.all(labels == PART_IDS["head"])
