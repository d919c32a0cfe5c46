"""Spline growing and the segmentation: the 2-D example, synth bodies, invariances, results."""

import numpy as np
import pytest

from capture import EigenbodyError
from carve import VoxelGrid
from segment import SegmentParams, plot_eigenspace, plot_segments_3d, segment_grid, segment_nodes

OPEN_POSES = ["t_pose", "a_pose", "star", "walk", "run", "reach_up"]  # synth.POSE_CLASS == "open"
LIMBS = (2, 3, 4, 5, 6)  # head, arms, legs (capture.PART_IDS)
# The trunk keeps the top of each thigh unless the leg chains are continued past the crotch (departure O,
# fork_chains) and the junctions re-decided by solids (S, junction_solids), both on; the six-chain test then
# asserts the 0.95 for the trunk, except where the trunk still holds the upper arms (below).
TRUNK_PURITY = 0.95
TRUNK_PURITY_FLOOR = 0.89  # the cases of _TRUNK_SHORT, and the other tests' bodies with a hanging arm
# Open cases whose trunk is pure to 0.89 but not 0.95 (measured with O, S, X, AA and AC on, Z off; they hold with Z on): the
# swinging arms of walk and run hang against the trunk; AA (upper_arm_claim) gives back most of the upper arm
# lying in it (run and walk s3 reach 0.95 since), and what the trunk keeps is mostly the legs' tops (walk: 105 + 36
# leg voxels) and 13-41 voxels an arm along the seam; reach up, subject 1: the truth's shoulder boundary lies 2.5
# layers past the arm chains' ends (127 + 127 arm voxels). With S's looser bound beside a leg chain before its end
# (junction_side_factor 1.75) walk's trunk reaches 0.951-0.952 on the aligned lattice (walk default 0.953 off it too:
# entry removed); off the lattice (OFF_LATTICE_M) walk 1 stays 0.899 and walk 2 0.934
_TRUNK_SHORT = {
    ("walk", 1): 0.899, ("reach_up", 1): 0.921, ("walk", 2): 0.934,
    ("run", 2): 0.926, ("run", 3): 0.948,
}


def _majority_purities(seg, lab):
    """(majority truth label, its fraction) per segment, in segment order."""
    out = []
    for s in seg.segments:
        c = np.bincount(lab[s.nodes], minlength=7)
        out.append((int(np.argmax(c)), c.max() / c.sum()))
    return out


def _same_partition(a, b, min_overlap=0.99):
    """True when every segment of a maps to one segment of b with >= min_overlap of its nodes, and back."""
    for x, y in ((a, b), (b, a)):
        for s in np.unique(x[x >= 0]):
            m = x == s
            vals, counts = np.unique(y[m], return_counts=True)
            if counts.max() < min_overlap * m.sum() or vals[np.argmax(counts)] < 0:
                return False
    return True


def test_paper_2d_example(shapes):
    idx, lab = shapes.paper_2d_example()
    seg = segment_nodes(idx, idx.astype(float))
    assert seg.ok, seg.message
    table = shapes.purity_table(seg, lab)
    # the three free parts of different thickness: one Type 1 segment each, pure
    for part in (2, 3, 4):
        mine = [t for t in table if t[2] == part]
        assert len(mine) == 1, table
        sid, size, _, purity = mine[0]
        assert purity >= 0.95 and seg.segments[sid].seg_type == 1
        assert size >= 0.8 * np.sum(lab == part)
    # the loop-back is grown from its middle as one Type 2 segment (both ends attached): growing stops 80
    # pixels short of one root (325 of 435), that piece is grown as a Type 1 chain of its own, and departure I
    # (merge_broken_chains) joins the two: one pure segment of 405 pixels; the other 30 are in the trunk
    loop = [t for t in table if t[2] == 5]
    assert len(loop) == 1, table
    sid, size, _, purity = loop[0]
    assert seg.segments[sid].seg_type == 2 and purity >= 0.99 and size >= 0.9 * np.sum(lab == 5), table
    assert len(seg.info["merged_chains"]) == 1, seg.info["merged_chains"]
    # the trunk is the remainder
    trunk = [t for t in table if t[2] == 1]
    assert len(seg.segments) == 5 and len(trunk) == 1 and trunk[0][3] >= 0.95, table
    assert seg.end_graph.breakable == tuple(s.seg_type == 2 for s in seg.segments)
    # every limb meets the trunk: the leg at the trunk's curve end, the arms and the loop-back at its side
    # (departure N: without it only the leg is joined)
    t = trunk[0][0]
    for part in (2, 3, 4, 5):
        s_ = next(r[0] for r in table if r[2] == part)
        c = [c for c in seg.end_graph.connections if {c.a.segment_id, c.b.segment_id} == {s_, t}]
        assert len(c) == 1 and c[0].probability > 0.9, (part, c)
        assert np.isfinite(c[0].side_arc_m) == (part != 4), (part, c)


