"""Folded legs (crouch, sit): departure R must not grow a chain on into the trunk.

Sitting and crouching, the legs' chains are the shins with the feet and the thighs stay in the root's
segment: departure R's continuation from the knee stops at its first window on the end test (first-step
end error 0.030-0.046 against ``end_error_threshold`` 0.02; still 0.06-0.12 at twice the threshold),
because past the knee the thigh's eigen-curve runs beside the arm's (the hand at the knee) instead of
being one 1-D curve. Loosening R there is not safe: on crouch ``random_subject(4)`` the head chain's
continuation past the neck is 2,756 trunk nodes with spread 0.0098 (under ``bend_max_spread``) at twice
the end threshold, kept out only by ``bend_max_depth_ratio``. These tests hold every limb chain pure on
these poses, whatever R's gates become (docs/segment.md, R).
"""

from __future__ import annotations

import pytest

LEGS = (5, 6)


@pytest.mark.parametrize("pose,subject", [("crouch", 4), ("sit", 3)])
def test_folded_limb_chains_stay_pure(shapes, pose, subject):
    _, _, labels = shapes.synth_body(pose, 0.02, subject)
    seg = shapes.segment_body(pose, 0.02, subject)
    assert seg.ok, seg.message
    table = shapes.purity_table(seg, labels)
    root = max(table, key=lambda r: r[1])
    limbs = [r for r in table if r is not root and r[2] != 1]
    legs = [r for r in limbs if r[2] in LEGS]
    assert len(legs) == 2, table  # one chain per leg (the shins with the feet)
    for sid, size, part, purity in limbs:
        assert purity >= 0.95, (pose, subject, sid, size, part, purity, table)
    # the root holds the trunk, not a limb continued into it
    assert root[2] == 1, table
