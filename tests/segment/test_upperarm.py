"""The pressed upper arm given back to its arm chain (``upper_arm_claim``, segment/_upperarm.py, on)."""

import numpy as np
import scipy.sparse as sp

from segment import SegmentParams, build_graph, segment_nodes
from segment._segment import _node_depth
from segment._upperarm import claim_pressed_upper_arms

OFF = SegmentParams(upper_arm_claim=False)
ARMS = (3, 4)


def _pressed_tube(gap: float):
    """A tube (radius 2.6, along +z, 0 <= z <= 45) beside a block (x <= 0, |y| <= 10, 14 <= z <= 45) whose axis
    lies ``gap`` node spacings from the block's face (1.0: pressed into it; 4.0: apart). The chain (segment 0)
    holds the tube where it is outside the block (x >= 1 along the block); the block is segment 1, the trunk.
    Returns (node_index, segid, site, truth_tube): the tube's nodes by synth's rule, the solid a node lies
    deepest in (tube: radius - distance from the axis + 0.5 for the voxel centre; block: distance to its faces)."""
    g = np.stack(np.meshgrid(np.arange(-16, 10), np.arange(-12, 13), np.arange(0, 46), indexing="ij"), -1)
    g = g.reshape(-1, 3)
    perp = np.hypot(g[:, 0] - gap, g[:, 1])
    tube = perp <= 2.6
    block = (g[:, 0] <= 0) & (g[:, 0] >= -14) & (np.abs(g[:, 1]) <= 10) & (g[:, 2] >= 14)
    keep = tube | block
    idx = g[keep].astype(np.int64)
    tube, block, perp = tube[keep], block[keep], perp[keep]
    block_depth = np.minimum.reduce([idx[:, 0] + 15, 1 - idx[:, 0], 11 - np.abs(idx[:, 1]), idx[:, 2] - 13,
                                     46 - idx[:, 2]]).astype(float)
    truth = tube & (~block | (2.6 - perp + 0.5 > block_depth))
    segid = np.where(tube & (~block | (idx[:, 0] >= 1)), 0, 1).astype(np.int64)
    site = np.where(segid == 0, idx[:, 2].astype(float), 0.0)
    return idx, segid, site, truth


def _claim(idx, segid, site, p=None):
    W = sp.csr_matrix(build_graph(idx, 26))
    return claim_pressed_upper_arms(idx, W, segid, site, [1, 1], 1, _node_depth(idx),
                                    SegmentParams() if p is None else p)


def test_a_tube_pressed_into_a_block_takes_its_rind_back():
    idx, segid, site, truth = _pressed_tube(gap=1.0)
    before = segid.copy()
    rind = truth & (before == 1)  # 98 tube nodes the block holds
    out = _claim(idx, segid, site)
    gained = (before == 1) & (segid == 0)
    assert out[0]["gained"] == int(gained.sum()) > 0, out
    # most of the rind comes back, and what comes back is mostly the tube's (85 of 99: the rest lie at the
    # block's top edge, where both solids are one or two nodes deep)
    assert np.sum(gained & truth) >= 0.8 * rind.sum(), (int(rind.sum()), int(np.sum(gained & truth)))
    assert np.sum(gained & truth) >= 0.8 * gained.sum(), (int(gained.sum()), int(np.sum(gained & truth)))
    # the fitted axis moved towards the block (the chain's own axis lies off-centre, outwards)
    assert 0.5 < out[0]["shift"] < out[0]["radius"] and out[0]["tilt_deg"] < 2.0, out
    # claimed nodes take site values of the chain's nodes they were reached from
    assert np.all(np.isin(site[gained], site[before == 0]))
    # off: nothing moves
    segid2, site2 = before.copy(), np.where(before == 0, idx[:, 2].astype(float), 0.0)
    _claim(idx, segid2, site2, SegmentParams(upper_arm_min_contact=1.0))
    assert np.array_equal(segid2, before)


def test_a_tube_apart_from_the_block_is_left_alone():
    # the same tube 4 spacings off the block's face: it touches the block nowhere along its length (contact 0)
    idx, segid, site, _ = _pressed_tube(gap=4.0)
    before = segid.copy()
    out = _claim(idx, segid, site)
    assert np.array_equal(segid, before)
    assert all(r["gained"] == 0 and r["why"] for r in out), out


