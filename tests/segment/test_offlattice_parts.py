"""A hanging arm chain that stopped short continued along its own tube (``upper_arm_hanging``, segment/_upperarm.py).

Off the aligned lattice (the body moved by (1, 1, 1) cm) the arm chains of the A pose (random_subject(1)) stop
short of the shoulder and those of the swinging arms in run stop before the upper arm meets the trunk; AA's
claim, which is made only for a chain pressed along its length, now also follows the tube of a chain that is
not pressed, past its end, where the arm hangs beside the trunk rather than pointing into it."""

import numpy as np
import pytest
import scipy.sparse as sp

from capture import EigenbodyError
from segment import SegmentParams, build_graph
from segment._segment import _node_depth
from segment._upperarm import claim_pressed_upper_arms

SHIFT = (0.01, 0.01, 0.01)
OFF = SegmentParams(upper_arm_hanging=False)


def _table(seg, lab):
    """{majority label: (purity, size)} of the largest chain of each label, and the trunk's."""
    out: dict = {}
    for s in seg.segments:
        c = np.bincount(lab[s.nodes], minlength=7)
        k = int(np.argmax(c))
        if k not in out or c.sum() > out[k][1]:
            out[k] = (c.max() / c.sum(), int(c.sum()))
    return out


def _core_ids(seg):
    return (seg.core if seg.core is not None else seg).segment_id


def test_a_pose_s1_off_the_lattice_arms_reach_the_shoulder(shapes):
    _, _, lab = shapes.synth_body("a_pose", 0.02, 1, SHIFT)
    on = shapes.segment_body("a_pose", 0.02, 1, None, SHIFT)
    off = shapes.segment_body("a_pose", 0.02, 1, OFF, SHIFT)
    t_on, t_off = _table(on, lab), _table(off, lab)
    # without the rule the arm chains stop short (475 of 578 arm voxels each) and the trunk keeps 206 arm voxels
    assert t_off[1][0] < 0.945 and t_off[3][1] < 500 and t_off[4][1] < 500, t_off
    assert t_on[1][0] >= 0.955, t_on
    for arm in (3, 4):
        assert t_on[arm][0] >= 0.95 and t_on[arm][1] >= t_off[arm][1] + 60, (arm, t_on)
    hung = [r for r in on.info["upper_arm_claim"] if r.get("hanging")]
    assert len(hung) == 2 and all(r["gained"] > 0 and r["ahead_cos"] <= 0.2 for r in hung), hung
    # a post-pass: the chains as grown (what register fits) are the same
    assert np.array_equal(_core_ids(on), _core_ids(off))


def test_run_s1_off_the_lattice_swinging_arm_gets_its_upper_arm(shapes):
    _, _, lab = shapes.synth_body("run", 0.02, 1, SHIFT)
    on = shapes.segment_body("run", 0.02, 1, None, SHIFT)
    off = shapes.segment_body("run", 0.02, 1, OFF, SHIFT)
    t_on, t_off = _table(on, lab), _table(off, lab)
    # arm 4's chain stops before the upper arm meets the trunk (379 of 551 voxels; contact 0.0: not pressed)
    assert t_off[4][1] <= 390, t_off
    assert t_on[4][1] >= t_off[4][1] + 60 and t_on[4][0] >= 0.95, t_on
    assert t_on[1][0] >= t_off[1][0] + 0.008, (t_on[1], t_off[1])
    assert np.array_equal(_core_ids(on), _core_ids(off))


def test_a_type2_arm_chain_is_left_alone(shapes):
    # run s3 shifted: the swinging arm's hand touches the thigh and its chain stays Type 2 (both ends attached,
    # no free end to follow its tube from): unchanged
    on = shapes.segment_body("run", 0.02, 3, None, SHIFT)
    off = shapes.segment_body("run", 0.02, 3, OFF, SHIFT)
    assert np.array_equal(on.segment_id, off.segment_id)
    assert any(s.seg_type == 2 for s in on.segments)


