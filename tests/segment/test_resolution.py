"""The segmentation at voxel sizes other than the 2 cm every default was measured at.

The six-chain check of test_segment.py (exactly six chains, one per part, limbs >= 0.95 pure, the trunk >= 0.87)
on open poses voxelised at 1.44 cm and 2.5 cm, on synth's aligned lattice and shifted by (1, 1, 1) cm. At 1.44 cm
the cases below failed before ``reference_voxel_m`` (below 2 cm the stop threshold in proportion to the node
spacing, O's and S's depth tolerances in metres): a leg ran on up the pelvis (t_pose, walk of subject 3) or the
trunk kept a leg (star of subject 2). The shifted cases need ``reference_step_scaling`` too (off by default: the
step in proportion to the node spacing), without which both legs stop short (subject 1) or one runs on. The
strict xfails hold their figures (label:purity(size)). Above 2 cm (2.5 and 3 cm) ``reference_coarse_trim_factor`` 2
lowers the end trim's bar from 3 to 2 x the chain's median step error: before it, an arm's or a leg's last steps
into the shoulder or the pelvis were kept (the cases below marked "before"). It is off by default (3: over the
standard suite's four grid phases at 2.5 cm it loses), so these cases set it; it then applies only where the body
is coarse in voxels too (``reference_body_rule="coarse"``), as the bodies of these cases are.
tests/segment/test_units.py: the body rule in other units."""

from dataclasses import replace

import numpy as np
import pytest

from segment import SegmentParams, segment_nodes
from segment._spline import resolution_params

LIMBS = (2, 3, 4, 5, 6)  # head, arms, legs (capture.PART_IDS)
TRUNK_FLOOR = 0.87
SHIFT = (0.01, 0.01, 0.01)
ALIGNED = (0.0, 0.0, 0.0)
STEP = SegmentParams(reference_step_scaling=True)  # the shifted cases (below)
COARSE_TRIM = 2.0  # reference_coarse_trim_factor for the cases above 2 cm (off by default: see its docstring)


def _params(voxel_size_m, position_m):
    p = STEP if position_m == SHIFT else SegmentParams()
    return replace(p, reference_coarse_trim_factor=COARSE_TRIM) if voxel_size_m > 0.02 else p

_FAILS = {
    (0.0144, "walk", 2, ALIGNED): "trunk 1:0.76(9066): the right leg's chain stops at the knee, 6:1.00(1086), its "
                                  "thigh stays in the trunk",
    (0.025, "walk", 1, ALIGNED): "5 chains: 3:0.83(247) 2:0.96(363) 5:1.00(647) 4:0.96(257) 1:0.72(3145), no right "
                                 "leg (the coarse end trim does not reach it)",
    (0.025, "t_pose", None, ALIGNED): "arms 0.94(237): the shoulder's top (the coarse end trim does not reach it)",
    (0.03, "t_pose", 2, ALIGNED): "legs 0.93(298): O's end gate at the 75th percentile (AF, session 10) continues "
                                  "both legs 29 nodes into the pelvis; at the 90th (before AF) O is shut and S "
                                  "takes the thighs' tops, legs 0.97(285). The trim's gain on the arms holds: "
                                  "0.89(102) -> 0.98(93)",
}
CASES = [
    (0.0144, "t_pose", None, ALIGNED),  # before: leg 5:0.83(3866), run on up the pelvis
    (0.0144, "star", 2, ALIGNED),  # before: trunk 1:0.72(9679)
    (0.0144, "walk", 3, ALIGNED),  # before: leg 5:0.87(2448)
    (0.0144, "t_pose", 1, SHIFT),  # before: legs 2321 / 2263 voxels, trunk 1:0.77(16105); no step: 0.79
    (0.0144, "reach_up", 3, SHIFT),  # before: leg 6:0.69(3152); no step: 5:0.93(2302)
    (0.025, "reach_up", 3, ALIGNED),  # before: arms 0.90(200)
    (0.025, "walk", 2, SHIFT),  # before: arm 4:0.94(162)
    *_FAILS,
]
PARAMS = [pytest.param(*c, marks=[pytest.mark.xfail(strict=True, reason=_FAILS[c])] if c in _FAILS else [],
                       id=f"{100 * c[0]:g}cm-{c[1]}-{'default' if c[2] is None else c[2]}"
                          f"{'-shifted' if c[3] != ALIGNED else ''}") for c in CASES]


def _table(seg, lab):
    out = []
    for s in seg.segments:
        c = np.bincount(lab[s.nodes], minlength=7)
        out.append((int(np.argmax(c)), float(c.max() / c.sum()), int(s.nodes.size)))
    return out


