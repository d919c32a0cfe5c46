"""The arm chains' ends at the shoulder: departure U (``shoulder_trim``, segment/_shoulder.py, on) and M's longer
retry (``extend_retry_longer``, off by default) and its Type 2 chains (``extend_type2_chains``, off by default)."""

import numpy as np
import scipy.sparse as sp

from segment import SegmentParams, build_graph, segment_nodes
from segment._segment import _node_depth
from segment._shoulder import trim_to_tube

NO_TRIM = SegmentParams(shoulder_trim=False)


def _tube_with_cap(stub: bool):
    """A tube (radius 2.3, 21 nodes a layer as an arm at 2 cm, along +z, 0 <= z <= 30) entering a block (30 < z
    <= 43), with or without a stub beside its end (x 4-5, |y| <= 1, z 29-30: 12 nodes outside the tube, as a
    shoulder's top). The chain holds the tube (and the stub); the block is free.
    Returns (node_index, segid, site, in_stub)."""
    g = np.stack(np.meshgrid(np.arange(-12, 13), np.arange(-12, 13), np.arange(0, 44), indexing="ij"), -1)
    g = g.reshape(-1, 3)
    tube = (np.hypot(g[:, 0], g[:, 1]) <= 2.3) & (g[:, 2] <= 30)
    in_stub = stub & (g[:, 0] >= 4) & (g[:, 0] <= 5) & (np.abs(g[:, 1]) <= 1) & (g[:, 2] >= 29) & (g[:, 2] <= 30)
    block = g[:, 2] > 30
    keep = tube | in_stub | block
    idx = g[keep].astype(np.int64)
    segid = np.where((tube | in_stub)[keep], 0, -1).astype(np.int64)
    site = np.where(segid == 0, idx[:, 2].astype(float), np.nan)
    return idx, segid, site, in_stub[keep]


def _trim(idx, segid, site, p=None):
    p = SegmentParams() if p is None else p
    W = sp.csr_matrix(build_graph(idx, 26))
    return trim_to_tube(idx, W, segid, site, [1], 1, _node_depth(idx), p)


def test_nodes_beside_the_chains_end_outside_its_tube_are_given_back():
    idx, segid, site, in_stub = _tube_with_cap(stub=True)
    before = segid.copy()
    out = _trim(idx, segid, site)
    given = (before == 0) & (segid == -1)
    assert len(out) == 1 and out[0] == (0, int(given.sum())), out
    # the stub goes, and nothing else: the tube itself is kept whole
    assert np.array_equal(given, in_stub), (given.sum(), in_stub.sum())
    assert np.all(np.isnan(site[given]))
    # at a margin wider than the stub's offset nothing goes
    idx, segid, site, _ = _tube_with_cap(stub=True)
    assert _trim(idx, segid, site, SegmentParams(shoulder_trim_margin=4.0)) == []


def test_a_plain_tube_gives_nothing_back():
    idx, segid, site, _ = _tube_with_cap(stub=False)
    before = segid.copy()
    assert _trim(idx, segid, site) == []
    assert np.array_equal(segid, before)


def test_raised_arm_run_on_over_the_shoulder_is_trimmed(shapes):
    # reach_up, random_subject(2): each arm chain ran on over the top of the shoulder, 17 trunk voxels outside
    # the upper arm's tube (0.946); the trim gives back 7 of them from each (0.968), nothing else changes
    idx, pts, lab = shapes.synth_body("reach_up", 0.02, 2)
    on = shapes.segment_body("reach_up", 0.02, 2)
    off = shapes.purity_table(segment_nodes(idx, pts, NO_TRIM), lab)
    arms_off = [t for t in off if t[2] in (3, 4)]
    arms_on = [t for t in shapes.purity_table(on, lab) if t[2] in (3, 4)]
    assert len(arms_off) == len(arms_on) == 2
    assert all(t[3] < 0.95 for t in arms_off), arms_off
    assert all(t[3] >= 0.96 for t in arms_on), arms_on
    trimmed = on.info["shoulder_trim"]
    assert len(trimmed) == 2 and all(3 <= k <= 12 for _, k in trimmed), trimmed
    # the arms lose only what they gave back (the trunk voxels outside their tube)
    for a, b in zip(sorted(arms_off), sorted(arms_on), strict=True):
        assert b[1] < a[1] and round(b[1] * b[3]) == round(a[1] * a[3])


