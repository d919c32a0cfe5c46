"""What AA's first pass claimed outside the arm's tube refitted on the grown chain goes back to the trunk
(``upper_arm_refit``, segment/_upperarm.py).

AA (``upper_arm_claim``) fits the pressed arm's tube on the free surface of the chain's attached half and claims
the trunk's nodes inside it, three passes, each refitting on the chain as the passes before left it. Off the
aligned lattice the first fit of a walking arm (random_subject(1) and (3)) is tilted 11 deg off the arm: the
truth's shoulder joint lies 3.8 / 2.9 node spacings from its axis (1.0 / 0.7 from the axis refitted after the
passes), and what that first tube took past the chain's end and along the seam (30 / 14 trunk voxels) was kept.
The refit gives back what lies outside the tube fitted on the grown chain."""

import numpy as np
import scipy.sparse as sp

from segment import SegmentParams, build_graph
from segment._segment import _node_depth
from segment._upperarm import _refit_give_back

SHIFT = (0.01, 0.01, 0.01)
# the refit alone (upper_arm_keep_pressed, which lets the later passes claim more, has its own test below)
ON = SegmentParams(upper_arm_refit=True, upper_arm_keep_pressed=False)
OFF = SegmentParams(upper_arm_refit=False, upper_arm_keep_pressed=False)


def _arm(seg, lab, part):
    """(purity, size, trunk voxels) of the largest chain whose majority is ``part``."""
    best = None
    for s in seg.segments:
        c = np.bincount(lab[s.nodes], minlength=7)
        if int(np.argmax(c)) == part and (best is None or c.sum() > best.sum()):
            best = c
    return best[part] / best.sum(), int(best.sum()), int(best[1])


def _trunk(seg, lab):
    return _arm(seg, lab, 1)[0]


def _ids(seg):
    return (seg.core if seg.core is not None else seg).segment_id


def _tube_with_stub():
    """A tube (radius 2.6 along +z, 0 <= z <= 45) beside a block (-14 <= x <= -3, |y| <= 10, 14 <= z <= 45).

    The chain (segment 0) held the tube for z < 30 before the passes (``base``); the passes claimed the rest of
    the tube and a stub of the block beside it (x in -5..-3, |y| <= 2, 24 <= z <= 36). The block is the trunk
    (segment 1). Returns (node_index, segid, site, base, stub, tube)."""
    g = np.stack(np.meshgrid(np.arange(-16, 6), np.arange(-12, 13), np.arange(0, 46), indexing="ij"), -1)
    g = g.reshape(-1, 3)
    tube = np.hypot(g[:, 0], g[:, 1]) <= 2.6
    block = (g[:, 0] <= -3) & (g[:, 0] >= -14) & (np.abs(g[:, 1]) <= 10) & (g[:, 2] >= 14)
    keep = tube | block
    idx = g[keep].astype(np.int64)
    tube, block = tube[keep], block[keep]
    base = tube & (idx[:, 2] < 30)
    stub = block & (idx[:, 0] >= -5) & (np.abs(idx[:, 1]) <= 2) & (idx[:, 2] >= 24) & (idx[:, 2] <= 36)
    segid = np.where(tube | stub, 0, 1).astype(np.int64)
    site = np.where(segid == 0, idx[:, 2].astype(float), 0.0)
    return idx, segid, site, base, stub, tube


def test_a_stub_claimed_beside_the_tube_is_given_back():
    idx, segid, site, base, stub, tube = _tube_with_stub()
    site0 = np.where(base, site, 0.0)
    W = sp.csr_matrix(build_graph(idx, 26))
    depth = _node_depth(idx)
    n = _refit_give_back(idx, W, segid, site, 1, depth, SegmentParams(), 0, base, site0)
    back = (segid == 1) & (tube | stub)
    assert n == int(back.sum()) > 0
    # only the stub goes back (no tube node), and all of it that lies clear of the tube's radius + margin
    assert not np.any(back & tube), int(np.sum(back & tube))
    far = stub & (idx[:, 0] <= -4)
    assert np.all(back[far]), (int(far.sum()), int(np.sum(back & far)))
    # the tube past the chain's old end stays with it; what goes back gets its site value from before
    assert np.all(segid[tube] == 0)
    assert np.all(site[back] == 0.0)