# Open poses x subjects (None: synth.default_subject(); 1-3: synth.random_subject) where the test does
# not hold yet, with the figures measured at 2 cm (label:purity(size); 1 trunk, 2 head, 3/4 arms, 5/6 legs;
# docs/segment.md, "Every open pose, four subjects", "M" and "N"). Walk for the default subject and subject 2
# holds since departure M (extend_chains) continues the hanging arms' chains along the upper arm lying
# against the trunk (walk, default: trunk 0.838 -> 0.876; walk, 2: 0.819 -> 0.873; run, default: 0.844 -> 0.879);
# run, default, since departure N (side_join_voxels) also joins its arm that meets the trunk at its side;
# walk, 1 since O and S are on (trunk 0.856 -> 0.912); run, 3 since departure V (hand_free_end) makes its Type 2
# arm chain, whose hand touches the thigh, a Type 1 chain continued to the hand (4:1.00(195) -> 4:0.98(273),
# trunk 0.892 -> 0.915); run, 2 since departure X (continued_trim) holds M's continuation to its own tube (arm
# 4:0.922(320) -> 0.958(308))
_OPEN_FAILS = {
    ("t_pose", 2): "arms 0.91: on this thin subject the arm chains overshoot into the trunk's shoulder by two "
                   "layers, where the body's depth is what the arm's tube explains (docs/segment.md, H)",
    ("a_pose", 2): "arms 0.93 (shoulder overshoot, as t_pose)",
    ("run", 1): "5 chains, trunk 0.726: arm 4 has no chain (hand on the hip, upper arm on the trunk: a loop; its "
                "first mode is the 8th eigenvector, 0.74 of its energy there, <= 0.07 in the first six) and leg "
                "6's thigh stays in the trunk (the chain holds 579 of 1405); the arm-trunk contact is 665 edges at "
                "ratios <= 3.04 and the arm-thigh one 52 at <= 2.32, under departure G's 4: no cut opens the loop",
}
OPEN_CASES = [
    pytest.param(pose, sub, marks=[pytest.mark.xfail(strict=True, reason=_OPEN_FAILS[(pose, sub)])]
                 if (pose, sub) in _OPEN_FAILS else [], id=f"{pose}-{'default' if sub is None else sub}")
    for sub in (None, 1, 2, 3) for pose in OPEN_POSES
]


@pytest.mark.parametrize(("pose", "subject"), OPEN_CASES)
def test_open_pose_gives_six_pure_chains(shapes, pose, subject):
    _check_six_pure_chains(shapes, pose, subject, (0.0, 0.0, 0.0))


# The same checks with the body moved off the lattice's mirror plane: synth.voxelize_body's lattice is aligned with
# multiples of the voxel size, so at the origin the left and right limbs are the same voxels mirrored and their
# eigenpairs exactly degenerate, which no capture is; every default was measured there (docs/segment.md, "Off the
# aligned lattice"). Cases that do not hold yet, with their figures (label:purity(size)) at this offset:
OFF_LATTICE_M = (0.01, 0.01, 0.01)
_OFF_LATTICE_FAILS = {  # departure Z (runon_cut, on since session 9) cuts back the legs that ran on; docs/segment.md
    ("run", 1): "trunk 1:0.79(5787): holds {'arm4': 92, 'leg5': 173, 'leg6': 838}: leg 6's thigh stays in the "
                "trunk (its chain holds 570 of 1408)",
    ("reach_up", 1): "leg 6:0.88(1635): 204 trunk voxels (Z cut it back by 347 nodes, still past the hip); "
                     "trunk 1:0.93(4778): holds {'arm3': 124, 'arm4': 124}",
    ("t_pose", 2): "arm 3:0.94(348): 22 trunk voxels (shoulder); arm 4:0.94(348): 22 trunk voxels "
                   "(shoulder); trunk 1:0.94(2716): holds {'leg5': 76, 'leg6': 76}",
    ("run", 2): "trunk 1:0.92(2789): holds {'leg5': 89, 'leg6': 99}: Z cut leg 5 back (130 nodes) and the "
                "thighs' tops stay in the trunk",
    ("run", 3): "trunk 1:0.78(3688): holds {'head2': 39, 'arm4': 150, 'leg5': 114, 'leg6': 493}: arm 4's chain is "
                "Type 2 (200 of 350) and leg 6's thigh stays in the trunk (its chain holds 312 of 805)",
}
OFF_LATTICE_CASES = [
    pytest.param(pose, sub, marks=[pytest.mark.xfail(strict=True, reason=_OFF_LATTICE_FAILS[(pose, sub)])]
                 if (pose, sub) in _OFF_LATTICE_FAILS else [], id=f"{pose}-{'default' if sub is None else sub}")
    for sub in (None, 1, 2, 3) for pose in OPEN_POSES
]


@pytest.mark.parametrize(("pose", "subject"), OFF_LATTICE_CASES)
def test_open_pose_off_the_lattice_gives_six_pure_chains(shapes, pose, subject):
    _check_six_pure_chains(shapes, pose, subject, OFF_LATTICE_M)


