"""Departure Y (``bent_tube``, segment/_bent_tube.py, off by default: it costs the standard suite end to end): a
chain stopped at a bend (a bent knee) is continued along the next segment's own 3-D tube."""

import numpy as np
import pytest

from capture import EigenbodyError
from segment import SegmentParams

OFF = SegmentParams(bent_tube=False)
ON = SegmentParams(bent_tube=True)
NECK = SegmentParams(thin_part_neck_conductance=0.001, bent_tube=True)


def _leg(shapes, seg, lab, part):
    """(nodes, purity) of the chain whose majority is ``part``."""
    size, purity = shapes.chains_by_label(seg, lab)[part]
    return size, purity


def _assert_six_chains(shapes, seg, lab, trunk_floor):
    """Six chains, one per part, limbs >= 0.95 and the trunk >= trunk_floor; every limb chain Type 1 and joined."""
    table = shapes.purity_table(seg, lab)
    assert len(seg.segments) == 6 and sorted(t[2] for t in table) == [1, 2, 3, 4, 5, 6], table
    assert all(t[3] >= (0.95 if t[2] != 1 else trunk_floor) for t in table), table
    for s in seg.segments:
        if np.bincount(lab[s.nodes]).argmax() != 1:
            assert s.seg_type == 1
            assert any(s.segment_id in (c.a.segment_id, c.b.segment_id) for c in seg.end_graph.connections)

def test_shank_stopped_at_the_knee_is_grown_up_the_thigh(shapes):
    assert not SegmentParams().bent_tube  # off by default (docstring: the standard suite end to end)
    # run, random_subject(1): leg 6's chain is the shank (579 of 1405 voxels, knee bent ~75 deg); the thigh's
    # 826 voxels stay in the trunk (0.727). Y follows the thigh's tube from the knee: 6:0.960(1424)
    idx, pts, lab = shapes.synth_body("run", 0.02, 1)
    off = shapes.segment_body("run", 0.02, 1, OFF)
    on = shapes.segment_body("run", 0.02, 1, ON)
    n_leg = np.sum(lab == 6)
    size, purity = _leg(shapes, off, lab, 6)
    assert size * purity < 0.5 * n_leg, (size, purity)
    size, purity = _leg(shapes, on, lab, 6)
    assert purity >= 0.95 and size * purity >= 0.9 * n_leg, (size, purity)
    assert _leg(shapes, on, lab, 1)[1] >= _leg(shapes, off, lab, 1)[1] + 0.1
    leg_id = next(t[0] for t in shapes.purity_table(on, lab) if t[2] == 6)
    rec = [r for r in on.info["bent_tube"] if r[0] == leg_id]
    assert len(rec) == 1 and rec[0][3] <= SegmentParams().bent_tube_max_radius_ratio, on.info["bent_tube"]


def test_run_s1_gives_six_pure_chains_with_the_neck_split(shapes):
    # with the thin piece's neck split as well (F, thin_part_neck_conductance 0.001, off by default: it costs
    # hand_on_knee s4 end to end), run s1 meets the six-chain test: arm 4:0.953(489), leg 6:0.978(1393),
    # trunk 0.932; without Y the trunk is 0.788 and leg 5's chain has no end-graph join
    idx, pts, lab = shapes.synth_body("run", 0.02, 1)
    seg = shapes.segment_body("run", 0.02, 1, NECK)
    _assert_six_chains(shapes, seg, lab, 0.89)
    off = shapes.segment_body("run", 0.02, 1, SegmentParams(thin_part_neck_conductance=0.001, bent_tube=False))
    assert shapes.chains_by_label(off, lab)[1][1] < 0.89


def test_folded_legs_by_a_hand_on_the_knee_are_grown_up_the_thigh(shapes):
    # hand_on_knee, random_subject(3): both leg chains stop at the knee (289 and 680 of ~800 voxels); Y grows
    # both up the thigh (5:0.979(716), 6:0.991(787)), trunk 0.768 -> 0.893
    idx, pts, lab = shapes.synth_body("hand_on_knee", 0.02, 3)
    off = shapes.segment_body("hand_on_knee", 0.02, 3, OFF)
    on = shapes.segment_body("hand_on_knee", 0.02, 3, ON)
    for part in (5, 6):
        s_off, p_off = _leg(shapes, off, lab, part)
        s_on, p_on = _leg(shapes, on, lab, part)
        assert p_on >= 0.95 and s_on * p_on > s_off * p_off + 80, (part, s_off, p_off, s_on, p_on)
    assert _leg(shapes, on, lab, 1)[1] >= _leg(shapes, off, lab, 1)[1] + 0.05


