"""The thigh's top after departure Z's cut: S's end gate reads a leg Z cut back as O found it.

Off the aligned lattice Z (``runon_cut``) cuts subject 2's legs at the crotch (91-93 nodes a leg); O
(``fork_chains``) continues them up the thigh's wedge, and S (``junction_solids``) must then re-decide their
junction. Read after O, S's end gate (``junction_max_end_excess``) found the continued end deeper than the chain's
local tube and skipped both legs; ``junction_gate_as_grown`` (opt-in) reads the gate on the chain O was given.
"""

from dataclasses import replace

import numpy as np
import pytest

from segment import SegmentParams

OFF = (0.01, 0.01, 0.01)
GATE = SegmentParams(junction_gate_as_grown=True)


def _parts(seg, lab):
    """(majority truth part, purity, node count) per segment."""
    out = []
    for s in seg.segments:
        c = np.bincount(lab[s.nodes], minlength=7)
        out.append((int(np.argmax(c)), c.max() / c.sum(), s.nodes.size))
    return out


@pytest.mark.parametrize("pose", ["a_pose", "reach_up"])
def test_a_leg_cut_back_by_z_is_re_decided_by_solids(shapes, pose):
    _, _, lab = shapes.synth_body(pose, 0.02, 2, OFF)
    on = shapes.segment_body(pose, 0.02, 2, GATE, OFF)
    off = shapes.segment_body(pose, 0.02, 2, None, OFF)
    # Z cut both legs back by more than junction_gate_min_cut of their nodes
    cuts = on.info["runon_cut"]
    assert len(cuts) == 2 and all(g >= 80 for _, _, g in cuts), cuts
    legs_on = {r["chain"]: r["gained"] for r in on.info["junction_solids"]}
    legs_off = {r["chain"] for r in off.info["junction_solids"]}
    forks = [c for f in on.info["fork_chains"] for c in f[:1]]
    assert len(forks) == 2
    for c in forks:
        assert c not in legs_off  # the gate read after O skips the continued legs
        assert legs_on.get(c, 0) >= 20, on.info["junction_solids"]
    p_on, p_off = _parts(on, lab), _parts(off, lab)
    trunk_on = [q[1] for q in p_on if q[0] == 1]
    trunk_off = [q[1] for q in p_off if q[0] == 1]
    assert len(trunk_on) == 1 and trunk_on[0] >= 0.95 > trunk_off[0], (p_on, p_off)
    assert sorted(q[0] for q in p_on) == [1, 2, 3, 4, 5, 6]
    assert all(q[1] >= 0.975 for q in p_on if q[0] in (5, 6)), p_on
    # the core (register's input) is the same either way
    assert np.array_equal(on.core.segment_id, off.core.segment_id)


def test_a_small_cut_leaves_a_leg_that_reached_the_hip_as_it_was(shapes):
    # aligned a_pose, subject 3: Z gives back 26 of 784 nodes a leg (0.033 < junction_gate_min_cut): the leg
    # already reached the hip joint and S, had it run, would take 28 pelvis voxels a leg (0.953 -> 0.922)
    _, _, lab = shapes.synth_body("a_pose", 0.02, 3)
    on = shapes.segment_body("a_pose", 0.02, 3, GATE)
    assert len(on.info["runon_cut"]) == 2 and all(g < 40 for _, _, g in on.info["runon_cut"])
    off = shapes.segment_body("a_pose", 0.02, 3)
    assert np.array_equal(on.segment_id, off.segment_id)
    every = shapes.segment_body("a_pose", 0.02, 3, replace(GATE, junction_gate_min_cut=0.0))
    legs = [q[1] for q in _parts(every, lab) if q[0] in (5, 6)]
    assert min(legs) < 0.95 <= min(q[1] for q in _parts(on, lab) if q[0] in (5, 6))