def _check_six_pure_chains(shapes, pose, subject, position_m):
    idx, pts, lab = shapes.synth_body(pose, 0.02, subject, position_m)
    seg = shapes.segment_body(pose, 0.02, subject, None, position_m)
    assert seg.ok, seg.message
    table = shapes.purity_table(seg, lab)
    assert len(seg.segments) == 6, table
    assert sorted(t[2] for t in table) == [1, 2, 3, 4, 5, 6], table
    trunk_floor = TRUNK_PURITY_FLOOR if (pose, subject) in _TRUNK_SHORT else TRUNK_PURITY
    for _, _, part, purity in table:
        assert purity >= (0.95 if part in LIMBS else trunk_floor), (pose, table)
    # every limb chain is Type 1 and joined to some other chain end in the end graph
    for s in seg.segments:
        if lab[s.nodes].mean() != 1 and np.bincount(lab[s.nodes]).argmax() in LIMBS:
            assert s.seg_type == 1
            assert any(s.segment_id in (c.a.segment_id, c.b.segment_id) for c in seg.end_graph.connections)
    # 3-D skeleton curves are plausible: 0.2-1.1 m long, limb thickness below 10 cm (the trunk of
    # the heavier random_subject(1) measures 10.3 cm: below 15 cm)
    for s in seg.segments:
        part = np.bincount(lab[s.nodes]).argmax()
        assert 0.15 < s.length_m < 1.2 and 0.0 < s.mean_thickness_m < (0.1 if part in LIMBS else 0.15)
        assert s.curve_world.shape == (SegmentParams().curve_samples, 3)
        assert np.all(np.diff(s.site_t) >= 0)


def test_arm_meeting_the_trunk_at_its_side_is_joined(shapes):
    # run, default subject: the trunk's curve ends at one shoulder, so the other arm's shoulder end is 0.36 m
    # from the nearest trunk curve end (end-cap gap 0.26 m > 0.10 m) but 0.05 m from the trunk's voxels, 0.21 m
    # along its curve from that end: departure N (side_join_voxels) joins it to that end. (With upper_arm_claim
    # the trunk gives the other arm's pressed upper arm back, its curve ends at the neck and the head joins
    # end to end: N is measured without it.)
    idx, pts, lab = shapes.synth_body("run")
    seg = shapes.segment_body("run", params=NO_CLAIM)
    part = {s.segment_id: int(np.bincount(lab[s.nodes]).argmax()) for s in seg.segments}
    side = [c for c in seg.end_graph.connections if np.isfinite(c.side_arc_m)]
    # (the head's end meets the trunk's side too since O gave the trunk's bottom to the legs and its curve
    # ends lower: side arc 0.14 m, probability 1.0; as grown, its end-cap join had 0.18)
    assert sorted(part[c.a.segment_id] for c in side) == [2, 3], side
    side = [c for c in side if part[c.a.segment_id] == 3]
    c = side[0]
    assert part[c.a.segment_id] == 3 and part[c.b.segment_id] == 1, (c, part)
    assert c.probability > 0.5 and c.gap_world_m < 0.04 and 0.1 < c.side_arc_m < 0.3, c
    # the join is at the arm's attached (shoulder) end: its hand end is the lower one
    arm = seg.segments[c.a.segment_id]
    assert arm.ends_world[c.a.end][2] > arm.ends_world[1 - c.a.end][2]
    # without it that arm is joined to nothing
    off = segment_nodes(idx, pts, SegmentParams(side_join_voxels=0, upper_arm_claim=False))
    arm_off = [s.segment_id for s in off.segments if np.bincount(lab[s.nodes]).argmax() == 3]
    assert len(arm_off) == 1
    assert not any(arm_off[0] in (k.a.segment_id, k.b.segment_id) for k in off.end_graph.connections)


def test_hand_touching_a_hip_gives_an_arm_chain(shapes):
    # walk: one hand touches the hip through a few voxels; departure G cuts those grid edges and re-embeds
    idx, pts, lab = shapes.synth_body("walk")
    seg = shapes.segment_body("walk")
    assert seg.info["contact_edges"] > 0
    table = shapes.purity_table(seg, lab)
    assert sorted(t[2] for t in table) == [1, 2, 3, 4, 5, 6], table
    assert all(t[3] >= 0.95 for t in table if t[2] in LIMBS), table
    # without the cut the hand grows into the hip (a mixed chain) and that arm has no chain
    off = shapes.purity_table(segment_nodes(idx, pts, SegmentParams(contact_edge_ratio=0)), lab)
    assert sorted(t[2] for t in off) != [1, 2, 3, 4, 5, 6], off


def test_wide_contact_is_cut_with_its_neighbourhood(shapes):
    # walk, random_subject(3): the hand lies against the hip over many voxels; departure G cuts the 4 strongest
    # contact edges only and the hand + hip chain stays (1:0.57(143)); cutting also the edges next to them whose
    # ratio exceeds 1.5 (contact_grow_ratio, on; tests/segment/test_topology.py checks its gate) separates the
    # hand: six pure chains
    idx, pts, lab = shapes.synth_body("walk", 0.02, 3)
    before = shapes.purity_table(segment_nodes(idx, pts, SegmentParams(contact_grow_ratio=0.0)), lab)
    assert sorted(t[2] for t in before) != [1, 2, 3, 4, 5, 6], before
    seg = segment_nodes(idx, pts, SegmentParams(contact_grow_ratio=1.5))
    table = shapes.purity_table(seg, lab)
    assert sorted(t[2] for t in table) == [1, 2, 3, 4, 5, 6], table
    for _, _, part, purity in table:
        assert purity >= (0.95 if part in LIMBS else TRUNK_PURITY_FLOOR), table


