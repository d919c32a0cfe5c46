"""Registration of synth mannequins (segmentations built from synth's per-voxel truth).

These test the register stage on the real body shapes of every pose in
synth's library, independently of the segment stage: the segmentation is an
oracle built from truth labels (conftest.truth_segmentation). The runs on
segment's own output are in test_register_pipeline.py.
"""

import numpy as np
import pytest

import register
import synth
from capture import JOINTS, PART_IDS, PARTS

VOXEL_M = 0.03
OPEN_POSES = sorted(p for p, c in synth.POSE_CLASS.items() if c == "open")
HEADINGS = (0.0, 130.0, 255.0)


def _check_parts(reg, pieces):
    orig = reg.info["split_from"]
    got = {name: {PARTS[pieces[orig[s]] - 1] for s in t["segments"]}
           for name, t in reg.best.terms["parts"].items()}
    return got == {name: {name} for name in PARTS}, got


@pytest.fixture(scope="module")
def open_runs():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from conftest import truth_segmentation

    out = []
    subj = synth.default_subject()
    for k, pose in enumerate(OPEN_POSES):
        for heading in HEADINGS:
            body = synth.pose_body(subj, pose, (0.5 * k - 1.0, 0.3, 0.0), heading)
            seg, _o, _occ, tl, pieces = truth_segmentation(body, VOXEL_M)
            out.append((pose, heading, body, seg, tl, pieces, register.register(seg)))
    return out


def test_library_has_open_poses():
    assert len(OPEN_POSES) >= 6


def test_every_open_pose_registers_with_left_right(open_runs):
    bad = []
    for pose, heading, _body, _seg, tl, pieces, reg in open_runs:
        ok, got = _check_parts(reg, pieces)
        acc = float(np.mean(reg.labels == tl))
        if not (reg.ok and ok and reg.left_right_confident and acc > 0.97):
            bad.append((pose, heading, acc, got, reg.message))
    assert not bad, bad


def test_joints_within_two_voxels_on_open_poses(open_runs):
    errs = {j: [] for j in JOINTS}
    for *_, body, _seg, _tl, _pieces, reg in [(r[0], r[1], r[2], r[3], r[4], r[5], r[6]) for r in open_runs]:
        assert set(reg.joints_world) == set(JOINTS)
        for j in JOINTS:
            errs[j].append(np.linalg.norm(reg.joints_world[j] - body.joints_world[j]))
    allv = np.concatenate([np.array(v) for v in errs.values()])
    worst = {j: round(1000 * max(v)) for j, v in errs.items()}
    print(f"joint error over {len(open_runs)} open-pose runs: median {1000 * np.median(allv):.0f} mm, "
          f"worst {1000 * allv.max():.0f} mm; per joint worst (mm) {worst}")
    assert np.median(allv) < 2 * VOXEL_M
    # per joint, the median over the runs lies within two voxels
    med = {j: float(np.median(v)) for j, v in errs.items()}
    assert all(v < 2 * VOXEL_M for v in med.values()), med


def test_random_subjects_register(oracle_seg):
    for seed in (1, 2, 3):
        subj = synth.random_subject(seed)
        body = synth.pose_body(subj, "a_pose", (0, 0, 0), 60.0 * seed)
        seg, _o, _occ, tl, pieces = oracle_seg(body, VOXEL_M)
        reg = register.register(seg)
        ok, got = _check_parts(reg, pieces)
        assert ok and reg.left_right_confident, (seed, subj, got, reg.message)
        assert abs(reg.stature_m / subj.stature_m - 1) < 0.2


def test_hands_on_hips_loop_back(oracle_seg):
    body = synth.pose_body(synth.default_subject(), "hands_on_hips", (0, 0, 0), 20.0)
    seg, _o, _occ, tl, pieces = oracle_seg(body, VOXEL_M, link_m=0.25)
    arms = [k for k, p in enumerate(pieces) if PARTS[p - 1].endswith("_arm")]
    loops = [k for k in arms if seg.segments[k].seg_type == 2]
    reg = register.register(seg)
    ok, got = _check_parts(reg, pieces)
    assert ok, (got, reg.message)
    assert float(np.mean(reg.labels == tl)) > 0.95
    if not loops:
        pytest.skip("the oracle segmentation did not join the hands to the hips (no Type 2 arm); "
                    "the loop-back is tested on hand-built chains in test_register_handbuilt.py")
    assert set(reg.info["loop_backs"]) & {"left_arm", "right_arm"}


def test_split_arm_is_merged(oracle_seg):
    body = synth.pose_body(synth.default_subject(), "t_pose", (0, 0, 0), 0.0)
    seg, _o, _occ, tl, pieces = oracle_seg(body, VOXEL_M, split={PART_IDS["left_arm"]: 0.5})
    assert len(seg.segments) == 7
    reg = register.register(seg)
    ok, got = _check_parts(reg, pieces)
    assert ok, (got, reg.message)
    assert len(reg.best.terms["parts"]["left_arm"]["segments"]) == 2
    assert "merged" in reg.message
    assert float(np.mean(reg.labels == tl)) > 0.97


@pytest.mark.parametrize("pose", ["t_pose", "walk"])
def test_leg_grown_into_the_trunk_is_cut_out(oracle_seg, pose):
    body = synth.pose_body(synth.default_subject(), pose, (0, 0, 0), 70.0)
    seg, _o, _occ, tl, pieces = oracle_seg(body, VOXEL_M, merge_into_trunk=PART_IDS["right_leg"])
    assert len(seg.segments) == 5
    reg = register.register(seg)
    assert "cut at T-junctions" in reg.message, reg.message
    assert reg.missing_parts == (), reg.message
    used = reg.info["split_segmentation"]
    owner = {s.segment_id: PARTS[int(np.argmax(np.bincount(tl[s.nodes], minlength=7))) - 1]
             for s in used.segments}
    got = {name: {owner[s] for s in t["segments"]} for name, t in reg.best.terms["parts"].items()}
    assert got == {name: {name} for name in PARTS}, (got, reg.message)
    assert reg.left_right_confident, reg.message
    assert float(np.mean(reg.labels == tl)) > 0.85


def test_label_volume_and_picture(oracle_seg, tmp_path):
    import carve

    body = synth.pose_body(synth.default_subject(), "star", (0, 0, 0), 0.0)
    seg, origin, occ, tl, _pieces = oracle_seg(body, VOXEL_M)
    reg = register.register(seg)
    grid = carve.VoxelGrid(origin, VOXEL_M, occ)
    vol = register.label_volume(grid, seg, reg)
    assert vol.shape == occ.shape and vol.dtype == np.uint8
    assert not vol[~occ].any()
    _o2, _occ2, truth_vol = synth.voxelize_body(body, VOXEL_M)
    assert np.mean(vol[occ] == truth_vol[occ]) > 0.97
    png = tmp_path / "reg.png"
    register.plot_registration(png, seg, reg, truth_joints=body.joints_world, title="star")
    assert png.stat().st_size > 10_000
