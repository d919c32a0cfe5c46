"""Departure P: two limbs touching at their tips (clasped hands) grown as one chain are split in two."""

import numpy as np
import scipy.sparse as sp

from segment import SegmentParams, build_graph, segment_nodes
from segment._contact import split_clasped_chains

ARMS = (3, 4)  # capture.PART_IDS left_arm, right_arm


def _v_chain(filled: bool):
    """A V of two rods (or, ``filled``, the solid triangle a visual hull makes of it) meeting at a tip, and a
    block at the open end: (node_index, points, segid of the V as one grown chain, site from the tip, rod id)."""
    pts = []
    for x in range(0, 31):
        half = 1.5 + x * 0.3  # the two rods' centre lines at y = +-half, radius 1.5
        for y in range(-20, 21):
            for z in range(-2, 3):
                inside = abs(abs(y) - half) <= 1.5 if not filled else abs(y) <= half + 1.5
                if inside and y * y + z * z <= 400 and abs(z) <= 1.5 + (0 if not filled else 0):
                    pts.append((x, y, z))
    v = np.array(pts, np.int64)
    block = np.array([(x, y, z) for x in range(31, 41) for y in range(-22, 23) for z in range(-6, 7)], np.int64)
    idx = np.concatenate([v, block])
    segid = np.r_[np.zeros(len(v), np.int64), np.full(len(block), -1, np.int64)]
    site = np.r_[v[:, 0].astype(np.float64), np.full(len(block), np.nan)]
    rod = np.r_[(v[:, 1] > 0).astype(np.int64), np.full(len(block), -1)]
    return idx, idx * 0.02, segid, site, rod


def _split(filled):
    idx, pts, segid, site, rod = _v_chain(filled)
    W = build_graph(idx, 26, "unit", 0.02)
    assert isinstance(W, sp.csr_matrix)
    types = [1]
    p = SegmentParams()
    out = split_clasped_chains(W, pts, segid, site, types, 1, p)
    return out, segid, rod, types


def test_two_rods_joined_at_the_tip_are_split_along_the_midline():
    out, segid, rod, types = _split(filled=False)
    assert len(out) == 1 and out[0]["test"] == "pieces", out
    assert types == [1, 1]
    v = rod >= 0
    for half in (0, 1):
        share = np.bincount(rod[v & (segid == half)], minlength=2) / np.sum(v & (segid == half))
        assert share.max() >= 0.95, share  # each half is one rod
    assert len({int(np.argmax(np.bincount(rod[v & (segid == h)], minlength=2))) for h in (0, 1)}) == 2


def test_a_filled_v_plate_is_split_too():
    # a visual hull fills the V between clasped forearms: one plate, wider than thick, widening from the tip
    out, segid, rod, types = _split(filled=True)
    assert len(out) == 1 and out[0]["test"] == "plate", out
    assert out[0]["flatness"] >= SegmentParams().clasp_min_flatness
    v = rod >= 0
    sizes = [int(np.sum(v & (segid == h))) for h in (0, 1)]
    assert min(sizes) >= 0.4 * sum(sizes), sizes


def test_a_single_rod_is_not_split():
    idx = np.array([(x, y, z) for x in range(40) for y in range(-2, 3) for z in range(-2, 3)], np.int64)
    W = build_graph(idx, 26, "unit", 0.02)
    segid = np.zeros(len(idx), np.int64)
    site = idx[:, 0].astype(np.float64)
    p = SegmentParams()
    out = split_clasped_chains(W, idx * 0.02, segid, site, [1], 1, p)
    assert out == [] and np.all(segid == 0)


def test_clasped_hands_give_each_arm_its_own_chain(shapes):
    # hands_clasped (exact voxels, 2 cm): growing from the clasp takes both forearms as one chain, half of each
    # arm (3:0.50(439)); split, each arm is a chain of its own (0.92 and 0.91)
    idx, pts, lab = shapes.synth_body("hands_clasped")
    before = shapes.purity_table(segment_nodes(idx, pts, SegmentParams(clasp_split=False)), lab)
    assert [round(t[3], 2) for t in before if t[2] in ARMS] == [0.5], before
    seg = shapes.segment_body("hands_clasped")
    after = shapes.purity_table(seg, lab)
    arms = sorted((t[2], t[3]) for t in after if t[2] in ARMS)
    assert [a for a, _ in arms] == [3, 4], after
    assert all(pu >= 0.85 for _, pu in arms), after
    assert len(seg.info["clasp_split"]) == 1
    # the two halves are not joined again by departure I (their hand ends touch each other only)
    assert sum(s.seg_type == 1 for s in seg.segments if s.segment_id in {
        int(seg.segment_id[i]) for i in seg.info["clasp_split"][0]["pair"]}) == 2