def test_leg_bent_at_the_knee_is_one_chain(shapes):
    # run, random_subject(1): growing stops at the sharply bent knee and the thigh is grown as a second
    # chain from its middle; departure I joins the two (they meet end to end, no other segment there)
    idx, pts, lab = shapes.synth_body("run", 0.02, 1)
    seg = shapes.segment_body("run", 0.02, 1)
    assert seg.info["merged_chains"], seg.info["merged_chains"]
    table = shapes.purity_table(seg, lab)
    # leg 5: 641 + 628 -> one chain of 1269 of its 1415 voxels (the other leg's chain stops at its knee and
    # its thigh stays in the trunk: 579 of 1405 voxels)
    mine = [t for t in table if t[2] == 5]
    assert len(mine) == 1 and mine[0][3] >= 0.95 and mine[0][1] >= 0.85 * np.sum(lab == 5), table
    off = shapes.purity_table(segment_nodes(idx, pts, SegmentParams(merge_broken_chains=False)), lab)
    assert sorted(t[2] for t in off).count(5) == 2, off


def test_one_voxel_strand_is_left_out_of_the_eigenmap(shapes):
    # a carve can leave a one-voxel-thin strand (walk, random_subject(2), ring of 8 cameras): its localised
    # mode takes an eigenvector and the largest norm, so no start passed the start-norm test (ok=False)
    idx, pts, lab = shapes.synth_body("star")
    top = idx[np.argmax(idx[:, 2])]
    strand = top + np.arange(1, 13)[:, None] * np.array([0, 0, 1])
    idx2, lab2 = np.r_[idx, strand], np.r_[lab, np.full(12, 2, np.uint8)]
    seg = segment_nodes(idx2, idx2 * 0.02)
    assert seg.ok and seg.info["strand_nodes"] == 12, seg.message
    table = shapes.purity_table(seg, lab2)
    assert sorted(t[2] for t in table) == [1, 2, 3, 4, 5, 6], table
    assert all(t[3] >= 0.95 for t in table if t[2] in LIMBS), table
    # the strand's nodes within leftover_max_hops (3) of a segment join it; the rest stay unassigned
    assert np.array_equal(seg.segment_id[-12:] >= 0, np.arange(12) < 3)
    assert not segment_nodes(idx2, idx2 * 0.02, SegmentParams(strand_max_degree=0, start_norm_fallback_rank=0)).ok
    # the start-norm fallback is a second defence against a localised mode: with the strand in the eigenmap, no
    # chain grows against the largest norm (the strand's); measured against the norm at rank 2 N0 the body's
    # chains do: one per part, head and arms pure, but the strand's mode still bends one leg into the trunk
    # (measured 5:0.63(1915)), so the strand removal (J) stays the fix
    kept = segment_nodes(idx2, idx2 * 0.02, SegmentParams(strand_max_degree=0))
    assert kept.ok and "norm reference lowered" in kept.message, kept.message
    held = shapes.purity_table(kept, lab2)
    assert sorted(t[2] for t in held) == [1, 2, 3, 4, 5, 6], held
    assert all(t[3] >= 0.95 for t in held if t[2] in (2, 3, 4)), held
    assert min(t[3] for t in held if t[2] in (5, 6)) < min(t[3] for t in table if t[2] in (5, 6)), (held, table)


def test_contact_edges_between_touching_rods():
    # two rods touching at one tip: the few edges of the contact are long in eigenspace, the rest are not
    from segment import build_graph, laplacian_eigenmap
    from segment._graph import contact_edges

    occ = np.zeros((60, 12, 8), bool)
    occ[2:58, 2:5, 2:5] = True  # rod A along x
    occ[2:58, 7:10, 2:5] = True  # rod B beside it, 2 voxels away
    occ[2:4, 5:7, 2:5] = True  # a thin bridge at one end (the body's joint)
    occ[55:57, 5:7, 3:4] = True  # a single-voxel-thin contact near the other end
    idx = np.argwhere(occ).astype(np.int64)
    W = build_graph(idx, 26)
    Y, _, _ = laplacian_eigenmap(W, 3, SegmentParams())
    mask = contact_edges(W, Y * np.sqrt(idx.shape[0]), SegmentParams().contact_edge_ratio)
    rows = np.repeat(np.arange(idx.shape[0]), np.diff(W.indptr))
    at = idx[rows[mask], 0]
    assert mask.any() and np.all(at >= 50), at  # only edges at the far contact
    assert mask.sum() < 0.01 * mask.size


OFF = SegmentParams(thin_part_radius_fraction=0.0)  # departure F switched off
# arms_at_sides for random_subject(1) (the heavier subject): no thin piece of segment size outside the buffer
# at 0.5-0.6 of its trunk's inscribed radius (7.0-8.4 cm); at 0.62-0.65 the arm pieces take the thigh tops and
# the trunk's edge: 3:0.70-0.73(279-300) (docs/segment.md, F)
_CONTACT_FAILS: dict = {}  # random_subject(1) passes since thin_part_fill_* (test_contact_arms.py)


@pytest.mark.parametrize("subject", [
    pytest.param(s, marks=[pytest.mark.xfail(strict=True, reason=_CONTACT_FAILS[s])] if s in _CONTACT_FAILS else [],
                 id="default" if s is None else str(s))
    for s in (None, 1, 2, 3)])
