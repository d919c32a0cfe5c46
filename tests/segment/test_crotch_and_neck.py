"""Off the aligned lattice: a leg cut at the crotch keeps its nodes (``crotch_keep``, segment/_crotch.py) and a
head run on into the shoulders is cut back (``neck_cut``, segment/_neck.py)."""

import numpy as np
import pytest
import scipy.sparse as sp

from capture import EigenbodyError
from segment import SegmentParams, build_graph
from segment._neck import cut_necks

OFF = (0.01, 0.01, 0.01)  # the body shifted 1 cm on the 2 cm lattice: the development lattice of both rules
# AB undoes Z's cuts: Z on by default since session 9, AB off (it does worse on held-out lattices and, since
# Z's cut across the limb's axis, where it was built; docs/segment.md, departures Z and AB)
Z_ON = SegmentParams(runon_cut=True)
CROTCH = SegmentParams(runon_cut=True, crotch_keep=True)


def _parts(shapes, seg, lab):
    """{truth part: (purity, size)} of the chain whose majority it is (the largest one)."""
    out = {}
    for _, size, part, purity in shapes.purity_table(seg, lab):
        if part not in out or size > out[part][1]:
            out[part] = (purity, size)
    return out


def _trunk_holds(seg, lab, part):
    trunk = max((s for s in seg.segments if np.bincount(lab[s.nodes]).argmax() == 1), key=lambda s: s.nodes.size)
    return int(np.sum(lab[trunk.nodes] == part))


def test_legs_cut_at_the_crotch_beside_each_other_keep_their_nodes(shapes):
    # subject 2's T pose, shifted: Z cut both legs where the slab holds both thighs (AB was built for Z's first
    # cut, across the chain's direction, keeping 1 radius: the trunk then held 173 voxels of each leg, 0.88).
    # AB undoes both cuts: both legs are listed and get back exactly the chains grown without Z. With Z's cut
    # across the limb's axis and runon_keep_radii 1.5 the cut legs keep more than AB gives back (850 nodes
    # against 838 each, trunk 0.938 against 0.930): AB is no longer a gain here, and stays off
    _, _, lab = shapes.synth_body("t_pose", 0.02, 2, OFF)
    on = shapes.segment_body("t_pose", 0.02, 2, CROTCH, OFF)
    z = shapes.segment_body("t_pose", 0.02, 2, Z_ON, OFF)
    no_z = shapes.segment_body("t_pose", 0.02, 2, SegmentParams(runon_cut=False), OFF)
    cut = {c for c, _, _ in on.info["runon_cut"]}
    assert len(cut) == 2 and {c for c, _ in on.info["crotch_keep"]} == cut
    assert "crotch_keep" not in z.info
    legs = {p: s for s in no_z.segments if (p := int(np.bincount(lab[s.nodes]).argmax())) in (5, 6)}
    assert sorted(legs) == [5, 6]
    for leg, s in legs.items():
        kept = [t for t in on.segments if set(t.nodes.tolist()) == set(s.nodes.tolist())]
        assert len(kept) == 1, leg
    p_on, p_z = _parts(shapes, on, lab), _parts(shapes, z, lab)
    for leg in (5, 6):
        assert p_on[leg][0] >= 0.95 and p_z[leg][0] >= 0.95
        assert _trunk_holds(z, lab, leg) <= _trunk_holds(on, lab, leg)
    assert p_z[1][0] >= p_on[1][0] >= 0.90, (p_z, p_on)


def test_a_leg_that_ran_on_into_the_pelvis_stays_cut(shapes):
    # the default subject's T pose, shifted: one leg ran on up the pelvis to the waist (0.59 before Z), the
    # other beside it; neither cut is undone (the first has wide bins it holds alone, the second shares its
    # bins with the first)
    _, _, lab = shapes.synth_body("t_pose", 0.02, None, OFF)
    seg = shapes.segment_body("t_pose", 0.02, None, CROTCH, OFF)
    assert len(seg.info["runon_cut"]) == 2 and seg.info["crotch_keep"] == []
    parts = _parts(shapes, seg, lab)
    assert parts[5][0] >= 0.95 and parts[6][0] >= 0.95, parts


def test_a_head_run_on_into_the_shoulders_is_cut_back(shapes):
    # walk, subject 3, shifted: the head chain ran 3 bins past the neck into the shoulders (head 0.88, 54
    # trunk voxels); cut at the first wide bin it shares with the trunk, the head is >= 0.95 and register's
    # core (the chains before the post-passes) is the same with and without the cut
    _, _, lab = shapes.synth_body("walk", 0.02, 3, OFF)
    on = shapes.segment_body("walk", 0.02, 3, None, OFF)
    off = shapes.segment_body("walk", 0.02, 3, SegmentParams(neck_cut=False), OFF)
    assert len(on.info["neck_cut"]) == 1
    c, _, widen, given = on.info["neck_cut"][0]
    assert np.bincount(lab[on.segments[c].nodes]).argmax() == 2 and widen > 2.25 and given > 0
    assert _parts(shapes, off, lab)[2][0] < 0.90
    assert _parts(shapes, on, lab)[2][0] >= 0.95
    assert np.array_equal(on.core.segment_id, off.core.segment_id)


@pytest.mark.parametrize(("pose", "subject"), [("walk", None), ("t_pose", 2), ("reach_up", 3)])
def test_a_head_that_stops_at_the_shoulders_is_not_cut(shapes, pose, subject):
    # aligned: these heads' last bin is 2.6-5.1 x the neck and all head; one wide bin is not a run-on
    seg = shapes.segment_body(pose, 0.02, subject)
    assert seg.info["neck_cut"] == []


def test_neck_cut_leaves_a_plain_tube_and_2d_input_alone():
    # a straight tube with no neck: nothing is cut; a 2-D grid is left as it is
    g = np.stack(np.meshgrid(np.arange(-4, 5), np.arange(-4, 5), np.arange(0, 81), indexing="ij"), -1).reshape(-1, 3)
    block = (g[:, 2] >= 60)
    idx = g[(np.hypot(g[:, 0], g[:, 1]) <= 3.0) | block].astype(np.int64)
    W = sp.csr_matrix(build_graph(idx, 26))
    segid = np.where(idx[:, 2] < 60, 0, 1).astype(np.int64)
    site = idx[:, 2].astype(float)
    before = segid.copy()
    assert cut_necks(idx, W, segid, site, [1, 2], 1, np.ones(len(idx)), SegmentParams()) == []
    assert np.array_equal(segid, before)
    idx2 = idx[:, :2].copy()
    assert cut_necks(idx2, W, segid, site, [1, 2], 1, np.ones(len(idx)), SegmentParams()) == []


@pytest.mark.parametrize("field", [dict(crotch_min_share=0.0), dict(crotch_shared_bins=1.5), dict(neck_widen=1.0),
                                   dict(neck_max_ratio=0.0), dict(neck_min_cover=0.9), dict(neck_min_bins=0)])
def test_bad_fields_are_refused(field):
    with pytest.raises(EigenbodyError, match=list(field)[0].split("_")[0]):
        SegmentParams(**field)