def test_nothing_claimed_nothing_given_back():
    idx, segid, site, base, stub, tube = _tube_with_stub()
    segid[~base] = 1
    before = segid.copy()
    W = sp.csr_matrix(build_graph(idx, 26))
    assert _refit_give_back(idx, W, segid, site, 1, _node_depth(idx), SegmentParams(), 0, base, site.copy()) == 0
    assert np.array_equal(segid, before)


def test_walk_off_the_lattice_arm_chains_give_the_shoulder_back(shapes):
    # walk, random_subject(1) and (3), body at (1, 1, 1) cm: arm 3's chain takes 30 / 17 trunk voxels from AA's
    # first pass (0.94 / 0.95); the refit gives back 35 / 17 nodes, 29 / 14 of them trunk
    for sub in (1, 3):
        _, _, lab = shapes.synth_body("walk", 0.02, sub, SHIFT)
        on = shapes.segment_body("walk", 0.02, sub, ON, SHIFT)
        off = shapes.segment_body("walk", 0.02, sub, OFF, SHIFT)
        a_on, a_off = _arm(on, lab, 3), _arm(off, lab, 3)
        assert a_off[0] < 0.95 <= a_on[0] and a_on[2] <= 3, (sub, a_off, a_on)
        assert a_on[1] >= a_off[1] - 40, (sub, a_off, a_on)  # what it gives back is mostly the trunk's
        assert _trunk(on, lab) >= _trunk(off, lab) - 0.005, (sub, _trunk(off, lab), _trunk(on, lab))
        recs = [r for r in on.info["upper_arm_claim"] if r.get("refit_given_back")]
        assert recs and all(r["gained"] > 0 for r in recs), on.info["upper_arm_claim"]
        # a post-pass: the chains as grown (what register fits) are the same
        assert np.array_equal(_ids(on), _ids(off))


def test_t_pose_unchanged_and_aligned_walk_nearly(shapes):
    # the T pose's arms are not pressed (nothing claimed, nothing refitted)
    on = shapes.segment_body("t_pose", 0.02, None, ON)
    off = shapes.segment_body("t_pose", 0.02, None, OFF)
    assert np.array_equal(on.segment_id, off.segment_id)
    # the aligned walk's claims lie in the refitted tube but for one node
    on = shapes.segment_body("walk", 0.02, None, ON)
    off = shapes.segment_body("walk", 0.02, None, OFF)
    assert 0 < np.sum(on.segment_id != off.segment_id) <= 3


def test_walk_s3_off_the_lattice_arms_stay_pressed(shapes):
    # upper_arm_keep_pressed: after its first claim arm 4's free stretch measures it "thick" (R 2.17 -> 2.31,
    # over 0.45 of the body's inscribed radius) and AA stops; kept an arm, the later passes give the trunk's
    # 0.948 -> 0.969 (arm 4's rind, 59 voxels, out of it) with both arms >= 0.95. Since AG (junction_side_factor)
    # the legs' tops leave the trunk too: 0.950 -> 0.972
    _, _, lab = shapes.synth_body("walk", 0.02, 3, SHIFT)
    keep = shapes.segment_body("walk", 0.02, 3, SegmentParams(upper_arm_keep_pressed=True), SHIFT)
    base = shapes.segment_body("walk", 0.02, 3, SegmentParams(upper_arm_keep_pressed=False), SHIFT)
    assert _trunk(keep, lab) >= 0.95 and _trunk(keep, lab) >= _trunk(base, lab) + 0.015, (_trunk(base, lab),
                                                                                           _trunk(keep, lab))
    for arm in (3, 4):
        assert _arm(keep, lab, arm)[0] >= 0.95 and _arm(keep, lab, arm)[1] >= _arm(base, lab, arm)[1], arm
    assert np.array_equal(_ids(keep), _ids(base))
