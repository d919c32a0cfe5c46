"""A body in other units is segmented and registered the same with ``reference_body_rule="all"``.

Register's rules are ratios (to the stature, a chain's length or radius), and with the body rule segment keys every
resolution rule and the end graph's join distance on the body's own size in voxels (tests/segment/test_units.py).
So the same voxels in millimetres, or in units of 100 m, give the same labels and joints scaled by the units.
"""

import numpy as np
import pytest

from register import register
from segment import SegmentParams, segment_nodes

BODY = SegmentParams(reference_body_rule="all")


@pytest.fixture(scope="module")
def walk_off_lattice():
    import synth

    body = synth.pose_body(synth.default_subject(), "walk", position_m=(0.01, 0.01, 0.01))
    origin, occ, lab = synth.voxelize_body(body, 0.02)
    idx = np.argwhere(occ).astype(np.int64)
    return idx, origin + 0.02 * idx, lab[occ]


@pytest.mark.parametrize("units", [1000.0, 0.01], ids=["millimetres", "hectometres"])
def test_body_rule_registers_the_same_in_other_units(walk_off_lattice, units):
    idx, pts, truth = walk_off_lattice
    a = register(segment_nodes(idx, pts, BODY))
    b = register(segment_nodes(idx, units * pts, BODY))
    assert a.ok and b.ok, (a.message, b.message)
    assert np.mean(a.labels == truth) > 0.9  # a right registration to begin with
    assert np.array_equal(a.labels, b.labels)
    assert b.stature_m == pytest.approx(units * a.stature_m, rel=1e-6)
    assert set(a.joints_world) == set(b.joints_world)
    for name, xyz in a.joints_world.items():
        assert np.allclose(units * np.asarray(xyz), b.joints_world[name], rtol=1e-6, atol=1e-9 * units), name


def test_metric_rule_does_not_in_hectometres(walk_off_lattice):
    # why the body rule exists: the default (metric) rule takes 0.0002-unit voxels for a lattice 100 times finer
    # than 2 cm, and 0.10 units of end distance for 500 voxels; the body is not registered as in metres
    idx, pts, _ = walk_off_lattice
    a = register(segment_nodes(idx, pts))
    b = register(segment_nodes(idx, 0.01 * pts))
    assert not np.array_equal(a.labels, b.labels)
