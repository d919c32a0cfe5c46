"""Collinear thin pieces joined into one filled tube (``SegmentParams.thin_part_fill_*``, on by default).

random_subject(1)'s hanging arms (``arms_at_sides``, exact voxels at 2 cm) are thin at 0.5-0.55 of the body's
largest inscribed radius only in pieces below segment size (upper arm 95 nodes, forearm 93, hand 43): the
inner layer of the arm, pressed into the trunk, is covered by the trunk's balls at that radius, and the elbow
passes inside the hip's outline. The upper-arm and forearm pieces lie along one straight tube; joined, with
the free nodes near their common curve that are thin at the trunk's ball (0.7 of the inscribed radius), and
less the strip of the hip's skin below the elbow, each arm is one segment 0.97(227) holding 220 of its 396
voxels. The thin hand piece beside the thigh runs across the arm (|cos| 0.52) and is not grouped.

Also the opt-in neck split (``SegmentParams.thin_part_neck_conductance``, off): a thin piece made of two limbs
joined through a neck of a few voxels (run, random_subject(1): arm + thigh, joined at the hand) is cut at its
Fiedler sweep cut.
"""

import numpy as np
import pytest

from capture import EigenbodyError
from segment import SegmentParams, segment_nodes


def _arm_rows(shapes, seg, lab):
    table = shapes.purity_table(seg, lab)
    return {arm: [t for t in table if t[2] == arm] for arm in (3, 4)}


def test_collinear_pieces_give_each_hanging_arm_of_subject_1_one_segment(shapes):
    idx, pts, lab = shapes.synth_body("arms_at_sides", 0.02, 1)
    off = segment_nodes(idx, pts, SegmentParams(thin_part_fill_fraction=0.0))
    assert off.ok, off.message
    assert all(not rows for rows in _arm_rows(shapes, off, lab).values())  # no arm segment without the fill
    on = shapes.segment_body("arms_at_sides", 0.02, 1)  # the defaults
    assert on.ok, on.message
    assert any(rec.get("fill") for rec in on.info["thin_parts"])
    for arm, rows in _arm_rows(shapes, on, lab).items():
        assert len(rows) == 1, rows
        _, size, _, purity = rows[0]
        # measured 0.97(227): 220 arm voxels, 7 trunk (the trunk's edge at the shoulder and above the elbow)
        assert purity >= 0.95 and purity * size >= 0.5 * np.sum(lab == arm), rows
    # the legs and the head are the same chains
    legs = [sorted(t[1] for t in shapes.purity_table(s, lab) if t[2] in (2, 5, 6)) for s in (off, on)]
    assert legs[0] == legs[1]


def test_filled_tube_gives_back_the_hips_skin_past_the_elbow(shapes):
    # without the end trim the joined forearm piece keeps the strip of the hip's skin where the elbow passes
    # inside the hip's outline (measured 0.89(251), 27 trunk voxels)
    idx, pts, lab = shapes.synth_body("arms_at_sides", 0.02, 1)
    seg = segment_nodes(idx, pts, SegmentParams(thin_part_fill_end_depth=0.0))
    assert seg.ok, seg.message
    for rows in _arm_rows(shapes, seg, lab).values():
        assert len(rows) == 1 and rows[0][3] < 0.93, rows


@pytest.mark.parametrize(("pose", "subject"), [("arms_at_sides", None), ("t_pose", None), ("walk", 3)])
@pytest.mark.parametrize("other", [{"thin_part_fill_fraction": 0.0}, {"thin_part_neck_conductance": 0.001}],
                         ids=["fill_off", "neck_on"])
def test_fill_and_neck_split_leave_cases_without_the_problem_unchanged(shapes, pose, subject, other):
    # the default subject's hanging arms are thin in one piece each; the open poses have no arm piece to join
    # and no thin piece with a neck
    idx, pts, _ = shapes.synth_body(pose, 0.02, subject)
    default = shapes.segment_body(pose, 0.02, subject)
    seg = segment_nodes(idx, pts, SegmentParams(**other))
    assert np.array_equal(default.segment_id, seg.segment_id)


def test_neck_split_gives_run_s1_its_hanging_arm(shapes):
    # opt-in (thin_part_neck_conductance, off): run, random_subject(1), whose arm 4 (hand on the hip, upper
    # arm on the trunk) has no chain; its thin piece is arm + thigh joined through one edge at the hand
    idx, pts, lab = shapes.synth_body("run", 0.02, 1)
    off = shapes.segment_body("run", 0.02, 1)
    assert not [t for t in shapes.purity_table(off, lab) if t[2] == 4]
    on = segment_nodes(idx, pts, SegmentParams(thin_part_neck_conductance=0.001))
    assert on.ok, on.message
    rows = [t for t in shapes.purity_table(on, lab) if t[2] == 4]
    # measured 4:0.95(489): 466 of the arm's 559 voxels, 20 thigh, 3 trunk
    assert len(rows) == 1 and rows[0][3] >= 0.95 and rows[0][3] * rows[0][1] >= 0.8 * np.sum(lab == 4), rows
    necks = [r["neck_conductance"] for r in on.info["thin_parts"] if r.get("neck_sides")]
    assert necks and min(necks) < 0.001


@pytest.mark.parametrize("field", ["thin_part_fill_fraction", "thin_part_fill_gap", "thin_part_fill_tube",
                                   "thin_part_fill_max_added", "thin_part_neck_conductance",
                                   "thin_part_fill_end_depth", "thin_part_fill_cos"])
def test_fill_fields_are_checked(field):
    with pytest.raises(EigenbodyError, match=field):
        SegmentParams(**{field: -0.5})
    if field == "thin_part_fill_cos":
        with pytest.raises(EigenbodyError, match=field):
            SegmentParams(thin_part_fill_cos=1.5)


def test_a_fill_larger_than_its_pieces_is_not_made(shapes):
    # subject 1's arm fills add 0.44-0.49 of the pieces' nodes; with a cap below that no group is filled and
    # the arms stay in the trunk, as without the fill (on a carve of sit, s1, a fill of 0.98 made an impure
    # arm piece, 3:0.62(238))
    idx, pts, lab = shapes.synth_body("arms_at_sides", 0.02, 1)
    seg = segment_nodes(idx, pts, SegmentParams(thin_part_fill_max_added=0.3))
    assert seg.ok, seg.message
    fills = [g for rec in seg.info["thin_parts"] for g in rec.get("fill", [])]
    assert fills and not any(g["filled"] for g in fills)
    assert all(0.3 < g["added"] / sum(g["pieces"]) < 0.5 for g in fills), fills
    assert all(not rows for rows in _arm_rows(shapes, seg, lab).values())
