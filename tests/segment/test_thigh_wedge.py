"""The outer top of a swinging thigh: S's looser bound beside the leg chain before its end (opt-in).

Aligned walk, default subject (exact voxels, 2 cm): after O and S the trunk still holds 105 + 36 leg voxels on
the outer / back top of the swinging thigh, beside the leg chain's slanted end (s < 0 along its tube's axis) and
inside its tube, but 0.6-1.4 node spacings deeper than the tube (S's bound: ``junction_tol`` 0.4).
``junction_side_factor`` (1.75, on) loosens the bound there only, for fork chains (the legs).
"""

import numpy as np
import pytest

from capture import EigenbodyError
from segment import SegmentParams

SIDE = SegmentParams()
OFF = SegmentParams(junction_side_factor=1.0)


def test_the_swinging_thighs_top_leaves_the_trunk(shapes):
    _, _, lab = shapes.synth_body("walk", 0.02, None)
    on = shapes.segment_body("walk", 0.02, None, SIDE)
    off = shapes.segment_body("walk", 0.02, None, OFF)
    p_on, p_off = shapes.part_purities(on, lab), shapes.part_purities(off, lab)
    assert sorted(q[0] for q in p_on) == [1, 2, 3, 4, 5, 6]
    trunk_on = [q for q in p_on if q[0] == 1]
    trunk_off = [q for q in p_off if q[0] == 1]
    # off: 0.948 (105 + 36 leg voxels); on: 0.951 (95 + 32), and the trunk is smaller
    assert trunk_on[0][1] >= 0.95 > trunk_off[0][1], (p_on, p_off)
    assert trunk_on[0][2] < trunk_off[0][2]
    legs_on = {q[0]: q for q in p_on if q[0] in (5, 6)}
    legs_off = {q[0]: q for q in p_off if q[0] in (5, 6)}
    for part in (5, 6):
        assert legs_on[part][1] >= 0.975, p_on
        assert legs_on[part][2] > legs_off[part][2]  # the leg took voxels
    # S gains more on the legs than with the default bound
    gained_on = sum(r["gained"] for r in on.info["junction_solids"])
    gained_off = sum(r["gained"] for r in off.info["junction_solids"])
    assert gained_on > gained_off
    # S runs after the core (register's input): it is the same either way
    assert np.array_equal(on.core.segment_id, off.core.segment_id)


@pytest.mark.parametrize("value", [0.5, -1.0, float("nan")])
def test_a_factor_below_one_is_refused(value):
    with pytest.raises(EigenbodyError, match="junction_side_factor"):
        SegmentParams(junction_side_factor=value)


def test_only_the_legs_get_the_looser_bound(shapes):
    # T pose: the head is re-decided by S as a neck, not a fork; its gain is the same with the factor on or off
    on = shapes.segment_body("t_pose", 0.02, None, SIDE)
    off = shapes.segment_body("t_pose", 0.02, None, OFF)
    forks = {c for f in on.info["fork_chains"] for c in f[:2]}
    g_on = {r["chain"]: r["gained"] for r in on.info["junction_solids"]}
    g_off = {r["chain"]: r["gained"] for r in off.info["junction_solids"]}
    necks = [c for c in g_on if c not in forks]
    assert necks and all(g_on[c] == g_off[c] for c in necks), (g_on, g_off)
    assert sum(g_on[c] for c in forks if c in g_on) >= sum(g_off.get(c, 0) for c in forks)