def _trunk_and_arms(seg, lab):
    """(trunk chain purity, its size, arm chains' purities, arm voxels in the trunk chain)."""
    chains = [(np.bincount(lab[s.nodes], minlength=7), s) for s in seg.segments]
    trunk = max((cs for cs in chains if cs[0].argmax() == 1), key=lambda cs: cs[1].nodes.size)
    arms = [c.max() / c.sum() for c, _ in chains if c.argmax() in ARMS]
    return trunk[0][1] / trunk[0].sum(), trunk[0].sum(), arms, int(trunk[0][3] + trunk[0][4])


def test_walk_pressed_upper_arms_go_back_to_their_chains(shapes):
    # random_subject(1), walk: 123 + 135 arm voxels lie in the trunk chain without the rule (trunk 0.913)
    _, _, lab = shapes.synth_body("walk", 0.02, 1)
    t_off, _, arms_off, in_off = _trunk_and_arms(shapes.segment_body("walk", 0.02, 1, OFF), lab)
    seg = shapes.segment_body("walk", 0.02, 1)
    t_on, _, arms_on, in_on = _trunk_and_arms(seg, lab)
    assert len(arms_on) == 2 and min(arms_on) >= 0.95, arms_on
    assert t_off < 0.92 and t_on >= 0.935, (t_off, t_on)
    assert in_on <= in_off - 120, (in_off, in_on)
    assert sum(r["gained"] for r in seg.info["upper_arm_claim"]) >= 120
    assert min(arms_off) >= 0.95  # the arms were pure before too: the rule adds arm voxels, not trunk ones


def test_default_walk_trunk_rises_to_the_issues_purity_of_its_arms(shapes):
    _, _, lab = shapes.synth_body("walk", 0.02, None)
    t_off, _, _, in_off = _trunk_and_arms(shapes.segment_body("walk", 0.02, None, OFF), lab)
    t_on, _, arms, in_on = _trunk_and_arms(shapes.segment_body("walk", 0.02, None), lab)
    assert t_off < 0.935 and t_on >= 0.945, (t_off, t_on)
    assert min(arms) >= 0.95 and in_on <= in_off - 70, (arms, in_off, in_on)


def test_core_is_the_segmentation_without_the_rule(shapes):
    # the rule runs with the junction re-decision: register fits Segmentation.core, which it leaves alone
    on, off = shapes.segment_body("walk", 0.02, 1), shapes.segment_body("walk", 0.02, 1, OFF)
    assert on.core is not None and off.core is not None
    assert np.array_equal(on.core.segment_id, off.core.segment_id)
    assert not np.array_equal(on.segment_id, off.segment_id)


def test_t_pose_is_unchanged(shapes):
    on, off = shapes.segment_body("t_pose", 0.02, None), shapes.segment_body("t_pose", 0.02, None, OFF)
    assert np.array_equal(on.segment_id, off.segment_id)
    assert all(r["gained"] == 0 for r in on.info["upper_arm_claim"]), on.info["upper_arm_claim"]


def test_arms_pressed_along_their_whole_length_are_left_alone(shapes):
    # arms_at_sides: no free stretch to measure the arm on (free-stretch contact 0.92); without that gate the
    # arm chains took trunk and thigh voxels, 0.98 -> 0.91
    on, off = shapes.segment_body("arms_at_sides", 0.02, None), shapes.segment_body("arms_at_sides", 0.02, None, OFF)
    assert np.array_equal(on.segment_id, off.segment_id)
    assert any(r["why"] == "no free stretch" for r in on.info["upper_arm_claim"]), on.info["upper_arm_claim"]
    loose = segment_nodes(*shapes.synth_body("arms_at_sides", 0.02, None)[:2], SegmentParams(upper_arm_max_free_contact=1.0))
    assert not np.array_equal(loose.segment_id, off.segment_id)  # the gate is what leaves it alone


def test_2d_input_is_untouched(shapes):
    idx, _ = shapes.paper_2d_example()
    seg = segment_nodes(idx, idx.astype(float))
    assert not seg.info.get("upper_arm_claim")


def test_run_and_walk_s3_trunks_reach_the_issues_purity(shapes):
    # the two _TRUNK_SHORT cases the rule lifts to the issue's 0.95 (without it: 0.922 and 0.904)
    for pose, subject in (("run", None), ("walk", 3)):
        _, _, lab = shapes.synth_body(pose, 0.02, subject)
        t_off, _, _, _ = _trunk_and_arms(shapes.segment_body(pose, 0.02, subject, OFF), lab)
        t_on, _, arms, _ = _trunk_and_arms(shapes.segment_body(pose, 0.02, subject), lab)
        assert t_off < 0.93 and t_on >= 0.95 and len(arms) == 2 and min(arms) >= 0.95, (pose, t_off, t_on, arms)
