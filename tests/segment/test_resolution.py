"""The segmentation at voxel sizes other than the 2 cm every default was measured at.

The six-chain check of test_segment.py (exactly six chains, one per part, limbs >= 0.95 pure, the trunk >= 0.87)
on open poses voxelised at 1.44 cm and 2.5 cm on synth's aligned lattice. At 1.44 cm the cases below failed before
``reference_voxel_m`` (below 2 cm the stop threshold in proportion to the node spacing, O's and S's depth
tolerances in metres): a leg ran on up the pelvis (t_pose, star of subject 2) or stopped short (t_pose of
subject 1); three of them now hold with the trunk at 0.93 (before: 0.97 at 0.83 legs, 0.77, 0.72). The strict
xfails hold their figures (label:purity(size)).
"""

import numpy as np
import pytest

from segment import SegmentParams, segment_nodes
from segment._spline import resolution_params

LIMBS = (2, 3, 4, 5, 6)  # head, arms, legs (capture.PART_IDS)
TRUNK_FLOOR = 0.87
TRUNK_FLOOR_HIGH = {(0.0144, "t_pose", None): 0.93, (0.0144, "t_pose", 1): 0.93, (0.0144, "star", 2): 0.93}

_FAILS = {
    (0.0144, "walk", 2): "trunk 1:0.76(9066): the right leg's chain stops at the knee, 6:1.00(1086), its thigh "
                         "stays in the trunk",
    (0.025, "walk", 1): "5 chains: 3:0.83(247) 2:0.96(363) 5:1.00(647) 4:0.96(257) 1:0.72(3145), no right leg",
    (0.025, "t_pose", None): "arms 0.94(237): the shoulder's top (2.5 cm is left as it was)",
}
CASES = [(0.0144, "t_pose", None), (0.0144, "t_pose", 1), (0.0144, "t_pose", 2), (0.0144, "star", 2),
         (0.0144, "walk", 3), *_FAILS]
PARAMS = [pytest.param(*c, marks=[pytest.mark.xfail(strict=True, reason=_FAILS[c])] if c in _FAILS else [],
                       id=f"{100 * c[0]:g}cm-{c[1]}-{'default' if c[2] is None else c[2]}") for c in CASES]


def _table(seg, lab):
    out = []
    for s in seg.segments:
        c = np.bincount(lab[s.nodes], minlength=7)
        out.append((int(np.argmax(c)), float(c.max() / c.sum()), int(s.nodes.size)))
    return out


@pytest.mark.parametrize(("voxel_size_m", "pose", "subject"), PARAMS)
def test_open_pose_at_other_voxel_sizes_gives_six_pure_chains(shapes, voxel_size_m, pose, subject):
    seg = shapes.segment_body(pose, voxel_size_m, subject)
    _, _, lab = shapes.synth_body(pose, voxel_size_m, subject)
    assert seg.ok, seg.message
    table = _table(seg, lab)
    assert sorted(t[0] for t in table) == [1, 2, 3, 4, 5, 6], table
    for part, purity, _ in table:
        trunk = TRUNK_FLOOR_HIGH.get((voxel_size_m, pose, subject), TRUNK_FLOOR)
        assert purity >= (0.95 if part in LIMBS else trunk), table


def test_before_the_scaling_the_fixed_case_failed(shapes):
    # t_pose of the default subject at 1.44 cm with the threshold as it is at 2 cm: the left leg runs on up the
    # pelvis (5:0.83(3866), of which 630 trunk voxels); with the threshold scaled it is 1.00 pure
    idx, pts, lab = shapes.synth_body("t_pose", 0.0144, None)
    off = _table(segment_nodes(idx, pts, SegmentParams(reference_voxel_m=0.0)), lab)
    legs = [t for t in off if t[0] in (5, 6)]
    assert min(t[1] for t in legs) < 0.9, off
    on = shapes.segment_body("t_pose", 0.0144, None)
    assert on.info["resolution_scaled"]["end_error_threshold"] == pytest.approx(0.0144)
    assert on.info["resolution_scaled"]["fork_max_excess"] == pytest.approx(0.75 * 0.02 / 0.0144)


def test_resolution_params_scale_below_the_reference_only():
    p = SegmentParams()
    assert resolution_params(p, 0.02) is p
    assert resolution_params(p, 0.02 * (1 - 1e-9)) is p  # a spacing estimated from points at 2 cm
    assert resolution_params(p, 0.025) is p and resolution_params(p, 1.0) is p  # coarser; pixels, unit grids
    assert resolution_params(p, 0.01).end_error_threshold == pytest.approx(0.5 * p.end_error_threshold)
    off = SegmentParams(reference_voxel_m=0.0)
    assert resolution_params(off, 0.01) is off


def test_two_centimetre_segmentation_is_unchanged(shapes):
    # the scaling is the identity at the reference: the same segment ids as with it off
    idx, pts, _ = shapes.synth_body("star", 0.02, 2)
    on = shapes.segment_body("star", 0.02, 2)
    off = segment_nodes(idx, pts, SegmentParams(reference_voxel_m=0.0))
    assert np.array_equal(on.segment_id, off.segment_id)
    assert on.info["resolution_scaled"] == {k: getattr(SegmentParams(), k) for k in on.info["resolution_scaled"]}