def test_contact_pose_separates_the_arms(shapes, subject):
    # arms pressed 25 % of their radius into the trunk along their length: no arm mode in the eigenmap; the
    # thin-part split (departure F, radii relative to the body) gives each arm its own segment
    idx, pts, lab = shapes.synth_body("arms_at_sides", 0.02, subject)
    seg = segment_nodes(idx, pts)
    assert seg.ok, seg.message
    table = shapes.purity_table(seg, lab)
    for arm in (3, 4):
        mine = [t for t in table if t[2] == arm]
        assert len(mine) == 1, table
        # measured 0.97-0.98, 163-235 voxels (0.58-0.70 of the arm; the buffer at shoulder and hip and the
        # voxels pressed into the trunk stay in the trunk)
        assert mine[0][3] >= 0.95 and mine[0][1] >= 0.5 * np.sum(lab == arm), table
    assert seg.info["n_thin_part_segments"] >= 2
    if subject is None:
        # without the split the arms stay in the trunk
        assert not [t for t in shapes.purity_table(segment_nodes(idx, pts, OFF), lab) if t[2] in (3, 4)]


NO_EXTENSION = SegmentParams(extend_chains=False)  # departure M switched off
NO_EXTENSION_NO_CLAIM = SegmentParams(extend_chains=False, upper_arm_claim=False)
NO_CLAIM = SegmentParams(upper_arm_claim=False)  # segment/_upperarm.py switched off


def test_arm_chain_is_continued_along_the_upper_arm(shapes):
    # walk: the swinging arms hang against the trunk; each arm's chain, grown from the hand, stops where the
    # upper arm begins to touch the trunk (3:1.00(238) of 453 voxels). Departure M continues both chains along
    # their 3-D axis through free nodes as thin as the arm's tube: 3:0.99(399), 4:1.00(380) of 438
    idx, pts, lab = shapes.synth_body("walk")
    seg = shapes.segment_body("walk")
    ext = seg.info["extended_chains"]
    table = shapes.purity_table(seg, lab)
    assert sorted(np.bincount(lab[seg.segments[c].nodes]).argmax() for c, _, _ in ext) == [3, 4], (ext, table)
    for arm in (3, 4):
        mine = [t for t in table if t[2] == arm]
        assert len(mine) == 1 and mine[0][3] >= 0.95 and mine[0][1] >= 0.8 * np.sum(lab == arm), table
    trunk = [t for t in table if t[2] == 1]
    assert len(trunk) == 1 and trunk[0][3] >= TRUNK_PURITY_FLOOR, table
    # without it one arm's chain stops at half the arm and the trunk keeps the rest (trunk 0.84; with
    # upper_arm_claim, which gives the pressed arm's rind back to any arm chain, off too: M alone is measured)
    off = shapes.purity_table(shapes.segment_body("walk", params=NO_EXTENSION_NO_CLAIM), lab)
    assert min(t[1] / np.sum(lab == t[2]) for t in off if t[2] in (3, 4)) < 0.6, off
    assert [t[3] for t in off if t[2] == 1][0] < TRUNK_PURITY_FLOOR, off


def test_thin_part_continuing_a_chain_is_joined_to_it(shapes):
    # walk: one arm's chain, grown from the hand, stops where the upper arm lies against the trunk; the
    # split finds the upper arm beyond the buffer and joins it to that chain (4:1.00(207) -> 4:0.97(365)).
    # Departure M (extend_chains, on) continues that chain along the upper arm first, so it is off here
    idx, pts, lab = shapes.synth_body("walk")
    seg = shapes.segment_body("walk", params=NO_EXTENSION)
    assert seg.info["thin_parts_attached"], seg.info["thin_parts"]
    table = shapes.purity_table(seg, lab)
    assert sorted(t[2] for t in table) == [1, 2, 3, 4, 5, 6], table
    arm = [t for t in table if t[2] == 4][0]
    assert arm[3] >= 0.95 and arm[1] >= 0.8 * np.sum(lab == 4), table


def test_thin_part_split_rejects_an_arm_resting_on_a_thigh(shapes):
    # sitting with the hands on the thighs: arm + thigh make one thin, elongated but branched piece (with the
    # leg chains stopped at the knee, as they are without departure M)
    idx, pts, lab = shapes.synth_body("sit")
    seg = segment_nodes(idx, pts, NO_EXTENSION)
    assert seg.info["n_thin_part_segments"] == 0
    pieces = [r for r in seg.info["thin_parts"] if "spread" in r]
    assert pieces and all(r["spread"] > SegmentParams().thin_part_max_spread * r["radius_m"] for r in pieces), pieces
    # departure M continues the leg chains along the thighs (5/6:1.00(280) -> 1.00(718)); what is left of each
    # arm is then a thin piece of its own, kept (3/4:1.00(357))
    seg = segment_nodes(idx, pts)
    table = shapes.purity_table(seg, lab)
    assert sorted(t[2] for t in table) == [1, 2, 3, 4, 5, 6], table
    assert all(t[3] >= 0.95 for t in table if t[2] in LIMBS), table


