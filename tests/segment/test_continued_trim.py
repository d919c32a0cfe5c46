"""Departure X (``continued_trim``, segment/_continued_trim.py, on): the chains departure M continued are held to
their own tube without U's margin of one node spacing."""

import numpy as np
import pytest
import scipy.sparse as sp

from capture import EigenbodyError
from segment import SegmentParams, build_graph
from segment._continued_trim import trim_continued_chains
from segment._segment import _node_depth
from segment._shoulder import trim_to_tube

OFF = SegmentParams(continued_trim=False)


def _tube_with_rim():
    """A tube (radius 2.3, along +z, 0 <= z <= 30) entering a block (30 < z <= 43), with a rim on either side
    of its end (|x| = 3, |y| <= 1, z 28-30: 18 nodes 0.76-0.93 node spacings beyond the tube's largest radius
    2.24, inside U's margin of 1). The chain (id 0) holds the tube and the rim; the block is free.
    Returns (node_index, grid graph, segid, site, in_rim)."""
    g = np.stack(np.meshgrid(np.arange(-12, 13), np.arange(-12, 13), np.arange(0, 44), indexing="ij"), -1)
    g = g.reshape(-1, 3)
    tube = (np.hypot(g[:, 0], g[:, 1]) <= 2.3) & (g[:, 2] <= 30)
    rim = (np.abs(g[:, 0]) == 3) & (np.abs(g[:, 1]) <= 1) & (g[:, 2] >= 28) & (g[:, 2] <= 30)
    keep = tube | rim | (g[:, 2] > 30)
    idx = g[keep].astype(np.int64)
    segid = np.where((tube | rim)[keep], 0, -1).astype(np.int64)
    site = np.where(segid == 0, idx[:, 2].astype(float), np.nan)
    return idx, sp.csr_matrix(build_graph(idx, 26)), segid, site, rim[keep]


def test_a_continued_chains_rim_inside_us_margin_is_given_back():
    idx, W, segid, site, rim = _tube_with_rim()
    depth = _node_depth(idx)
    # U (margin 1) keeps the rim
    s0, t0 = segid.copy(), site.copy()
    assert trim_to_tube(idx, W, s0, t0, [1], 1, depth, SegmentParams()) == []
    # X gives it back when the chain is one M continued, and only then
    s1, t1 = segid.copy(), site.copy()
    assert trim_continued_chains(idx, W, s1, t1, [1], 1, depth, [], SegmentParams()) == []
    assert np.array_equal(s1, segid)
    out = trim_continued_chains(idx, W, s1, t1, [1], 1, depth, [0], SegmentParams())
    given = (segid == 0) & (s1 == -1)
    assert out == [(0, int(given.sum()))], out
    assert np.array_equal(given, rim), (given.sum(), rim.sum())
    assert np.all(np.isnan(t1[given]))
    # at U's margin X gives nothing back
    s2, t2 = segid.copy(), site.copy()
    assert trim_continued_chains(idx, W, s2, t2, [1], 1, depth, [0], SegmentParams(continued_trim_margin=1.0)) == []


def test_run_s2_arm_continued_past_the_shoulder_is_pure(shapes):
    # run, random_subject(2): M continues arm 4's chain 3.3 radii up the swinging upper arm and its tube takes
    # the shoulder's voxels beside it (4:0.922(320), 25 trunk voxels; U's margin keeps 17 of them). X gives
    # back the 12 just outside the tube: 4:0.958(308), trunk 0.912 -> 0.913, six chains
    idx, pts, lab = shapes.synth_body("run", 0.02, 2)
    off = shapes.segment_body("run", 0.02, 2, OFF)
    on = shapes.segment_body("run", 0.02, 2)
    arm_off = shapes.chains_by_label(off, lab)[4]
    arm_on = shapes.chains_by_label(on, lab)[4]
    assert arm_off[1] < 0.95, arm_off
    assert arm_on[1] >= 0.95 and arm_on[0] * arm_on[1] >= 0.85 * np.sum(lab == 4), arm_on
    table = shapes.purity_table(on, lab)
    assert len(on.segments) == 6 and sorted(t[2] for t in table) == [1, 2, 3, 4, 5, 6], table
    assert all(t[3] >= (0.95 if t[2] != 1 else 0.89) for t in table), table
    arm_id = next(t[0] for t in table if t[2] == 4)
    assert [c for c, _ in on.info["continued_trim"]] == [arm_id], on.info["continued_trim"]


def test_chains_not_continued_are_left_alone(shapes):
    # t_pose: M continues no chain, so X changes nothing
    on = shapes.segment_body("t_pose", 0.02, None)
    off = shapes.segment_body("t_pose", 0.02, None, OFF)
    assert on.info["extended_chains"] == [] and on.info["continued_trim"] == []
    assert np.array_equal(on.segment_id, off.segment_id)


def test_negative_margin_is_refused():
    with pytest.raises(EigenbodyError, match="continued_trim_margin"):
        SegmentParams(continued_trim_margin=-0.5)
