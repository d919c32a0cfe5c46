"""A chain that ran on into a thicker part is cut back where the body widens (``runon_cut``, segment/_run_on.py)."""

import numpy as np
import pytest
import scipy.sparse as sp

from capture import EigenbodyError
from segment import SegmentParams, build_graph, segment_nodes
from segment._run_on import cross_section_profile, cut_run_on_chains

ON = SegmentParams(runon_cut=True)
UNGATED = SegmentParams(runon_cut=True, runon_min_rise=0.0, runon_min_free_contact=0.0)


def _graph(idx):
    return sp.csr_matrix(build_graph(idx, 26))


def _grid(lo, hi):
    g = np.stack(np.meshgrid(*[np.arange(a, b + 1) for a, b in zip(lo, hi, strict=True)], indexing="ij"), -1)
    return g.reshape(-1, 3)


def test_cross_section_of_a_tilted_tube_does_not_depend_on_the_lattice():
    # a tube of radius 4 along a tilted axis, its axis shifted by sub-voxel offsets against the lattice: the
    # body's cross-section along it is pi r^2 (50.3) to within 12 % whatever the offset
    g = _grid((-40, -40, -40), (40, 40, 40)).astype(np.float64)
    a = np.array([1.0, 0.3, 2.0])
    a /= np.linalg.norm(a)
    means = []
    for off in ([0.0, 0.0, 0.0], [0.5, 0.5, 0.5], [0.3, 0.7, 0.1]):
        d = g - np.asarray(off)
        s = d @ a
        keep = (np.linalg.norm(d - s[:, None] * a, axis=1) <= 4.0) & (np.abs(s) <= 30)
        idx = g[keep].astype(np.int64)
        order = np.argsort(s[keep])
        body, own, _, axes = cross_section_profile(idx.astype(np.float64), _graph(idx), order, 20, 1.0)
        mid = body[2:-2]
        assert np.allclose(body, own)  # the chain is the whole tube
        assert np.all(np.abs(mid / (np.pi * 16) - 1) < 0.12), (off, mid)
        assert np.all(np.abs(axes[2:-2] @ a) > 0.99)
        means.append(mid.mean())
    assert max(means) / min(means) < 1.05, means


def _tube_into(block_lo, block_hi, run_on: bool):
    """A tube (radius 3, along +z, 0 <= z <= 40) and a block; the chain holds the tube and, with ``run_on``,
    the block's nodes within the tube's radius (a chain grown on through it). Returns (idx, segid, site)."""
    g = _grid((-20, -20, 0), (20, 20, 60))
    tube = (np.hypot(g[:, 0], g[:, 1]) <= 3.0) & (g[:, 2] <= 40)
    block = np.all((g >= block_lo) & (g <= block_hi), axis=1)
    keep = tube | block
    idx = g[keep].astype(np.int64)
    chain = tube[keep] | (run_on & block[keep] & (np.hypot(idx[:, 0], idx[:, 1]) <= 3.0))
    segid = np.where(chain, 0, -1).astype(np.int64)
    site = np.where(chain, idx[:, 2].astype(float), np.nan)
    return idx, segid, site


def test_a_tube_run_on_through_a_thicker_block_is_cut_back_at_the_block():
    # the block (11 x 9 nodes, 3.4 x the tube's section) starts at z 41; the chain ran on through it to z 60
    idx, segid, site = _tube_into((-5, -4, 41), (5, 4, 60), run_on=True)
    before = segid.copy()
    out = cut_run_on_chains(idx, _graph(idx), segid, site, [1], 1, ON)
    given = (before == 0) & (segid == -1)
    assert len(out) == 1 and out[0][0] == 0 and out[0][2] == int(given.sum()), out
    # the tube is kept whole; the chain keeps at most (at the bins resolution) within two tube radii of the block, gives the rest
    z = idx[:, 2]
    assert not np.any(given & (z <= 40))
    assert np.all(given == ((before == 0) & (z > 40) & (segid == -1)))
    assert z[segid == 0].max() <= 40 + 2 * 3
    assert np.all(given[(before == 0) & (z > 46)]) and given.sum() >= 0.6 * np.sum((before == 0) & (z > 40))
    assert np.all(np.isnan(site[given]))
    # without the run-on (the chain stops at the tube's end) nothing is given back
    idx, segid, site = _tube_into((-5, -4, 41), (5, 4, 60), run_on=False)
    assert cut_run_on_chains(idx, _graph(idx), segid, site, [1], 1, ON) == []


def test_only_a_limb_along_the_vertical_is_cut():
    # the same tube run on through the block, laid horizontal (z -> x or y: an arm running into the shoulders,
    # held-out t_pose s7): cut without the gates, not with runon_min_rise 0.25. Upright or upside down (a leg into the
    # pelvis, a head down into the trunk) it is cut either way
    gated = SegmentParams(runon_cut=True, runon_min_rise=0.25)
    for perm in ((2, 1, 0), (0, 2, 1)):
        idx, segid, site = _tube_into((-5, -4, 41), (5, 4, 60), run_on=True)
        idx = idx[:, perm]
        W = _graph(idx)
        seen = []
        assert cut_run_on_chains(idx, W, segid.copy(), site.copy(), [1], 1, UNGATED)
        before = segid.copy()
        assert cut_run_on_chains(idx, W, segid, site, [1], 1, gated, seen=seen) == []
        assert np.array_equal(segid, before)
        assert len(seen) == 1 and abs(seen[0][2]) < 0.01 and np.isnan(seen[0][3]), seen
    for sign in (1, -1):
        idx, segid, site = _tube_into((-5, -4, 41), (5, 4, 60), run_on=True)
        idx = idx * np.array([1, 1, sign])
        seen = []
        assert cut_run_on_chains(idx, _graph(idx), segid, site, [1], 1, gated, seen=seen)
        assert abs(seen[0][2] - sign) < 0.01 and seen[0][3] == 1.0, seen