def test_thin_part_split_leaves_an_open_pose_unchanged(shapes):
    idx, pts, _ = shapes.synth_body("t_pose")
    off = segment_nodes(idx, pts, OFF)
    on = shapes.segment_body("t_pose")
    assert on.info["n_thin_part_segments"] == 0 and len(on.info["thin_part_radii_m"]) == 3
    assert np.array_equal(off.segment_id, on.segment_id)


def test_fixed_thin_part_radius(shapes):
    # thin_part_radius_m > 0 overrides the relative radii (the default subject's arms at 7 cm)
    idx, pts, lab = shapes.synth_body("arms_at_sides")
    seg = segment_nodes(idx, pts, SegmentParams(thin_part_radius_m=0.07))
    assert seg.info["thin_part_radii_m"] == [pytest.approx(0.07)]
    arms = [t for t in shapes.purity_table(seg, lab) if t[2] in (3, 4)]
    assert sorted(t[2] for t in arms) == [3, 4] and all(t[3] >= 0.95 for t in arms), arms


def test_max_inscribed_radius():
    # not in segment.__all__ (segment/__init__.py belongs to the lead)
    from segment._segment import max_inscribed_radius

    occ = np.zeros((20, 20, 20), bool)
    occ[2:13, 2:18, 2:18] = True  # slab, 11 voxels thick: 6 voxels to the outside from its middle layer
    assert max_inscribed_radius(np.argwhere(occ)) == pytest.approx(6.0)


def test_local_thin_mask_on_a_rod_beside_a_slab():
    # a 2-voxel-radius rod fused along its length to a thick slab: only the rod is thin
    from segment import local_thin_mask

    occ = np.zeros((30, 20, 20), bool)
    occ[2:16, 2:18, 2:18] = True  # slab, 14 voxels thick
    x, y = np.mgrid[0:30, 0:20]
    occ[((x - 18) ** 2 + (y - 10) ** 2 <= 4.5)[:, :, None] & (np.arange(20) >= 2)[None, None, :]] = True
    idx = np.argwhere(occ)
    thin = local_thin_mask(idx, 3.5)
    from segment._segment import _node_depth

    assert np.array_equal(thin, local_thin_mask(idx, 3.5, _node_depth(idx)))  # the depth given: the same mask
    assert thin[idx[:, 0] >= 16].all()  # the rod, including its contact layer
    middle = (idx[:, 0] >= 4) & (idx[:, 0] <= 13)
    assert thin[middle].mean() < 0.1  # only the slab's edges (not covered by a ball either) are thin


def test_loop_back_contact_separates_the_arms(shapes):
    # hands on hips: each arm touches the trunk at both ends, a loop-back; the
    # paper grows it from its middle as a Type 2 segment
    idx, pts, lab = shapes.synth_body("hands_on_hips")
    seg = segment_nodes(idx, pts)
    assert seg.ok, seg.message
    table = shapes.purity_table(seg, lab)
    for arm in (3, 4):
        mine = [t for t in table if t[2] == arm]
        assert len(mine) == 1, table
        sid, size, _, purity = mine[0]
        assert purity >= 0.95 and size >= 0.6 * np.sum(lab == arm), table
        assert seg.segments[sid].seg_type == 2 and seg.end_graph.breakable[sid]


def test_rotation_within_a_near_degenerate_pair(shapes, rng):
    idx, pts, lab = shapes.synth_body("t_pose")
    seg = shapes.segment_body("t_pose")
    lam = seg.eigenvalues
    gaps = np.diff(lam) / lam[1:]
    j = int(np.argmin(gaps))
    assert gaps[j] < 0.2  # left/right limbs give a close pair
    Y = seg.embedding.copy()
    for angle in rng.uniform(0, 2 * np.pi, 2):
        c, s = np.cos(angle), np.sin(angle)
        R = np.array([[c, -s], [s, c]])
        Yr = Y.copy()
        Yr[:, j : j + 2] = Y[:, j : j + 2] @ R
        rot = segment_nodes(idx, pts, embedding=Yr)
        assert len(rot.segments) == len(seg.segments)
        assert _same_partition(seg.segment_id, rot.segment_id)


@pytest.mark.parametrize(("pose", "voxel_size_m", "subject", "solver"), [
    ("star", 0.025, None, "lobpcg"),  # 2.5 cm: below arpack_max_nodes, LOBPCG forced
    ("t_pose", 0.02, 3, "auto"),
    ("hands_on_hips", 0.02, None, "auto"),
    ("star", 0.0144, None, "auto"),  # 20k voxels: the body where scipy's lobpcg at 1e-2 moved a leg's end (ARI 0.964)
])
def test_segmentation_stable_at_tighter_tolerance(shapes, pose, voxel_size_m, subject, solver):
    """The default residual_tol's segmentation is the one at 1e-8 (docs/segment.md section 2's table).

    The bodies are the ones where a looser tolerance moved a boundary (the 1.44 cm star, t_pose subject 3)
    and two others; segmentations that differ between two converged solutions (mirror ties of symmetric
    bodies, the head/arm boundary of arms_at_sides) are section 2's "floor", not tested here.
    """
    from sklearn.metrics import adjusted_rand_score

    idx, pts, _ = shapes.synth_body(pose, voxel_size_m, subject)
    p = SegmentParams(solver=solver)
    loose = shapes.segment_body(pose, voxel_size_m, subject) if solver == "auto" else segment_nodes(idx, pts, p)
    tight = segment_nodes(idx, pts, SegmentParams(solver=solver, residual_tol=1e-8, lobpcg_maxiter=1000))
    assert loose.info["eigen"]["solver"] == tight.info["eigen"]["solver"] == "lobpcg"
    assert loose.info["eigen"]["converged"] and tight.info["eigen"]["converged"]
    assert tight.info["eigen"]["residuals"].max() < loose.info["eigen"]["tol_abs"]
    assert len(loose.segments) == len(tight.segments)
    assert _same_partition(loose.segment_id, tight.segment_id)
    assert adjusted_rand_score(tight.segment_id, loose.segment_id) >= 0.998


