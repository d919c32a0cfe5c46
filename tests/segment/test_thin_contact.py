"""Thin parts joined across their breaks (``SegmentParams.thin_part_join_hops``, off by default).

random_subject(1)'s hanging arms (``arms_at_sides``, exact voxels at 2 cm) are thin at 0.5-0.55 of the body's
largest inscribed radius only in three pieces each (43-95 nodes: hand, forearm, upper arm), each below segment
size: the arm passes inside the hip's outline at the elbow (no arm voxel is outside the trunk there) and its
upper part is covered by balls that fit in trunk + arm. Joining the pieces along their shortest bridges gives
each arm one piece (0.87 pure, 182 of 396 arm voxels: not yet the contact test's 0.95 and half).
"""

import numpy as np
import pytest

from capture import EigenbodyError
from segment import SegmentParams, segment_nodes


def _arm_rows(shapes, seg, lab):
    table = shapes.purity_table(seg, lab)
    return {arm: [t for t in table if t[2] == arm] for arm in (3, 4)}


def test_join_gives_each_arm_of_subject_1_one_piece(shapes):
    idx, pts, lab = shapes.synth_body("arms_at_sides", 0.02, 1)
    off = segment_nodes(idx, pts, SegmentParams(thin_part_fill_fraction=0.0))  # (the fill gives 0.97 instead)
    assert off.ok, off.message
    assert all(not rows for rows in _arm_rows(shapes, off, lab).values())
    on = segment_nodes(idx, pts, SegmentParams(thin_part_join_hops=3, thin_part_fill_fraction=0.0))
    assert on.ok, on.message
    for arm, rows in _arm_rows(shapes, on, lab).items():
        assert len(rows) == 1, rows
        sid, size, _, purity = rows[0]
        # measured 0.87 (209 nodes, 182 arm voxels; the rest: 13 trunk at the elbow's bridge and the
        # trunk's edge, 14 thigh top beside the hand)
        assert purity >= 0.85, rows
        assert purity * size >= 0.4 * np.sum(lab == arm), rows
    # the legs and head are the same chains as without the join (as grown: the junction re-decision after the
    # join sees other trunk nodes)
    legs_off = sorted(t[1] for t in shapes.purity_table(off.core or off, lab) if t[2] in (5, 6))
    legs_on = sorted(t[1] for t in shapes.purity_table(on.core or on, lab) if t[2] in (5, 6))
    assert legs_on == legs_off


def test_join_leaves_the_t_pose_unchanged(shapes):
    idx, pts, _ = shapes.synth_body("t_pose", 0.02, None)
    off = shapes.segment_body("t_pose", 0.02, None)
    on = segment_nodes(idx, pts, SegmentParams(thin_part_join_hops=3))
    assert np.array_equal(off.segment_id, on.segment_id)


def test_join_hops_must_not_be_negative():
    with pytest.raises(EigenbodyError, match="thin_part_join_hops"):
        SegmentParams(thin_part_join_hops=-1)