@pytest.mark.parametrize(("voxel_size_m", "pose", "subject", "position_m"), PARAMS)
def test_open_pose_at_other_voxel_sizes_gives_six_pure_chains(shapes, voxel_size_m, pose, subject, position_m):
    seg = shapes.segment_body(pose, voxel_size_m, subject, _params(voxel_size_m, position_m), position_m)
    _, _, lab = shapes.synth_body(pose, voxel_size_m, subject, position_m)
    assert seg.ok, seg.message
    table = _table(seg, lab)
    assert sorted(t[0] for t in table) == [1, 2, 3, 4, 5, 6], table
    for part, purity, _ in table:
        assert purity >= (0.95 if part in LIMBS else TRUNK_FLOOR), table


def test_before_the_scaling_the_fixed_case_failed(shapes):
    # t_pose of the default subject at 1.44 cm with the thresholds as written (measured at 2 cm): the left leg
    # runs on up the pelvis (5:0.83(3866), 630 trunk voxels; measured with departure Z off, which would cut
    # that leg back too); scaled, every limb is 1.00 pure
    idx, pts, lab = shapes.synth_body("t_pose", 0.0144, None)
    off = _table(segment_nodes(idx, pts, SegmentParams(reference_voxel_m=0.0, runon_cut=False)), lab)
    assert min(t[1] for t in off if t[0] in (5, 6)) < 0.9, off
    on = shapes.segment_body("t_pose", 0.0144, None)
    scaled = on.info["resolution_scaled"]
    assert scaled["end_error_threshold"] == pytest.approx(0.0144)
    assert scaled["step_fraction"] == SegmentParams().step_fraction  # reference_step_scaling is off
    assert scaled["fork_max_excess"] == pytest.approx(0.75 / 0.72)


def test_resolution_params_scale_below_the_reference_only():
    p = SegmentParams()
    assert resolution_params(p, 0.02) is p
    assert resolution_params(p, 0.02 * (1 - 1e-9)) is p  # a spacing estimated from points at 2 cm
    assert resolution_params(p, 1.0) is p  # pixels, unit grids
    assert resolution_params(p, 0.025, 3800) == p  # coarser: the end trim's factor is lowered only when asked (off)
    c = replace(p, reference_coarse_trim_factor=COARSE_TRIM)
    assert resolution_params(c, 0.025) is c  # no body measure: the body gate keeps the trim as it is
    coarse = resolution_params(c, 0.025, 3800)  # coarser (and so is the body): only the end trim's factor is lowered
    assert coarse == replace(c, end_trim_factor=COARSE_TRIM) and COARSE_TRIM < p.end_trim_factor
    assert resolution_params(replace(p, reference_coarse_trim_factor=p.end_trim_factor), 0.03).end_trim_factor == p.end_trim_factor
    half = resolution_params(p, 0.01)
    assert half.end_error_threshold == pytest.approx(0.5 * p.end_error_threshold)
    assert half.step_fraction == p.step_fraction
    assert resolution_params(STEP, 0.01).step_fraction == pytest.approx(0.5 * p.step_fraction)
    assert half.junction_tol == pytest.approx(2 * p.junction_tol)
    off = SegmentParams(reference_voxel_m=0.0)
    assert resolution_params(off, 0.01) is off


def test_two_centimetre_segmentation_is_unchanged(shapes):
    # the scaling is the identity at the reference: the same segment ids as with it off
    idx, pts, _ = shapes.synth_body("star", 0.02, 2)
    on = shapes.segment_body("star", 0.02, 2)
    off = segment_nodes(idx, pts, SegmentParams(reference_voxel_m=0.0))
    assert np.array_equal(on.segment_id, off.segment_id)
    d = SegmentParams()
    assert on.info["resolution_scaled"] == {k: getattr(d, k) for k in on.info["resolution_scaled"]}


def test_before_the_coarse_end_trim_the_fixed_case_failed(shapes):
    # reach_up of subject 3 at 2.5 cm with end_trim_factor 3 (as at 2 cm): both arms keep the shoulder's top
    # (0.90(200)); at the coarse factor 2 the trim drops those steps and the arms are pure (1.00(159))
    idx, pts, lab = shapes.synth_body("reach_up", 0.025, 3)
    off = _table(segment_nodes(idx, pts, SegmentParams(reference_coarse_trim_factor=3.0)), lab)
    assert min(t[1] for t in off if t[0] in (3, 4)) < 0.95, off
    seg = shapes.segment_body("reach_up", 0.025, 3, SegmentParams(reference_coarse_trim_factor=COARSE_TRIM))
    on = _table(seg, lab)
    assert min(t[1] for t in on if t[0] in (3, 4)) >= 0.95, on
    # the body gate (reference_body_rule="coarse") lets the trim on: this body is coarse in voxels too
    assert seg.info["resolution_scaled"]["end_trim_factor"] == COARSE_TRIM
    assert seg.info["resolution_body_relative_spacing"] > 1.0
