"""A chain stopped at a bend is grown on from its end (departure R, ``SegmentParams.bend_chains``)."""

import numpy as np

from segment import SegmentParams

# without the junction re-decision (O, S), which runs on the finished chains and would move the legs' tops
BEND = SegmentParams(bend_chains=True, fork_chains=False, junction_solids=False)
NO_BEND = SegmentParams(bend_chains=False, fork_chains=False, junction_solids=False)


def test_leg_stopped_at_the_knee_is_grown_up_the_thigh(shapes):
    # run, random_subject(3): the leg chain grown from the foot stops at the bent knee (end error 0.0201 >
    # 0.02 as the eigen-curve turns) and the thigh's eigenspace norm (0.12-0.27 of the largest) is below
    # start_norm_fraction, so no chain starts there; a fresh start at the chain's end grows the thigh
    idx, pts, lab = shapes.synth_body("run", 0.02, 3)
    leg = int(np.sum(lab == 6))
    off = shapes.chains_by_label(shapes.segment_body("run", 0.02, 3, NO_BEND), lab)
    seg = shapes.segment_body("run", 0.02, 3, BEND)
    on = shapes.chains_by_label(seg, lab)
    assert off[6][0] < 0.5 * leg, off
    assert on[6][0] >= 0.75 * leg and on[6][1] >= 0.99, on
    assert on[1][1] >= off[1][1] + 0.05, (off[1], on[1])  # the trunk gives the thigh back
    for part in (2, 3, 4, 5):
        assert on[part] == off[part], (part, off, on)  # nothing else changes
    (bent,) = [b for rnd in seg.info["bend_chains"] for b in rnd]
    assert bent[1] >= 0.3 * off[6][0]
    assert bent[4] <= BEND.bend_max_depth_ratio  # the thigh is no deeper than the shank's attached half
    # the depth gate (a continuation deeper than the chain: the trunk past a junction, on carves) is applied
    shallow = shapes.segment_body("run", 0.02, 3, SegmentParams(bend_chains=True, bend_max_depth_ratio=0.9,
                                                                 fork_chains=False, junction_solids=False))
    assert shapes.chains_by_label(shallow, lab)[6] == off[6] and shallow.info["bend_chains"] == [[]]
    # both legs now have a thigh, so their tubes match and O pairs them as a fork
    fork = shapes.segment_body("run", 0.02, 3, SegmentParams(bend_chains=True, fork_chains=True,
                                                              junction_solids=False))
    assert len(fork.info["fork_chains"]) == 2
    assert shapes.segment_body("run", 0.02, 3, SegmentParams(bend_chains=False, fork_chains=True,
                                                             junction_solids=False)).info["fork_chains"] == []


def test_straight_limbs_are_not_continued(shapes):
    # T pose: every chain stops at a junction with the trunk, whose start clusters are not 1-D enough or
    # whose pieces are small: the segmentation is unchanged
    idx, pts, lab = shapes.synth_body("t_pose", 0.02, None)
    a = shapes.segment_body("t_pose", 0.02, None, NO_BEND)
    b = shapes.segment_body("t_pose", 0.02, None, BEND)
    assert np.array_equal(a.segment_id, b.segment_id)
    assert b.info["bend_chains"] == [[]]
