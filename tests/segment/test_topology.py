"""Chain topology on open poses with contact (issue 5): rules that give a limb the chain its contact took."""

from __future__ import annotations

import numpy as np

from segment import SegmentParams

PRESSED = SegmentParams(extend_thin_from_body=True)
NOT_PRESSED = SegmentParams(extend_thin_from_body=False)


def _arm_chain(shapes, seg, lab, arm):
    """(voxels of the chain whose majority is ``arm``, its purity, share of the arm's voxels it holds)."""
    rows = [t for t in shapes.purity_table(seg, lab) if t[2] == arm]
    assert len(rows) == 1, shapes.purity_table(seg, lab)
    _, size, _, purity = rows[0]
    return size, purity, size * purity / np.sum(lab == arm)


def test_pressed_upper_arm_is_continued_with_the_trunks_ball(shapes):
    # walk, random_subject(1): arm 3's chain, grown from the hand, stops at the elbow where the upper arm lies
    # pressed into the trunk. Departure M's thin test with a ball of 2 end radii keeps 6-10 of the 22 tube
    # nodes a layer (balls that large straddle arm and trunk), so the continuation ends after 2.1 radii and is
    # given back: 3:1.00(233) of 518. Retried with the trunk's ball (0.7 of the body's largest inscribed
    # radius) it follows the upper arm: 3:0.99(399)
    idx, pts, lab = shapes.synth_body("walk", 0.02, 1)
    off = shapes.segment_body("walk", 0.02, 1, NOT_PRESSED)
    on = shapes.segment_body("walk", 0.02, 1, PRESSED)
    _, purity_off, share_off = _arm_chain(shapes, off, lab, 3)
    _, purity_on, share_on = _arm_chain(shapes, on, lab, 3)
    assert share_off < 0.5 and purity_off >= 0.95
    assert share_on >= 0.7 and purity_on >= 0.95
    assert len(on.info["extended_chains"]) == 1
    assert not off.info["extended_chains"]
    # the trunk gives those voxels up (0.831 -> 0.856)
    trunk_off = [t[3] for t in shapes.purity_table(off, lab) if t[2] == 1]
    trunk_on = [t[3] for t in shapes.purity_table(on, lab) if t[2] == 1]
    assert trunk_on[-1] > trunk_off[-1] + 0.01


def test_retry_leaves_kept_continuations_alone(shapes):
    # the trunk's ball is tried only where the chain's own ball gave no continuation long enough to keep:
    # walk (default subject), whose two arm continuations are kept with 2 end radii, is unchanged
    idx, pts, lab = shapes.synth_body("walk")
    off = shapes.segment_body("walk", 0.02, None, NOT_PRESSED)
    on = shapes.segment_body("walk", 0.02, None, PRESSED)
    assert len(off.info["extended_chains"]) == 2
    assert np.array_equal(off.segment_id, on.segment_id)


NARROW_CUT = SegmentParams(contact_grow_ratio=0.0)
UNGATED_WIDE_CUT = SegmentParams(contact_grow_across_only=False)


def test_chain_across_a_cut_contact_gets_the_wide_cut(shapes):
    # walk, random_subject(3): the hand lies against the hip over many voxels. Departure G's narrow cut takes
    # the 4 strongest edges; the chain grown from the hand runs on into the hip through the edges beside them
    # (1:0.57(143) holds 3 of the 4 cut edges) and the arm is a thin piece. The wide cut (edges beside the cut
    # ones with ratio > 1.5) divides that chain into 82 + 61 nodes, so it is made and the chains regrown
    idx, pts, lab = shapes.synth_body("walk", 0.02, 3)
    narrow = shapes.segment_body("walk", 0.02, 3, NARROW_CUT)
    wide = shapes.segment_body("walk", 0.02, 3)
    assert "contact_edges_wide" not in narrow.info
    assert any(t[2] == 1 and t[1] < 500 for t in shapes.purity_table(narrow, lab))  # the hand + hip chain
    assert wide.info["contact_edges_wide"] > narrow.info["contact_edges"]
    table = shapes.purity_table(wide, lab)
    assert sorted(t[2] for t in table) == [1, 2, 3, 4, 5, 6], table
    assert all(t[3] >= (0.87 if t[2] == 1 else 0.95) for t in table), table


def test_wide_cut_is_not_made_where_no_chain_crosses_a_contact(shapes):
    # run, random_subject(2): 3 contact edges are cut and no chain holds one, so the wide cut is not made;
    # made anyway (ungated) it cuts 18 edges, 11 of them inside the arm, and the segmentation changes (the arm
    # chain is no longer continued, departure M)
    gated = shapes.segment_body("run", 0.02, 2)
    narrow = shapes.segment_body("run", 0.02, 2, NARROW_CUT)
    ungated = shapes.segment_body("run", 0.02, 2, UNGATED_WIDE_CUT)
    assert "contact_edges_wide" not in gated.info
    assert np.array_equal(gated.segment_id, narrow.segment_id)
    assert ungated.info["contact_edges"] > gated.info["contact_edges"]
    assert not np.array_equal(ungated.segment_id, narrow.segment_id)


def test_retry_is_not_kept_along_a_strip_of_the_trunks_surface():
    # reach_up, default subject at 3 cm turned 35 deg: the raised arm's continuation past the shoulder is too
    # short with the chain's own ball; with the trunk's ball it runs on along the shoulder's surface, where
    # only 0.35 of the tube's candidates are thin (a strip, not a tube: the kept retries have 0.57-1.00), so it
    # is given back (extend_retry_min_thin_fraction 0.45); kept, the arm chain takes 34 trunk voxels
    import carve
    import synth
    from segment import segment_grid

    body = synth.pose_body(synth.default_subject(), "reach_up", (0.0, 0.0, 0.0), 35.0)
    origin, occ, lab = synth.voxelize_body(body, 0.03)
    grid = carve.VoxelGrid(origin, 0.03, occ)
    purity = {}
    for gate in (0.45, 0.0):
        seg = segment_grid(grid, SegmentParams(extend_retry_min_thin_fraction=gate))
        tl = lab[tuple(seg.node_index.T)]
        arm = [s for s in seg.segments if np.bincount(tl[s.nodes]).argmax() == 3]
        assert len(arm) == 1
        purity[gate] = np.mean(tl[arm[0].nodes] == 3)
        assert bool(seg.info["extended_chains"]) == (gate == 0.0)
    assert purity[0.45] >= 0.95 and purity[0.0] < 0.9, purity