def test_segment_grid_and_dropped_components(shapes):
    idx, pts, lab = shapes.synth_body("star", 0.03)
    occ = np.zeros(idx.max(axis=0) + 8, bool)
    occ[tuple(idx.T)] = True
    occ[-3:, -3:, -3:] = True  # a phantom blob, not touching the body
    grid = VoxelGrid(origin_m=np.array([0.1, 0.2, 0.0]), voxel_size_m=0.03, occupancy=occ)
    calls = []
    seg = segment_grid(grid, progress=lambda stage, frac: calls.append(frac))
    assert seg.ok and seg.dropped_components == (27,)
    assert "dropped" in seg.message
    assert seg.n_nodes == idx.shape[0]
    np.testing.assert_allclose(seg.points_world, grid.index_to_world(seg.node_index))
    assert calls and calls[-1] == 1.0
    assert seg.segment_id.shape == (seg.n_nodes,) and seg.segment_id.min() >= -1
    assigned = seg.segment_id >= 0
    assert np.all(np.isfinite(seg.site_t[assigned])) and np.all(np.isnan(seg.site_t[~assigned]))
    types = seg.segment_type()
    assert np.all((types > 0) == assigned)


def test_no_structure_gives_ok_false():
    idx = np.argwhere(np.ones((4, 4, 4), bool)).astype(np.int64)
    seg = segment_nodes(idx, idx * 0.02)
    assert not seg.ok and "too few" in seg.message
    empty = segment_nodes(np.zeros((0, 3), np.int64), np.zeros((0, 3)))
    assert not empty.ok and "empty" in empty.message
    # a solid cube has no 1-D part: nothing is grown, and the result says so
    cube = np.argwhere(np.ones((14, 14, 14), bool)).astype(np.int64)
    seg = segment_nodes(cube, cube * 0.02)
    assert not seg.ok and "no 1-D structure" in seg.message
    assert seg.segments == () and np.all(seg.segment_id == -1) and seg.n_nodes == cube.shape[0]


def test_bad_input():
    with pytest.raises(EigenbodyError, match="points_world"):
        segment_nodes(np.zeros((3, 3), np.int64), np.zeros((2, 3)))
    with pytest.raises(EigenbodyError, match="node_index"):
        segment_nodes(np.zeros((3, 4), np.int64), np.zeros((3, 4)))
    with pytest.raises(EigenbodyError, match="params"):
        segment_nodes(np.zeros((3, 3), np.int64), np.zeros((3, 3)), params={"n0": 3})
    with pytest.raises(EigenbodyError, match="VoxelGrid"):
        segment_grid(np.zeros((3, 3, 3)))


def test_pictures(shapes, tmp_path):
    idx, pts, lab = shapes.synth_body("star", 0.03)
    seg = segment_nodes(idx, pts)
    for f in (plot_eigenspace(seg, tmp_path / "eig.png"), plot_segments_3d(seg, tmp_path / "seg.png"),
              plot_segments_3d(seg, tmp_path / "truth.png", labels=lab)):
        data = open(f, "rb").read()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    idx2 = np.argwhere(np.ones((40, 6), bool)).astype(np.int64)
    seg2 = segment_nodes(idx2, idx2.astype(float))
    assert plot_segments_3d(seg2, tmp_path / "flat.png")


# carves of the other open-pose cases (docs/segment.md, "On carves of renders"): reach up and random subjects 1
# and 3 hold as well (trunk 0.88-0.92, limbs 0.96-1.00); walk and run keep the upper arms in the trunk (trunk
# 0.66-0.84), the default A pose's arm takes the phantom wedge (0.83), subject 2's arms 0.89-0.95
@pytest.mark.parametrize(("pose", "subject"), [("t_pose", None), ("star", None), ("reach_up", 3)])
def test_real_carve_of_a_synth_render(pose, subject):
    # carving adds phantom voxels (7-16 % here); label_points gives each the
    # nearest part, so limb chains that take a phantom wedge at the shoulder
    # score a little lower than on voxelize_body (measured 0.951-1.000)
    synth = pytest.importorskip("synth", reason="needs synth (renders with pyrender on OSMesa)")
    carve = pytest.importorskip("carve", reason="needs carve.carve_frame")
    body = synth.pose_body(synth.default_subject() if subject is None else synth.random_subject(subject), pose)
    rig = synth.ring_rig(8)
    sil, _ = synth.render(body, rig, labels=True)
    res = carve.carve_frame(rig, sil, carve.CarveParams(voxel_size_m=0.02))
    assert res.ok, res.message
    seg = segment_grid(res.grid)
    assert seg.ok, seg.message
    table = _majority_purities(seg, body.label_points(seg.points_world))
    assert len(table) == 6 and sorted(t[0] for t in table) == [1, 2, 3, 4, 5, 6], table
    for part, purity in table:
        assert purity >= (0.93 if part in LIMBS else TRUNK_PURITY_FLOOR), table