def test_straight_limbs_are_left_alone(shapes):
    # T pose: every chain's attached end meets the trunk, thicker than the chain (or no tube long enough)
    on = shapes.segment_body("t_pose", 0.02, None, ON)
    off = shapes.segment_body("t_pose", 0.02, None, OFF)
    assert on.info["bent_tube"] == []
    assert np.array_equal(on.segment_id, off.segment_id)


@pytest.mark.parametrize("field", ["bent_tube_ball", "bent_tube_max_radius_ratio", "bent_tube_factor",
                                   "bent_tube_min_length", "bent_tube_max_gain"])
def test_negative_fields_are_refused(field):
    with pytest.raises(EigenbodyError, match=field):
        SegmentParams(**{field: -1.0})


def test_run_s1_off_the_lattice_gives_six_pure_chains(shapes):
    # 1 cm off the lattice (the six-chain test's OFF_LATTICE_M) run s1 has all six chains without Y, but leg 6's
    # chain is the shank (570 of 1408) and the trunk 0.79 holds 838 of its thigh voxels; with Y (session 10, at
    # 67ab7e1) the thigh is taken, 6:0.987(1340), and the six-chain checks hold (trunk 0.932)
    pos = (0.01, 0.01, 0.01)
    idx, pts, lab = shapes.synth_body("run", 0.02, 1, pos)
    off = shapes.segment_body("run", 0.02, 1, OFF, pos)
    assert shapes.chains_by_label(off, lab)[1][1] < 0.87
    seg = shapes.segment_body("run", 0.02, 1, ON, pos)
    _assert_six_chains(shapes, seg, lab, 0.87)
    size, purity = _leg(shapes, seg, lab, 6)
    assert size * purity >= 0.9 * np.sum(lab == 6), (size, purity)


def test_length_floor_leaves_a_head_past_its_neck_alone(shapes):
    # run s3 1 cm off the lattice: Y continues leg 6 up its thigh (4.7 rt, +359 nodes) and the head past its
    # neck into the shoulders (3.2 rt, +58 nodes: head 0.912); with bent_tube_min_length 3.5 only the leg
    pos = (0.01, 0.01, 0.01)
    idx, pts, lab = shapes.synth_body("run", 0.02, 3, pos)
    on = shapes.segment_body("run", 0.02, 3, ON, pos)
    floor = shapes.segment_body("run", 0.02, 3, SegmentParams(bent_tube=True, bent_tube_min_length=3.5), pos)
    part_on = {s.segment_id: int(np.bincount(lab[s.nodes]).argmax()) for s in on.segments}
    part_fl = {s.segment_id: int(np.bincount(lab[s.nodes]).argmax()) for s in floor.segments}
    assert sorted(part_on[r[0]] for r in on.info["bent_tube"]) == [2, 6], on.info["bent_tube"]
    assert [part_fl[r[0]] for r in floor.info["bent_tube"]] == [6], floor.info["bent_tube"]
    assert _leg(shapes, on, lab, 2)[1] < 0.95
    assert _leg(shapes, floor, lab, 2)[1] >= 0.99
    size, purity = _leg(shapes, floor, lab, 6)
    assert purity >= 0.95 and size * purity >= 0.9 * np.sum(lab == 6), (size, purity)


def test_gain_cap_refuses_a_continuation_larger_than_the_chain(shapes):
    # run s1 1 cm off the lattice: Y adds 620 nodes to the 570-node shank (1.09 x); a cap of 2 keeps it, 0.5
    # refuses it (the coarse noisy walk s3 carve's arm chain, 90 nodes, gets +283 trunk nodes: 3.1 x)
    pos = (0.01, 0.01, 0.01)
    idx, pts, lab = shapes.synth_body("run", 0.02, 1, pos)
    on = shapes.segment_body("run", 0.02, 1, ON, pos)
    kept = shapes.segment_body("run", 0.02, 1, SegmentParams(bent_tube=True, bent_tube_max_gain=2.0), pos)
    cut = shapes.segment_body("run", 0.02, 1, SegmentParams(bent_tube=True, bent_tube_max_gain=0.5), pos)
    assert np.array_equal(kept.segment_id, on.segment_id)
    assert cut.info["bent_tube"] == []
    assert np.array_equal(cut.segment_id, shapes.segment_body("run", 0.02, 1, OFF, pos).segment_id)
