"""A Type 2 chain whose one end is a free hand lying against another part is re-typed (departure V,
``SegmentParams.hand_free_end``, ``segment/_hand.py``)."""

import numpy as np
import pytest

from capture import EigenbodyError
from segment import SegmentParams, segment_nodes
from segment._hand import _occupancy_lookup, ahead_fraction

OFF = SegmentParams(hand_free_end=False)


def _arm_chains(seg, lab, part):
    return [s for s in seg.segments if np.bincount(lab[s.nodes], minlength=7).argmax() == part]


def test_hand_touching_the_thigh_gives_a_type1_arm_chain(shapes):
    # run, random_subject(3): the hanging arm's hand touches the thigh (40 voxel edges), so its chain is grown
    # from the elbow as a Type 2 chain 4:1.00(195) of 345 and the forearm and hand stay in the trunk. Past the
    # hand's tip (along the chain's axis) the body is empty (0.16 of the cylinder), past the other end it goes
    # on (1.00): the chain is continued to the hand and made Type 1, its free end at the hand
    idx, pts, lab = shapes.synth_body("run", 0.02, 3)
    arm = lab == 4
    (off,) = _arm_chains(shapes.segment_body("run", 0.02, 3, OFF), lab, 4)
    seg = shapes.segment_body("run", 0.02, 3)
    (on,) = _arm_chains(seg, lab, 4)
    assert off.seg_type == 2 and np.sum(arm[off.nodes]) < 0.6 * arm.sum()
    assert on.seg_type == 1
    assert np.mean(arm[on.nodes]) >= 0.95 and np.sum(arm[on.nodes]) >= 0.75 * arm.sum()
    # the free end (the curve's start, site value 0) is the hand: the arm's lowest voxels
    hand = pts[arm][np.argmin(pts[arm, 2])]
    d0, d1 = (np.linalg.norm(e - hand) for e in on.ends_world)
    assert d0 < 0.06 < d1, (d0, d1)
    (rec,) = [r for r in seg.info["hand_free_end"] if r["free"] is not None]
    assert rec["added"] > 0 and min(rec["ahead"]) <= SegmentParams().hand_ahead_max_open
    # the trunk gets purer (its forearm and hand voxels go to the arm)
    trunk_off, trunk_on = (shapes.chains_by_label(s, lab)[1][1] for s in (shapes.segment_body("run", 0.02, 3, OFF),
                                                                          seg))
    assert trunk_on > trunk_off
    # the other chains are the same to within a voxel of the junction re-decision (S: leg 6 730 -> 731)
    a, b = shapes.chains_by_label(shapes.segment_body("run", 0.02, 3, OFF), lab), shapes.chains_by_label(seg, lab)
    for part in (2, 3, 5, 6):
        assert abs(a[part][0] - b[part][0]) <= 2 and b[part][1] >= a[part][1] - 0.005, (part, a, b)


def test_hands_pressed_into_the_hips_keep_their_loop(shapes):
    # hands_on_hips, default subject: the hand is pressed into the pelvis, so past its tip the body goes on
    # (1.00): the loop is kept (register's loop-back tests rely on these Type 2 arm chains)
    seg = shapes.segment_body("hands_on_hips")
    off = segment_nodes(*shapes.synth_body("hands_on_hips")[:2], OFF)
    assert np.array_equal(seg.segment_id, off.segment_id)
    assert [s.seg_type for s in seg.segments] == [s.seg_type for s in off.segments]
    assert sum(s.seg_type == 2 for s in seg.segments) >= 2
    assert all(r["free"] is None for r in seg.info["hand_free_end"])


def _tube(length, radius, block=False):
    """Voxels of a straight tube along x (its tip at x = length - 1), optionally with a block at its far end."""
    g = np.mgrid[0:length + 12, -8:9, -8:9].reshape(3, -1).T
    tube = (g[:, 0] < length) & (g[:, 1] ** 2 + g[:, 2] ** 2 <= radius ** 2)
    if block:
        tube |= (g[:, 0] >= length) & (np.abs(g[:, 1]) <= 8) & (np.abs(g[:, 2]) <= 8)
    return g[tube].astype(np.int64)


@pytest.mark.parametrize(("block", "expect"), [(False, 0.0), (True, 1.0)])
def test_ahead_fraction_sees_what_lies_past_the_tip(block, expect):
    idx = _tube(30, 2.5, block)
    occ, lo = _occupancy_lookup(idx)
    X = idx.astype(np.float64)
    nodes = np.flatnonzero(X[:, 0] < 30)  # the tube's own voxels, ordered towards its tip
    order = nodes[np.argsort(X[nodes, 0], kind="stable")]
    assert ahead_fraction(occ, lo, X, order, 0.15, 1.25, 7.5) == pytest.approx(expect)


def test_hand_fields_are_checked():
    with pytest.raises(EigenbodyError, match="hand_ahead"):
        SegmentParams(hand_ahead_radius=0.0)
    with pytest.raises(EigenbodyError, match="hand_ahead"):
        SegmentParams(hand_ahead_max_open=1.5)
