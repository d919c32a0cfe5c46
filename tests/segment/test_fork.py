"""Fork chains (departure O, ``SegmentParams.fork_chains``, on): the legs are continued past the crotch."""

import numpy as np
import pytest

from capture import EigenbodyError
from segment import SegmentParams
from segment._fork import find_forks
from segment._segment import _node_depth

# O alone (S, junction_solids, re-decides the legs' junctions after it: tests/segment/test_solids.py)
FORK = SegmentParams(fork_chains=True, junction_solids=False)
NO_FORK = SegmentParams(fork_chains=False, junction_solids=False)


def test_leg_chains_take_the_thigh_tops_beside_the_pelvis(shapes):
    # T pose, default subject: the leg chains stop at the crotch and the trunk keeps 155 voxels of each thigh
    # (trunk 0.910); continued through their own tube they take 80 voxels each, all but a few of them leg
    idx, pts, lab = shapes.synth_body("t_pose")
    on = shapes.segment_body("t_pose", params=FORK)
    off = shapes.segment_body("t_pose", params=NO_FORK)
    a, b = shapes.chains_by_label(on, lab), shapes.chains_by_label(off, lab)
    assert sorted(a) == sorted(b) == [1, 2, 3, 4, 5, 6], (a, b)
    assert b[1][1] < 0.92, b
    assert a[1][1] >= 0.94, a
    for leg in (5, 6):
        assert a[leg][0] >= b[leg][0] + 60 and a[leg][1] >= 0.99, (leg, a, b)
    # the head and the arms do not grow
    for part in (2, 3, 4):
        assert a[part] == b[part], (part, a, b)
    forks = on.info["fork_chains"]
    legs = {s.segment_id for s in on.segments if np.bincount(lab[s.nodes]).argmax() in (5, 6)}
    assert {f[0] for f in forks} == legs and {f[1] for f in forks} == legs, forks
    assert "fork_chains" not in off.info


def test_only_the_legs_are_a_fork(shapes):
    # star, random subject 1: the head and one arm have attached ends as close as the legs' (gap 1.44 radii
    # summed) and axes as aligned (cosine 0.70), but the head's tube is 1.24 times the arm's; the arms are a
    # shoulder width apart. Only the legs pass the fork test.
    idx, pts, lab = shapes.synth_body("star", 0.02, 1)
    seg = shapes.segment_body("star", 0.02, 1, params=NO_FORK)
    p = SegmentParams()
    grown = [s.segment_id for s in seg.segments if s.seg_type == 1 and np.bincount(lab[s.nodes]).argmax() != 1]
    types = [s.seg_type if s.segment_id in grown else 0 for s in seg.segments]
    _, forks = find_forks(idx.astype(float), _node_depth(idx), seg.segment_id, seg.site_t, types,
                          len(seg.segments), p)
    parts = [sorted(int(np.bincount(lab[seg.segments[i].nodes]).argmax()) for i in f[:2]) for f in forks]
    assert parts == [[5, 6]], forks
    # with the radius test loosened to 1.3 the head and an arm form a fork too
    _, loose = find_forks(idx.astype(float), _node_depth(idx), seg.segment_id, seg.site_t, types,
                          len(seg.segments), SegmentParams(fork_max_radius_ratio=1.3))
    assert len(loose) == 2, loose


def test_a_leg_chain_already_in_the_pelvis_is_not_continued(shapes):
    # T pose, random subject 2 (thin, narrow hips): the leg chains' end zones already hold 41 pelvis voxels
    # each (their depth exceeds the thigh's tube: 90th percentile 1.43 node spacings > fork_max_end_excess);
    # continuing them would take the pelvis (legs 0.954 -> 0.89). They are left as they are. (With departure Z,
    # runon_cut, on, those end zones are cut back to the thighs and O continues them: the gate is tested here on
    # the chains as they are without Z.)
    idx, pts, lab = shapes.synth_body("t_pose", 0.02, 2)
    no_z = dict(runon_cut=False, junction_solids=False)
    on = shapes.segment_body("t_pose", 0.02, 2, params=SegmentParams(fork_chains=True, **no_z))
    off = shapes.segment_body("t_pose", 0.02, 2, params=SegmentParams(fork_chains=False, **no_z))
    assert on.info["fork_chains"] == []
    assert np.array_equal(on.segment_id, off.segment_id)
    loose = SegmentParams(fork_chains=True, fork_max_end_excess=2.0, runon_cut=False)
    loose = shapes.chains_by_label(shapes.segment_body("t_pose", 0.02, 2, params=loose), lab)
    assert min(loose[5][1], loose[6][1]) < 0.95, loose


@pytest.mark.parametrize("pose", ["t_pose", "a_pose", "star", "reach_up"])
def test_open_pose_trunk_is_purer_with_forks(shapes, pose):
    # default subject, exact voxels at 2 cm: trunk 0.910 / 0.906 / 0.924 / 0.894 without, 0.949 / 0.945 / 0.970 /
    # 0.932 with; six chains, one per part, the limbs still >= 0.95 (legs 0.99-1.00)
    idx, pts, lab = shapes.synth_body(pose)
    on = shapes.chains_by_label(shapes.segment_body(pose, params=FORK), lab)
    off = shapes.chains_by_label(shapes.segment_body(pose, params=NO_FORK), lab)
    assert sorted(on) == [1, 2, 3, 4, 5, 6], on
    assert all(on[part][1] >= 0.95 for part in (2, 3, 4, 5, 6)), on
    assert on[1][1] >= 0.93 > off[1][1], (on, off)


def test_the_end_gate_reads_the_percentile_asked_for(shapes):
    # t_pose, random subject 2, without Z: the legs' end zones reach the pelvis in their top tenth (90th
    # percentile of the excess 1.43 node spacings: a gate at 0.85 shuts), while most of the zone is still the
    # thigh (its median below 0.85): read at the median, the same bound lets O continue both legs.
    no_z = dict(runon_cut=False, junction_solids=False, fork_chains=True, fork_end_excess_scale=1.0)
    p90 = shapes.segment_body("t_pose", 0.02, 2, params=SegmentParams(fork_end_percentile=90.0, **no_z))
    p50 = shapes.segment_body("t_pose", 0.02, 2, params=SegmentParams(fork_end_percentile=50.0, **no_z))
    assert p90.info["fork_chains"] == []
    assert len(p50.info["fork_chains"]) == 2 and all(f[2] > 0 for f in p50.info["fork_chains"]), p50.info


@pytest.mark.parametrize(("field", "value"), [("fork_end_percentile", 0.0), ("fork_end_percentile", 100.5), ("fork_end_excess_scale", 0.0)])
def test_a_bad_end_percentile_is_refused(field, value):
    with pytest.raises(EigenbodyError, match="fork_end_percentile"):
        SegmentParams(**{field: value})
