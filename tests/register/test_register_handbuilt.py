"""Registration on hand-built segmentations with known geometry (conftest.build_segmentation)."""

import numpy as np
import pytest

import register
from capture import PART_IDS, PARTS, EigenbodyError
from segment import EndGraph, Segmentation

TRUTH_PARTS = PARTS  # human_chains() lists the chains in capture.PARTS order


def _rz(deg):
    h = np.radians(deg)
    return np.array([[np.cos(h), -np.sin(h), 0], [np.sin(h), np.cos(h), 0], [0, 0, 1]])


def _rotated(chains, deg, shift=(0.0, 0.0, 0.0)):
    R = _rz(deg)
    return [(poly @ R.T + np.asarray(shift), r) for poly, r in chains]


def _part_of_pieces(reg, pieces):
    """part name -> set of truth chain indices of its segments."""
    orig = reg.info["split_from"]
    return {name: {pieces[orig[s]][0] for s in t["segments"]} for name, t in reg.best.terms["parts"].items()}


@pytest.mark.parametrize("pose", ["T", "A"])
@pytest.mark.parametrize("heading", [0.0, 90.0, 215.0])
def test_open_pose_registers_with_sides(make_seg, human, pose, heading):
    seg, truth, pieces = make_seg(_rotated(human(pose), heading, (0.4, -0.3, 0.0)), link_m=0.25)
    reg = register.register(seg)
    assert reg.ok, reg.message
    got = _part_of_pieces(reg, pieces)
    assert got == {name: {i} for i, name in enumerate(TRUTH_PARTS)}, reg.message
    assert reg.left_right_confident, reg.message
    assert reg.missing_parts == ()
    # labels: the assigned voxels carry their chain's part id
    lab = reg.labels
    assert lab.dtype == np.uint8 and lab.shape == (seg.n_nodes,)
    ids = np.array([PART_IDS[p] for p in TRUTH_PARTS])
    assert np.mean(lab == ids[truth]) > 0.9
    assert 1.6 < reg.stature_m < 2.0
    # the skeleton runs proximal -> distal: arm curves start near the shoulders
    for side, sgn in (("left", -1), ("right", 1)):
        c = reg.skeleton_world[f"{side}_arm"]
        body_x = (c - np.array([0.4, -0.3, 0.0])) @ _rz(heading)[:, 0]
        assert abs(body_x[0]) < abs(body_x[-1])
        assert np.sign(body_x[-1]) == sgn


def test_split_limb_is_merged_and_said(make_seg, human):
    seg, _truth, pieces = make_seg(human("T"), link_m=0.25, split={2: 0.45})
    assert len(seg.segments) == 7
    reg = register.register(seg)
    assert reg.ok
    got = _part_of_pieces(reg, pieces)
    assert got["left_arm"] == {2} and len(reg.best.terms["parts"]["left_arm"]["segments"]) == 2
    assert got["right_arm"] == {3}
    assert "merged" in reg.message and "left_arm" in reg.message
    assert reg.missing_parts == ()


def test_missing_part_is_a_low_probability_registration(make_seg, human):
    full, _, _ = make_seg(human("T"), link_m=0.25)
    seg, _truth, pieces = make_seg(human("T"), link_m=0.25, drop=(3,))
    assert len(seg.segments) == 5
    reg = register.register(seg)
    ref = register.register(full)
    assert reg.ok
    assert len(reg.missing_parts) == 1 and reg.missing_parts[0] in ("left_arm", "right_arm")
    assert "missing" in reg.message and reg.missing_parts[0] in reg.message
    # Eq. 1 before normalisation is far lower than with every part present
    assert reg.best.terms["log10_p"] < ref.best.terms["log10_p"] - 3
    got = _part_of_pieces(reg, pieces)
    assert got["trunk"] == {0} and got["head"] == {1}
    # the one arm found is the left one (-x at heading 0)
    assert got.get("left_arm") == {2}


def test_loop_back_arms_break_at_the_hip(make_seg, human):
    seg, _truth, pieces = make_seg(human("hips"), link_m=0.25)
    arms = [k for k, p in enumerate(pieces) if p[0] in (2, 3)]
    assert all(seg.segments[k].seg_type == 2 for k in arms)  # both ends connected
    reg = register.register(seg)
    got = _part_of_pieces(reg, pieces)
    assert got == {name: {i} for i, name in enumerate(TRUTH_PARTS)}, reg.message
    assert set(reg.info["loop_backs"]) >= {"left_arm", "right_arm"}
    # the arms attach at the shoulder end, not at the hand on the hip
    for side in ("left", "right"):
        c = reg.skeleton_world[f"{side}_arm"]
        assert c[0][2] > c[-1][2] + 0.2


