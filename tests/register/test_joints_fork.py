"""Joint rules for leg chains that reach the hip (segment's ``fork_chains``) as well as for chains that stop at
the crotch: the joint scale counts each leg by its length to the trunk's pelvis level
(``RegisterParams.joint_scale_level_gain``) and the knee is read off the leg from the hip on
(``RegisterParams.bend_from_proximal_joint``)."""

import dataclasses

import numpy as np
import pytest

import register
from segment import SegmentParams, segment_nodes

# both off by default (with segment's fork_chains); the values meant to go with fork_chains on
NEW = register.RegisterParams(joint_scale_level_gain=1.043, bend_from_proximal_joint=True)
OLD = register.RegisterParams()
LEG_JOINTS = ("left_knee", "right_knee", "left_ankle", "right_ankle")


def _voxel_body(pose):
    import synth

    body = synth.pose_body(synth.default_subject(), pose)
    origin, occ, _lab = synth.voxelize_body(body, 0.02)
    idx = np.argwhere(occ).astype(np.int64)
    return body, idx, origin + 0.02 * idx


def _errors_mm(reg, body):
    return {k: 1000.0 * float(np.linalg.norm(reg.joints_world[k] - body.joints_world[k])) for k in reg.joints_world}


@pytest.mark.parametrize("pose", ["t_pose", "a_pose"])
def test_leg_joints_do_not_move_where_the_leg_chain_reaches_the_hip(pose):
    # default subject, exact 2 cm voxels: fork_chains continues the leg chains 4-6 cm past the crotch. By chain
    # length the joint scale grows 2.5 % (T pose 1.734 -> 1.778 m) and the knees and ankles go 10-24 mm further
    # off (a_pose knees 10 -> 34 mm); by length to the trunk's pelvis level it stays within 0.3 %, and the knees
    # and ankles within 5-8 mm of the chains that stop at the crotch
    body, idx, pts = _voxel_body(pose)
    off = segment_nodes(idx, pts, SegmentParams(fork_chains=False, junction_solids=False))
    on = segment_nodes(idx, pts, SegmentParams(fork_chains=True, junction_solids=False))
    assert on.info.get("fork_chains"), "segment continued no leg chain: nothing to test"
    # register the continued chains themselves: without its core (the chains as grown, which register reads
    # by default since segment's departure T) a segmentation is registered as it is
    on = dataclasses.replace(on, core=None)
    results = {}
    for name, params in (("new", NEW), ("old", OLD)):
        r_off, r_on = register.register(off, None, params), register.register(on, None, params)
        assert r_off.ok and r_on.ok
        s_off, s_on = r_off.info["joint_scale_m"], r_on.info["joint_scale_m"]
        e_off, e_on = _errors_mm(r_off, body), _errors_mm(r_on, body)
        worst = max(e_on[j] - e_off[j] for j in LEG_JOINTS)
        results[name] = (abs(np.log(s_on / s_off)), worst, e_on)
    scale_change, worst, e_on = results["new"]
    assert scale_change < 0.01, results
    assert worst < 10.0, results
    assert max(e_on[j] for j in LEG_JOINTS) < 30.0, results
    # the chain-length scale and the chain-start knee do not hold (the check can fail)
    assert results["old"][0] > 0.02 or results["old"][1] >= 10.0, results


def test_level_length_cuts_a_chain_past_the_level_and_prolongs_one_below_it():
    from register._joints import level_length

    up = np.array([0.0, 0.0, 1.0])
    leg = np.stack([np.zeros(11), np.zeros(11), np.linspace(0.9, 0.0, 11)], axis=1)  # proximal -> distal
    assert level_length(leg, np.array([0.0, 0.0, 0.8]), up, 0.3) == pytest.approx(0.8)
    assert level_length(leg, np.array([0.0, 0.0, 1.0]), up, 0.3) == pytest.approx(1.0)
    # a thigh held level does not rise to the trunk's end: no level length
    flat = np.stack([np.linspace(0.0, 0.9, 11), np.zeros(11), np.full(11, 0.5)], axis=1)
    assert level_length(flat, np.array([0.0, 0.0, 0.8]), up, 0.3) is None


def test_free_end_cut_gates_on_the_arc_weighted_thickness():
    # kneel s3 (standard suite): with fork_chains the trunk's top piece (0.30 m, neck and head) kept
    # samples bunched at the thin neck, its plain sample mean 0.029 m fell under the gate (0.6 x the trunk's
    # 0.050 m) and the free-end cut that offers the head was not made (label accuracy 0.913 -> 0.794); the
    # arc-weighted mean (0.041 m) passes, as it does without fork_chains (0.038 m)
    from register._split import _arc_mean_thickness_m
    from segment import Segment

    z = np.concatenate([np.linspace(0.0, 0.05, 11), [0.2, 0.3]])  # 11 samples in 5 cm, 2 in the next 25 cm
    th = np.where(z <= 0.05, 0.01, 0.05)
    curve = np.stack([np.zeros_like(z), np.zeros_like(z), z], axis=1)
    s = Segment(segment_id=0, seg_type=2, nodes=np.arange(3), site_t=np.zeros(3), curve_world=curve,
                curve_t=z / 0.3, length_m=0.3, thickness_m=th, mean_thickness_m=float(th.mean()),
                ends_world=curve[[0, -1]], ends_eig=np.zeros((2, 2)))
    # trapezoids: 0.05 m at 0.01, 0.15 m rising 0.01 -> 0.05, 0.1 m at 0.05
    want = (0.05 * 0.01 + 0.15 * 0.03 + 0.1 * 0.05) / 0.3
    assert _arc_mean_thickness_m(s) == pytest.approx(want, rel=1e-9)
    assert s.mean_thickness_m < 0.6 * 0.05 < _arc_mean_thickness_m(s)


@pytest.mark.parametrize("length_m, cut_expected", [(0.27, False), (0.40, True)])
def test_free_end_cut_leaves_no_stub(make_seg, length_m, cut_expected):
    # noisy hands_on_hips s3 (standard suite) with fork_chains: a thick Type 2 arm piece of 0.24 m passed
    # the length gate (1.5 x the 0.15 m cut) and the cut left a 0.087 m stub (gate 0.08 x extent = 0.093 m)
    # that the trunk swallowed, so the rest was left out and the arm went missing. Here a thick Type 2 rod
    # with one free end beside a long thin one: at 0.27 m the cut would leave less than 0.08 x the extent
    # and is not made (it is without the gate); at 0.40 m it is made either way
    from register._split import _extent_m, cut_free_ends

    rod = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, length_m]])
    side = np.array([[0.06, 0.0, -0.04], [1.26, 0.0, -0.04]])
    seg, _, _ = make_seg([(rod, 0.05), (side, 0.02)], voxel_m=0.02, seg_types={0: 2})
    s = seg.segments[0]
    p = register.RegisterParams()
    cut_m = p.free_end_cut_ratio * _extent_m(seg)
    rest_gate = p.free_end_cut_min_rest_ratio * _extent_m(seg)
    # preconditions: the length gate passes; the rest is under / over its gate
    assert s.length_m >= p.free_end_cut_min_length_ratio * cut_m
    assert (s.length_m - cut_m >= rest_gate) == cut_expected
    _, _, notes = cut_free_ends(seg, p)
    _, _, notes_off = cut_free_ends(seg, register.RegisterParams(free_end_cut_min_rest_ratio=0.0))
    assert bool(notes) == cut_expected, notes
    assert len(notes_off) == 1, notes_off