def test_chain_cutting_the_trunk_in_two_is_trimmed():
    # departure K: the standard suite's a_pose for random_subject(4) (seed and heading of its case, ring of 8
    # cameras at 640x480, 2 cm carve): the right leg's chain grows on up the side of the trunk (1:0.51 of 2691
    # voxels) and the trunk left over falls into two pieces (7 segments); cut where the chain starts to run
    # along the free nodes, the leg is one pure chain and the trunk one segment
    synth = pytest.importorskip("synth", reason="needs synth (renders with pyrender on OSMesa)")
    carve = pytest.importorskip("carve", reason="needs carve.carve_frame")
    seed, heading = 1435281743, -143.9  # evaluation.load_suite("standard"), case clean-a_pose-s4
    rig = synth.ring_rig(n_cameras=8, width=640, height=480)
    cap = synth.synthesize(pose="a_pose", subject=4, rig=rig, frames=1, noise=None, seed=seed,
                           heading_deg=heading)
    frame = cap.frame(0)
    res = carve.carve_frame(rig, frame.silhouettes, carve.CarveParams(voxel_size_m=0.02))
    assert res.ok, res.message
    body = synth.body_from_truth(frame.truth)

    def table(params):
        seg = segment_grid(res.grid, params)
        assert seg.ok, seg.message
        return seg, _majority_purities(seg, body.label_points(seg.points_world))

    # K alone (departure Z, runon_cut, cuts such a chain too, after K: it is measured with the defaults below)
    _, before = table(SegmentParams(trim_splitting_chains=False, runon_cut=False))
    assert len(before) == 7, before  # the failure this departure addresses
    seg, after = table(SegmentParams(trim_splitting_chains=True, runon_cut=False))
    assert len(after) == 6 and sorted(t[0] for t in after) == [1, 2, 3, 4, 5, 6], after
    for part, purity in after:
        assert purity >= (0.95 if part in LIMBS else 0.85), after
    assert len(seg.info["trimmed_chains"]) == 1
    # the defaults (K, then Z): one pure chain per limb, the trunk 0.843 (Z gives the trunk the leg's 2 cm past
    # the crotch that K had left it)
    _, default = table(SegmentParams())
    assert len(default) == 6 and sorted(t[0] for t in default) == [1, 2, 3, 4, 5, 6], default
    for part, purity in default:
        assert purity >= (0.95 if part in LIMBS else 0.84), default


def _suite_carve(pose, subject, seed, heading):
    """Render and carve a standard-suite case (ring of 8 cameras at 640x480, 2 cm), spurs pruned as the
    pipeline does (voxels with < 6 of 26 neighbours, repeatedly); returns the grid and the truth body."""
    synth = pytest.importorskip("synth", reason="needs synth (renders with pyrender on OSMesa)")
    carve = pytest.importorskip("carve", reason="needs carve.carve_frame")
    from scipy import ndimage

    rig = synth.ring_rig(n_cameras=8, width=640, height=480)
    cap = synth.synthesize(pose=pose, subject=subject, rig=rig, frames=1, noise=None, seed=seed,
                           heading_deg=heading)
    frame = cap.frame(0)
    res = carve.carve_frame(rig, frame.silhouettes, carve.CarveParams(voxel_size_m=0.02))
    assert res.ok, res.message
    occ = res.grid.occupancy.copy()
    k = np.ones((3, 3, 3), np.int16)
    k[1, 1, 1] = 0
    for _ in range(10):
        drop = occ & (ndimage.convolve(occ.astype(np.int16), k, mode="constant") < 6)
        if not drop.any():
            break
        occ &= ~drop
    return VoxelGrid(res.grid.origin_m, res.grid.voxel_size_m, occ), synth.body_from_truth(frame.truth)


def test_small_body_grows_its_thin_arms():
    # departure L: the standard suite's reach_up for subject 3 (a 1.07 m child, ~1570 voxels at 2 cm; seed and
    # heading of case clean-reach_up-s3): an arm has 47 voxels, which a 40-node start cluster nearly fills, so
    # it was never grown (5 segments); with N0 at most 1.5 % of the nodes (24) it is a chain of its own
    grid, body = _suite_carve("reach_up", 3, 1136305002, 112.57)

    def table(params):
        seg = segment_grid(grid, params)
        assert seg.ok, seg.message
        return _majority_purities(seg, body.label_points(seg.points_world))

    before = table(SegmentParams(n0_max_fraction=0.0))
    assert len(before) == 5, before  # the failure this departure addresses
    after = table(SegmentParams())
    assert len(after) == 6 and sorted(t[0] for t in after) == [1, 2, 3, 4, 5, 6], after
    for part, purity in after:
        assert purity >= (0.9 if part in LIMBS else 0.8), after