def test_raised_arms_pointing_into_the_trunk_are_left_alone(shapes):
    # T pose and star (aligned and shifted): the arm's axis points into the trunk (cosine 0.45-0.99): past the
    # chain's end lies the shoulder, which the tube would take (t_pose aligned: 76 of 80 claimed voxels trunk)
    for pose, pos in (("t_pose", (0.0, 0.0, 0.0)), ("star", (0.0, 0.0, 0.0)), ("t_pose", SHIFT)):
        on = shapes.segment_body(pose, 0.02, None, None, pos)
        off = shapes.segment_body(pose, 0.02, None, OFF, pos)
        assert np.array_equal(on.segment_id, off.segment_id), pose
        assert not any(r.get("hanging") for r in on.info["upper_arm_claim"]), pose
        assert all(r.get("ahead_cos", 1.0) > 0.2 for r in on.info["upper_arm_claim"] if r["why"] == "not pressed")


def _tube_below_block():
    """A tube (radius 2.6, along +z, 0 <= z <= 45) beside a block (x <= 0, |y| <= 10, 14 <= z <= 45), its axis 1
    node spacing from the block's face; the chain (segment 0) holds the tube below the block only (z < 14, no
    contact with the block: not pressed), the block and the tube's part beside it are segment 1, the trunk."""
    g = np.stack(np.meshgrid(np.arange(-16, 10), np.arange(-12, 13), np.arange(0, 46), indexing="ij"), -1)
    g = g.reshape(-1, 3)
    tube = np.hypot(g[:, 0] - 1.0, g[:, 1]) <= 2.6
    block = (g[:, 0] <= 0) & (g[:, 0] >= -14) & (np.abs(g[:, 1]) <= 10) & (g[:, 2] >= 14)
    keep = tube | block
    idx = g[keep].astype(np.int64)
    tube = tube[keep]
    segid = np.where(tube & (idx[:, 2] < 13), 0, 1).astype(np.int64)
    site = np.where(segid == 0, idx[:, 2].astype(float), 0.0)
    return idx, segid, site, tube


def test_the_direction_gate_on_a_tube_below_a_block():
    idx, segid, site, tube = _tube_below_block()
    W = sp.csr_matrix(build_graph(idx, 26))
    depth = _node_depth(idx)
    # the block's centre lies ahead of the chain's end along its axis (cosine about 0.9): nothing is claimed
    s1 = segid.copy()
    rec = claim_pressed_upper_arms(idx, W, s1, site.copy(), [1, 1], 1, depth, SegmentParams())
    assert np.array_equal(s1, segid) and rec[0]["why"] == "not pressed" and rec[0]["ahead_cos"] > 0.5, rec
    # with the gate opened the tube past the chain's end is followed, in one pass, up to the reach
    s2 = segid.copy()
    p = SegmentParams(upper_arm_hanging_max_cos=1.0)
    rec = claim_pressed_upper_arms(idx, W, s2, site.copy(), [1, 1], 1, depth, p)
    got = (s2 == 0) & (segid == 1)
    assert rec[0]["hanging"] and rec[0]["passes"][0] == got.sum() > 20, rec
    assert tube[got].mean() >= 0.9, tube[got].mean()
    assert idx[got, 2].max() <= 12 + p.upper_arm_hanging_reach + 1
    # off: nothing
    s3 = segid.copy()
    claim_pressed_upper_arms(idx, W, s3, site.copy(), [1, 1], 1, depth, SegmentParams(upper_arm_hanging=False))
    assert np.array_equal(s3, segid)


@pytest.mark.parametrize("field", [dict(upper_arm_hanging_reach=-1.0), dict(upper_arm_hanging_max_cos=1.5)])
def test_bad_fields_are_refused(field):
    with pytest.raises(EigenbodyError, match="upper_arm_hanging"):
        SegmentParams(**field)