def test_trim_leaves_arms_ending_in_their_tube_alone(shapes):
    # the default T pose: the arm chains end inside their tube, the head's neck end is not a straight tube
    seg = shapes.segment_body("t_pose")
    assert seg.info["shoulder_trim"] == []
    idx, pts, _ = shapes.synth_body("t_pose")
    off = segment_nodes(idx, pts, NO_TRIM)
    assert np.array_equal(seg.segment_id, off.segment_id)
    # 2-D input is left as it is
    pix, _ = shapes.paper_2d_example()
    assert segment_nodes(pix, pix.astype(float)).info["shoulder_trim"] == []


LONGER = SegmentParams(extend_retry_longer=True)
TYPE2 = SegmentParams(extend_type2_chains=True)


def test_pressed_upper_arm_is_followed_by_the_longer_retry(shapes):
    # walk, random_subject(3): the chain's own ball stops the continuation after 4.6 r (a layer of 4 thin nodes
    # of 9, all arm) where the upper arm presses into the trunk; the trunk's ball follows it for 9.8 r
    # (extend_retry_longer, off by default: on the standard suite's carves it costs kneel s4's registration).
    # Measured with upper_arm_claim off: that rule gives this pressed upper arm back without M (arm 3 314)
    idx, pts, lab = shapes.synth_body("walk", 0.02, 3)
    off = shapes.chains_by_label(shapes.segment_body("walk", 0.02, 3, SegmentParams(upper_arm_claim=False)), lab)
    on = shapes.chains_by_label(segment_nodes(idx, pts, SegmentParams(extend_retry_longer=True,
                                                                      upper_arm_claim=False)), lab)
    assert sorted(on) == sorted(off) == [1, 2, 3, 4, 5, 6]
    assert on[3][0] >= off[3][0] + 40 and on[4][0] >= off[4][0] + 15, (on, off)
    assert all(on[k][1] >= 0.95 for k in (3, 4)), on
    assert on[1][1] >= off[1][1] + 0.015, (on[1], off[1])


def test_longer_retry_leaves_kept_continuations_alone(shapes):
    # walk, default subject: both arms' continuations with their own ball (8.4 r and 7.4 r) are kept as they were
    idx, pts, _ = shapes.synth_body("walk")
    off = shapes.segment_body("walk")
    on = segment_nodes(idx, pts, LONGER)
    assert on.info["extended_chains"] == off.info["extended_chains"]
    assert np.array_equal(on.segment_id, off.segment_id)


def test_type2_arm_chain_is_continued_when_asked(shapes):
    # run, random_subject(3): the arm chain grown from the elbow both ways (Type 2) holds 195 of 332 arm voxels;
    # extend_type2_chains (off by default: the quick suite's sit s1 joints) continues it from its ends as M does
    # a Type 1 chain's attached end (273, 0.98)
    # (departure V, hand_free_end, off here: it continues this chain too and re-types it as Type 1)
    idx, pts, lab = shapes.synth_body("run", 0.02, 3)
    off = shapes.segment_body("run", 0.02, 3, SegmentParams(hand_free_end=False))
    on = segment_nodes(idx, pts, SegmentParams(extend_type2_chains=True, hand_free_end=False))
    arm_off = shapes.chains_by_label(off, lab)[4]
    arm_on = shapes.chains_by_label(on, lab)[4]
    assert any(on.segments[c].seg_type == 2 for c, _, _ in on.info["extended_chains"]), on.info["extended_chains"]
    assert not any(off.segments[c].seg_type == 2 for c, _, _ in off.info["extended_chains"])
    assert arm_on[0] >= arm_off[0] + 50 and arm_on[1] >= 0.95, (arm_off, arm_on)
    assert shapes.chains_by_label(on, lab)[1][1] > shapes.chains_by_label(off, lab)[1][1]


def test_type2_continuation_leaves_type1_poses_alone(shapes):
    # the default T pose has no Type 2 chain: identical with and without
    idx, pts, _ = shapes.synth_body("t_pose")
    off = shapes.segment_body("t_pose")
    on = segment_nodes(idx, pts, TYPE2)
    assert np.array_equal(on.segment_id, off.segment_id)
