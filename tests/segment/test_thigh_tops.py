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
# O's end gate as junction_gate_as_grown was measured with (the 90th percentile against 0.85, no tilt): with the
# default gate (75th against 0.65) and runon_tube_tilt O and S take these legs back without it
OLD_GATE = dict(fork_end_percentile=90.0, fork_end_excess_scale=1.0, runon_tube_tilt=0.0)
GATE = SegmentParams(junction_gate_as_grown=True, **OLD_GATE)
NO_GATE = SegmentParams(**OLD_GATE)


@pytest.mark.parametrize("pose", ["a_pose", "reach_up"])
def test_a_leg_cut_back_by_z_is_re_decided_by_solids(shapes, pose):
    _, _, lab = shapes.synth_body(pose, 0.02, 2, OFF)
    on = shapes.segment_body(pose, 0.02, 2, GATE, OFF)
    off = shapes.segment_body(pose, 0.02, 2, NO_GATE, OFF)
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
    p_on, p_off = shapes.part_purities(on, lab), shapes.part_purities(off, lab)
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
    off = shapes.segment_body("a_pose", 0.02, 3, NO_GATE)
    assert np.array_equal(on.segment_id, off.segment_id)
    every = shapes.segment_body("a_pose", 0.02, 3, replace(GATE, junction_gate_min_cut=0.0))
    legs = [q[1] for q in shapes.part_purities(every, lab) if q[0] in (5, 6)]
    assert min(legs) < 0.95 <= min(q[1] for q in shapes.part_purities(on, lab) if q[0] in (5, 6))


def test_a_slanted_leg_keeps_a_wider_tube_past_z_cut():
    # tests/register/test_cut_thigh.py's body (a tube of radius 3 into a block 6.6 x its section, its chain run
    # on up through the block), sheared so that the limb runs up at a slant (axis z component 0.78, a spread
    # leg): with runon_tube_tilt the chain keeps past Z's plane the nodes within runon_tube_radii / 0.78 radii of
    # its axis (its top beside the block, 4.5-5.5 nodes off the axis across the slant), a superset of what it
    # keeps without; upright, it keeps the same either way
    import scipy.sparse as sp

    from segment import build_graph
    from segment._run_on import cut_run_on_chains

    g = np.stack(np.meshgrid(np.arange(-12, 17), np.arange(-12, 13), np.arange(0, 61), indexing="ij"), -1)
    g = g.reshape(-1, 3)
    d = np.array([0.4, 0.0, 0.9]) / np.linalg.norm([0.4, 0.0, 0.9])
    tube = (np.hypot(g[:, 0], g[:, 1]) <= 3.0) & (g[:, 2] <= 48)
    block = (g[:, 2] >= 41) & (np.abs(g[:, 0]) <= 8 + 4 * (g[:, 0] > 0)) & (np.abs(g[:, 1]) <= 5)
    keep = tube | block
    base = g[keep].astype(np.int64)
    x = base.astype(np.float64)
    start = np.array([0.0, 0.0, 38.0])
    s_ = (x - start) @ d
    strip = (s_ >= 0) & (np.linalg.norm(x - start - np.outer(s_, d), axis=1) <= 3.0) & (x[:, 2] >= 38)
    # the chain also holds the thigh's top beside the block, wider than its own tube (5.5 of its radius 3)
    collar = (x[:, 2] >= 41) & (x[:, 2] <= 44) & (np.hypot(x[:, 0], x[:, 1]) <= 5.5)
    chain = tube[keep] | strip | collar
    site0 = np.where(strip & (x[:, 2] > 48), 48.0 + s_ - 10.0 / d[2], np.where(chain, x[:, 2], np.nan))
    results = {}
    for shear in (0.0, 0.8):
        idx = base.copy()
        idx[:, 0] += np.rint(shear * idx[:, 2]).astype(np.int64)
        w = sp.csr_matrix(build_graph(idx, 26))
        for tilt in (0.0, 1.0):
            segid = np.where(chain, 0, -1).astype(np.int64)
            site = site0.copy()
            out = cut_run_on_chains(idx, w, segid, site, [1], 1, SegmentParams(runon_tube_tilt=tilt))
            assert len(out) == 1, (shear, tilt, out)
            results[shear, tilt] = segid == 0
    assert np.array_equal(results[0.0, 0.0], results[0.0, 1.0])  # upright: the same
    off, on = results[0.8, 0.0], results[0.8, 1.0]
    assert np.all(on[off]) and on.sum() > off.sum(), (off.sum(), on.sum())
    assert np.all(on[chain & (base[:, 2] <= 34)])  # the tube below the block is kept whole


def test_bad_fields_are_refused():
    from capture import EigenbodyError

    for kw in ({"runon_tube_tilt": -1.0}, {"runon_tube_tilt_max": 0.5}, {"junction_gate_min_cut": 1.5}):
        with pytest.raises(EigenbodyError, match=next(iter(kw))):
            SegmentParams(**kw)