def test_candidates_are_normalised_and_reported(make_seg, human):
    seg, _, _ = make_seg(human("T"), link_m=0.25)
    reg = register.register(seg)
    p = np.array([c.probability for c in reg.candidates])
    assert np.isclose(p.sum(), 1.0) and np.all(np.diff(p) <= 1e-12)
    assert reg.best is reg.candidates[0]
    text = register.format_report(reg)
    assert text.count("\n  #") == len(reg.candidates)
    for name in PARTS:
        assert name in text
    assert "P[b=s]" in text and "attach" in text


def test_nothing_to_register(make_seg, human):
    seg, _, _ = make_seg(human("T"))
    empty = Segmentation(ok=True, message="", node_index=seg.node_index, points_world=seg.points_world,
                         embedding=seg.embedding, eigenvalues=seg.eigenvalues,
                         segment_id=np.full(seg.n_nodes, -1), site_t=seg.site_t, segments=(),
                         end_graph=EndGraph((), ()))
    r = register.register(empty)
    assert not r.ok and "no segments" in r.message
    assert r.labels.shape == (seg.n_nodes,) and not r.labels.any()
    failed = Segmentation(ok=False, message="no 1-D structure", node_index=seg.node_index,
                          points_world=seg.points_world, embedding=seg.embedding,
                          eigenvalues=seg.eigenvalues, segment_id=seg.segment_id, site_t=seg.site_t,
                          segments=(), end_graph=EndGraph((), ()))
    r = register.register(failed)
    assert not r.ok and "no 1-D structure" in r.message
    text = register.format_report(r)
    assert "FAILED" in text


def test_bad_arguments(make_seg, human):
    seg, _, _ = make_seg(human("T"))
    with pytest.raises(EigenbodyError, match="segment.Segmentation"):
        register.register("not a segmentation")
    with pytest.raises(EigenbodyError, match="BodyModel"):
        register.register(seg, model="human")
    with pytest.raises(EigenbodyError, match="RegisterParams"):
        register.register(seg, params={"contact_floor": 0.1})


def test_label_volume(make_seg, human):
    seg, _, _ = make_seg(human("T"))
    reg = register.register(seg)
    shape = tuple(seg.node_index.max(axis=0) + 2)

    class Grid:
        occupancy = np.zeros(shape, bool)

    vol = register.label_volume(Grid, seg, reg)
    assert vol.dtype == np.uint8 and vol.shape == shape
    assert np.array_equal(vol[tuple(seg.node_index.T)], reg.labels)
    assert np.count_nonzero(vol) == np.count_nonzero(reg.labels)
    Grid.occupancy = np.zeros((3, 3, 3), bool)
    with pytest.raises(EigenbodyError, match="outside grid"):
        register.label_volume(Grid, seg, reg)


def test_junction_voxels_are_filled_through_the_graph(make_seg, human):
    seg, truth, _ = make_seg(human("T"), link_m=0.25)
    unassigned = seg.segment_id < 0
    assert unassigned.sum() > 20
    reg = register.register(seg)
    assert np.all(reg.labels[unassigned] > 0)
    ids = np.array([PART_IDS[p] for p in TRUTH_PARTS])
    # filled junction voxels mostly get the chain they are nearest to
    assert np.mean(reg.labels[unassigned] == ids[truth[unassigned]]) > 0.6


def test_overshooting_curve_is_repaired(make_seg, human):
    """A skeleton curve that leaves its voxels (a spline overshoot) is trimmed, and said."""
    from dataclasses import replace

    seg, _truth, pieces = make_seg(human("T"), link_m=0.25)
    s = seg.segments[0]
    bad = s.curve_world.copy()
    bad[-1] = bad[-1] + [0.0, 0.0, 200.0]
    nan = seg.segments[1].curve_world.copy()
    nan[3] = np.nan
    segs = list(seg.segments)
    segs[0] = replace(s, curve_world=bad, length_m=200.5, ends_world=np.stack([bad[0], bad[-1]]))
    segs[1] = replace(seg.segments[1], curve_world=nan, length_m=float("nan"))
    reg = register.register(replace(seg, segments=tuple(segs)))
    assert "left its voxels" in reg.message
    got = _part_of_pieces(reg, pieces)
    assert got == {name: {i} for i, name in enumerate(TRUTH_PARTS)}, reg.message
    assert all(np.all(np.isfinite(v)) and np.all(np.abs(v) < 5) for v in reg.joints_world.values())
