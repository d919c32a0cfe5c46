"""Departure S: the junction voxels re-decided by solids (segment/_solids.py, SegmentParams.junction_*)."""

import numpy as np
import pytest

from capture import EigenbodyError
from segment import SegmentParams
from segment._solids import crease_plane

# S alone, on every limb chain (the default re-decides the legs only, after O: junction_limbs="forks")
SOLIDS = SegmentParams(junction_solids=True, fork_chains=False, junction_limbs="all")
NEITHER = SegmentParams(junction_solids=False, fork_chains=False)


def _tube_into_block(slope: float):
    """Nodes of a tube (radius 3, along +z, z < face) entering a wide block whose face is z = slope * x."""
    g = np.stack(np.meshgrid(np.arange(-12, 13), np.arange(-12, 13), np.arange(-20, 14), indexing="ij"), -1)
    g = g.reshape(-1, 3)
    face = slope * g[:, 0]
    tube = (np.hypot(g[:, 0], g[:, 1]) <= 3.0) & (g[:, 2] < face)
    block = (g[:, 2] >= face) & (g[:, 2] <= face + 10)
    return g[tube | block].astype(float)


@pytest.mark.parametrize("slope", [0.0, 0.5])
def test_crease_plane_is_the_face_the_tube_enters(slope):
    # the crease of a tube entering a block is where the block's face cuts the tube: per sector half a layer
    # before the first layer that widens. A face across the axis gives the plane of the face; a slanted one
    # a plane tilted the same way, more steeply (a sector widens where the face is ``widen`` beyond the tube,
    # farther along a slanted face: tilt 3.4 for the face's 1.5 at the tube's radius)
    X = _tube_into_block(slope)
    R = 3.0
    s, q1, q2 = X[:, 2] + 2.0, X[:, 0], X[:, 1]  # the chain's end two layers before the face on the axis
    coef, crease = crease_plane(s, q1, q2, np.hypot(q1, q2), R, sectors=12, widen=1.5, reach=2.0)
    assert np.all(crease < np.ceil(2.0 * R)), crease  # every sector widens
    assert abs(coef[2]) <= 0.3, coef
    if slope == 0:
        assert abs(coef[0] - 1.5) <= 0.6 and abs(coef[1]) <= 0.3, coef  # the face, less half a layer
    else:
        assert slope * R <= coef[1] <= 3 * slope * R and crease[np.argmax(np.cos(
            (np.arange(12) + 0.5) / 12 * 2 * np.pi - np.pi))] > crease.min() + 2, (coef, crease)


def test_a_tube_that_never_widens_gives_the_lowest_crease():
    # a straight tube with no block: no sector widens, the plane falls back to a constant at the reach
    g = np.stack(np.meshgrid(np.arange(-4, 5), np.arange(-4, 5), np.arange(-10, 10), indexing="ij"), -1)
    X = g.reshape(-1, 3).astype(float)
    X = X[np.hypot(X[:, 0], X[:, 1]) <= 3.0]
    coef, crease = crease_plane(X[:, 2], X[:, 0], X[:, 1], np.hypot(X[:, 0], X[:, 1]), 3.0, reach=1.0)
    assert np.all(crease == 3.0) and np.allclose(coef, [3.0, 0.0, 0.0]), (coef, crease)


def test_on_by_default_and_bad_choices_are_refused():
    p = SegmentParams()
    assert p.junction_solids and p.fork_chains and p.junction_limbs == "necks"
    with pytest.raises(EigenbodyError, match="junction_trunk_model"):
        SegmentParams(junction_trunk_model="tube")
    with pytest.raises(EigenbodyError, match="junction_limbs"):
        SegmentParams(junction_limbs="arms")
    with pytest.raises(EigenbodyError, match="junction_neck"):
        SegmentParams(junction_neck_min_fraction=1.5)