def test_a_cut_whose_given_back_nodes_border_another_chain_is_not_made():
    # the block is another grown chain's (one that ran on through the trunk): what the tube's chain would give
    # back borders that chain, not free nodes, and would be left a segment of its own (standard reach_up s2)
    idx, segid, site = _tube_into((-5, -4, 41), (5, 4, 60), run_on=True)
    segid[(segid == -1)] = 1
    site[segid == 1] = idx[segid == 1, 2]
    W = _graph(idx)
    seen = []
    assert cut_run_on_chains(idx, W, segid.copy(), site.copy(), [1, 1], 1, UNGATED)
    before = segid.copy()
    assert cut_run_on_chains(idx, W, segid, site, [1, 1], 1, SegmentParams(runon_cut=True, runon_min_free_contact=0.5),
                             seen=seen) == []
    assert np.array_equal(segid, before) and seen[0][3] == 0.0, seen


def test_a_tube_lying_beside_a_block_is_not_cut():
    # an arm pressed against the trunk: the block lies along the tube's side (x 4-20), the chain is the tube;
    # the slabs there are large but the chain holds a few per cent of them
    idx, segid, site = _tube_into((4, -8, 10), (20, 8, 40), run_on=False)
    before = segid.copy()
    assert cut_run_on_chains(idx, _graph(idx), segid, site, [1], 1, ON) == []
    assert np.array_equal(segid, before)


def test_run_s1_bent_arm_is_not_cut(shapes):
    # run, random_subject(1), aligned: the slab across the bent elbow holds forearm and upper arm (3.7 x the
    # forearm's section, all the chain's own), and the upper arm lies against the trunk: the arm is kept
    idx, pts, lab = shapes.synth_body("run", subject=1)
    seg = segment_nodes(idx, pts, ON)
    core = seg.core or seg
    for c, _, _ in seg.info["runon_cut"]:
        assert np.bincount(lab[core.segments[c].nodes], minlength=7).argmax() in (5, 6)


def _labels_purity(seg, lab):
    out = []
    for s in seg.segments:
        c = np.bincount(lab[s.nodes], minlength=7)
        out.append((int(np.argmax(c)), c.max() / c.sum()))
    return out


@pytest.fixture(scope="module")
def shifted_t_pose():
    import synth

    body = synth.pose_body(synth.default_subject(), "t_pose", position_m=(0.01, 0.01, 0.01))
    origin, occ, lab = synth.voxelize_body(body, 0.02)
    idx = np.argwhere(occ).astype(np.int64)
    return idx, origin + 0.02 * idx, lab[occ]


def test_shifted_t_pose_leg_run_on_into_the_pelvis_is_cut(shifted_t_pose):
    # the body shifted 1 cm off the lattice aligned with it: one leg's chain runs on past the crotch up the
    # pelvis (0.59 pure; the trunk falls in two, 7 segments). Cut back: six segments, the legs >= 0.95
    idx, pts, lab = shifted_t_pose
    off = _labels_purity(segment_nodes(idx, pts, SegmentParams(runon_cut=False)), lab)
    assert min(q for lb, q in off if lb in (5, 6)) < 0.9, off
    seg = segment_nodes(idx, pts, ON)
    on = _labels_purity(seg, lab)
    assert sorted(lb for lb, _ in on) == [1, 2, 3, 4, 5, 6], on
    assert all(q >= 0.95 for lb, q in on if lb != 1), on
    assert min(q for lb, q in on if lb == 1) >= 0.9, on
    cut = seg.info["runon_cut"]
    assert cut and all(lab[seg.segments[c].nodes].tolist().count(5) + lab[seg.segments[c].nodes].tolist().count(6)
                       > 0.9 * seg.segments[c].nodes.size for c, _, _ in cut), cut


def test_walk_pressed_arms_and_the_head_are_not_cut():
    # walk, shifted 1 cm: the arms hang against the trunk, the head chain ends at the shoulders; only the leg
    # chain that ran on into the pelvis (0.92 pure) is cut
    import synth

    body = synth.pose_body(synth.default_subject(), "walk", position_m=(0.01, 0.01, 0.01))
    origin, occ, lab = synth.voxelize_body(body, 0.02)
    idx = np.argwhere(occ).astype(np.int64)
    lab = lab[occ]
    seg = segment_nodes(idx, origin + 0.02 * idx, ON)
    core = seg.core or seg
    for c, _, _ in seg.info["runon_cut"]:
        assert np.bincount(lab[core.segments[c].nodes], minlength=7).argmax() in (5, 6)
    on = _labels_purity(seg, lab)
    assert all(q >= 0.95 for lb, q in on if lb != 1), on


def test_two_d_input_is_left_alone_and_bad_parameters_are_refused(shapes):
    pix, _ = shapes.paper_2d_example()
    segid = np.zeros(len(pix), np.int64)
    site = np.arange(len(pix), dtype=float)
    assert cut_run_on_chains(pix, sp.csr_matrix(build_graph(pix, 8)), segid, site, [1], 1, ON) == []
    assert np.all(segid == 0)
    with pytest.raises(EigenbodyError, match="runon_"):
        SegmentParams(runon_area_ratio=0.0)
    with pytest.raises(EigenbodyError, match="runon_"):
        SegmentParams(runon_min_cover=1.5)
    with pytest.raises(EigenbodyError, match="runon_min_rise"):
        SegmentParams(runon_min_rise=1.5)
    with pytest.raises(EigenbodyError, match="runon_min_free_contact"):
        SegmentParams(runon_min_free_contact=-0.1)