def test_by_default_the_legs_and_the_neck_are_re_decided_not_the_arms(shapes):
    # T pose, default subject, O then S on the fork (the legs) and on chains the body widens around (the head:
    # 8 of 12 sectors within 1.5 radii; the arms 4 of 12, the shoulder's top runs on): the arms keep their
    # chains as grown (with "all" they take the shoulder's top: 0.993 -> 0.985), the head takes 14 neck voxels
    # at purity 1.00, the trunk 0.910 -> 0.970
    idx, pts, lab = shapes.synth_body("t_pose")
    seg = shapes.segment_body("t_pose")
    part = {s.segment_id: int(np.bincount(lab[s.nodes]).argmax()) for s in seg.core.segments}
    assert sorted(part[r["chain"]] for r in seg.info["junction_solids"]) == [2, 5, 6], seg.info["junction_solids"]
    before, after = shapes.chains_by_label(seg.core, lab), shapes.chains_by_label(seg, lab)
    for arm in (3, 4):
        assert after[arm] == before[arm], (arm, before, after)
    assert after[2][0] >= before[2][0] + 10 and after[2][1] == 1.0, (before, after)
    assert after[1][1] >= before[1][1] + 0.05 and min(after[5][1], after[6][1]) >= 0.99, (before, after)
    # forks only: the head as grown too
    forks = shapes.chains_by_label(shapes.segment_body("t_pose", params=SegmentParams(junction_limbs="forks")), lab)
    assert forks[2] == before[2] and forks[1][1] < after[1][1], (forks, after)


def test_the_head_takes_its_neck_back_from_the_trunk(shapes):
    # T pose, default subject: the head chain stops two layers above the truth's neck boundary (the trunk holds
    # 34 head voxels); with S the head's tube (local radius 3.06 node spacings, the neck's) takes 14 of them at
    # purity 1.00 (trunk 0.910 -> 0.914); the legs take 1 each (the thigh tops beside the pelvis are deeper
    # than the tube closed at the chain's end), the arms 6 each (0.993 -> 0.985: the shoulder's top is as thin
    # as the arm)
    idx, pts, lab = shapes.synth_body("t_pose")
    base = shapes.segment_body("t_pose", params=NEITHER)
    seg = shapes.segment_body("t_pose", params=SOLIDS)
    assert "junction_solids" not in base.info
    rec = {np.bincount(lab[seg.segments[r["chain"]].nodes]).argmax(): r for r in seg.info["junction_solids"]}
    assert sorted(rec) == [2, 3, 4, 5, 6], rec
    before, after = shapes.chains_by_label(base, lab), shapes.chains_by_label(seg, lab)
    assert rec[2]["gained"] >= 10 and rec[2]["given"] == 0, rec
    assert after[2][0] == before[2][0] + rec[2]["gained"] and after[2][1] >= 0.99, after
    head_in_trunk = [int(np.sum(lab[s.nodes] == 2)) for g in (base, seg) for s in g.segments
                     if np.bincount(lab[s.nodes]).argmax() == 1]
    assert head_in_trunk[1] <= head_in_trunk[0] - 10, head_in_trunk
    assert all(after[p][1] >= 0.95 for p in (2, 3, 4, 5, 6)), after
    assert after[1][1] > before[1][1], (before, after)
    head = next(s for s in seg.segments if s.segment_id == rec[2]["chain"])
    assert np.all(np.diff(head.site_t) >= 0) and len(seg.segments) == len(base.segments)


def test_a_chain_already_in_the_trunk_is_left_as_it_is(shapes):
    # T pose, random_subject(2): the leg chains' end zones already hold pelvis voxels (90th percentile of the
    # excess over the tube 1.57 node spacings > junction_max_end_excess 0.85): not re-decided. Without the gate
    # they take more pelvis (legs 0.954 -> 0.914)
    # (with departure Z, runon_cut, on, those end zones are cut back to the thighs first: the gate is tested on the
    # chains as they are without Z)
    idx, pts, lab = shapes.synth_body("t_pose", 0.02, 2)
    seg = shapes.segment_body("t_pose", 0.02, 2, params=SegmentParams(
        junction_solids=True, fork_chains=False, junction_limbs="all", runon_cut=False))
    legs = [s.segment_id for s in seg.segments if np.bincount(lab[s.nodes]).argmax() in (5, 6)]
    assert len(legs) == 2 and not any(r["chain"] in legs for r in seg.info["junction_solids"]), seg.info
    ungated = shapes.segment_body("t_pose", 0.02, 2, params=SegmentParams(
        junction_solids=True, fork_chains=False, junction_limbs="all", junction_max_end_excess=10.0,
        runon_cut=False))
    assert min(shapes.chains_by_label(ungated, lab)[p][1] for p in (5, 6)) < 0.95
