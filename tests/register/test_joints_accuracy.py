"""Joint accuracy on segment's real output (synth voxels, and carves of renders -> segment -> register).

The issue asks for joints within 2 voxels of the truth on the open poses. At
2 cm voxels that is 40 mm; each joint's median over a subject's open poses,
and the median over all its joints, must be under it. Only poses where segment
gives one pure chain per part (six chains, >= 0.75 of each chain's voxels in
one truth part) count: register can only name the chains segment finds, and a
wrong chain is segment's issue (test_register_pipeline.py skips the same way).
The truth is synth's own joints (``pose_body(...).joints_world``).
"""

import dataclasses

import numpy as np
import pytest

import register
import segment
import synth
from capture import JOINTS, PARTS, EigenbodyError
from register._joints import estimate_joints

VOXEL_M = 0.02
LIMIT_M = 2 * VOXEL_M
OPEN_POSES = sorted(p for p, c in synth.POSE_CLASS.items() if c == "open")
MIN_CLEAN = 3  # clean poses needed for a per-joint median


def _clean_chains(reg, seg, truth_labels) -> tuple[bool, str]:
    """(six pure chains, one per part?, what segment returned)."""
    used = reg.info.get("split_segmentation", seg)
    origin = reg.info["split_from"]
    owners, summary, pure = [], [], True
    for s in used.segments:
        counts = np.bincount(truth_labels[s.nodes], minlength=len(PARTS) + 1)
        owners.append(int(np.argmax(counts)))
        frac = counts.max() / len(s.nodes)
        summary.append(f"s{s.segment_id}:part{owners[-1]}({frac:.2f})")
        pure &= frac >= 0.75
    pieces = {}
    for i, o in enumerate(owners):
        pieces.setdefault(o, set()).add(origin[i])
    good = pure and sorted(pieces) == list(range(1, len(PARTS) + 1)) and all(
        len(v) == 1 for v in pieces.values())
    return good, " ".join(summary)


def _errors(subject_seed):
    subject = synth.default_subject() if subject_seed is None else synth.random_subject(subject_seed)
    errs: dict[str, list[float]] = {j: [] for j in JOINTS}
    skipped = []
    for pose in OPEN_POSES:
        body = synth.pose_body(subject, pose)
        origin, occ, lab = synth.voxelize_body(body, VOXEL_M)
        idx = np.argwhere(occ).astype(np.int64)
        seg = segment.segment_nodes(idx, origin + VOXEL_M * idx)
        reg = register.register(seg)
        good, summary = _clean_chains(reg, seg, lab[occ].astype(np.int64)) if reg.ok else (False, "")
        if not good:
            skipped.append(f"{pose}: {summary or reg.message}")
            continue
        for j in JOINTS:
            assert j in reg.joints_world, f"{pose}: joint {j} missing with six clean chains"
            errs[j].append(float(np.linalg.norm(reg.joints_world[j] - body.joints_world[j])))
    return errs, skipped


@pytest.mark.slow
@pytest.mark.parametrize("subject_seed", [None, 1], ids=["default", "random1"])
def test_joints_within_two_voxels_on_open_poses(subject_seed):
    errs, skipped = _errors(subject_seed)
    n = len(errs[JOINTS[0]])
    if n < MIN_CLEAN:
        pytest.skip(f"segment gave six clean chains on {n} open poses only (need {MIN_CLEAN}); "
                    f"others: {'; '.join(skipped)}")
    med = {j: float(np.median(v)) for j, v in errs.items()}
    overall = float(np.median(np.concatenate([v for v in errs.values()])))
    table = ", ".join(f"{j} {1000 * m:.0f}" for j, m in med.items())
    assert overall < LIMIT_M, f"median over all joints {1000 * overall:.0f} mm ({table})"
    bad = {j: m for j, m in med.items() if m >= LIMIT_M}
    assert not bad, f"joints with median >= {1000 * LIMIT_M:.0f} mm over {n} poses: {table}"


# Carves of renders (8 cameras, 2 cm): the visual hull fills the crotch and the armpits, so
# the trunk chain's ends sit 4-18 cm below the hips / the limb chains start on phantom wedges
# (docs/register.md, "Skeleton and joints"). Four open poses of the default subject and of
# random_subject(2) at heading 140 deg (no camera straight in front), segment + register
# through eigenbody.pipeline.run_frame; walk and run are left out (their carves misregister
# on subject 1: segment keeps an upper arm in the trunk). Measured per-joint medians (strict):
# 9-27 mm, all joints 20 mm, 93 % within 40 mm; with the wrist rule before (0.08 scale in
# from the hand's end, not 0.07) the right wrist's median is 44 mm and this test fails.
CARVE_CASES = [(None, p) for p in ("t_pose", "a_pose", "star", "reach_up")] + [
    (2, p) for p in ("t_pose", "a_pose", "star", "reach_up")]
CARVE_HEADING_DEG = 140.0


def _carve_errors():
    pytest.importorskip("pyrender", reason="carve case needs synth's renders (pyrender on OSMesa)")
    from eigenbody.pipeline import default_config, run_frame

    cfg = default_config()
    rig = synth.ring_rig(8)
    errs: dict[str, list[float]] = {j: [] for j in JOINTS}
    skipped = []
    for seed, pose in CARVE_CASES:
        subject = synth.default_subject() if seed is None else synth.random_subject(seed)
        cap = synth.synthesize(pose=pose, subject=subject, rig=rig, frames=1,
                               heading_deg=CARVE_HEADING_DEG)
        frame = cap.frame(0)
        res = run_frame(cap.rig, frame, cfg)
        body = synth.pose_body(subject, pose, heading_deg=CARVE_HEADING_DEG)
        reg = res.registration
        if not res.ok:
            skipped.append(f"{seed}/{pose}: {res.message}")
            continue
        truth = body.label_points(np.asarray(res.segmentation.points_world))
        owners = {k: np.bincount(truth[reg.labels == k], minlength=len(PARTS) + 1).argmax()
                  for k in range(1, len(PARTS) + 1) if np.any(reg.labels == k)}
        if owners != {k: k for k in range(1, len(PARTS) + 1)}:
            skipped.append(f"{seed}/{pose}: parts' majority truth {owners}")
            continue
        for j in JOINTS:
            assert j in reg.joints_world, f"{seed}/{pose}: joint {j} missing with six right parts"
            errs[j].append(float(np.linalg.norm(reg.joints_world[j] - body.joints_world[j])))
    return errs, skipped


@pytest.mark.slow
def test_joints_within_two_voxels_on_carves_of_open_poses():
    errs, skipped = _carve_errors()
    n = len(errs[JOINTS[0]])
    # the eight cases register right at the shipped rules; fewer means segment or register
    # regressed on carves (not a joint-rule question, but then the medians mean little)
    assert n >= len(CARVE_CASES) - 1, f"{n} cases registered right; others: {'; '.join(skipped)}"
    med = {j: float(np.median(v)) for j, v in errs.items()}
    table = ", ".join(f"{j} {1000 * m:.0f}" for j, m in med.items())
    overall = float(np.median(np.concatenate([v for v in errs.values()])))
    assert overall < LIMIT_M, f"median over all joints {1000 * overall:.0f} mm ({table})"
    bad = {j: m for j, m in med.items() if m >= LIMIT_M}
    assert not bad, f"joints with median >= {1000 * LIMIT_M:.0f} mm over {n} carves: {table}"


def _straight_body():
    """Skeleton curves of a standing body: trunk 0.9 -> 1.5 m, legs from 0.80 m down."""
    z = np.linspace(0.0, 1.0, 20)[:, None]
    trunk = np.array([0.0, 0.0, 0.9]) + z * np.array([0.0, 0.0, 0.6])
    legs = {s: np.array([x, 0.0, 0.80]) + z * np.array([0.0, 0.0, -0.75])
            for s, x in (("left_leg", 0.09), ("right_leg", -0.09))}
    return {"trunk": trunk, **legs}


def test_level_rule_reads_the_hip_off_the_thigh_axis_and_the_trunk_end():
    model = register.default_body_model()
    hip = next(j for j in model.joints if j.name == "left_hip")
    only_level = dataclasses.replace(
        model, joints=tuple(dataclasses.replace(j, level_weight=1.0) if j.name.endswith("_hip") else j
                            for j in model.joints))
    stature = 1.75
    skel = _straight_body()
    got = estimate_joints(only_level, skel, stature, register.RegisterParams())
    want_z = 0.9 + hip.level_ratio * stature
    # on the leg's axis line (x = +-0.09), at the level above the trunk chain's pelvis end,
    # although the leg chain stops 10 cm lower
    assert np.allclose(got["left_hip"], [0.09, 0.0, want_z], atol=1e-6)
    assert np.allclose(got["right_hip"], [-0.09, 0.0, want_z], atol=1e-6)
    assert np.allclose(got["pelvis"], [0.0, 0.0, want_z], atol=1e-6)
    # moving where the leg chain stops does not move the hip
    skel2 = {**skel, "left_leg": skel["left_leg"][3:]}
    got2 = estimate_joints(only_level, skel2, stature, register.RegisterParams())
    assert np.allclose(got2["left_hip"], got["left_hip"], atol=1e-6)


def test_level_rule_falls_back_when_the_thigh_is_level():
    model = register.default_body_model()
    skel = _straight_body()
    # the thigh straight forwards (sitting): the level pins no point on its axis
    z = np.linspace(0.0, 1.0, 20)[:, None]
    skel["left_leg"] = np.array([0.09, 0.0, 0.95]) + z * np.array([0.0, 0.75, 0.0])
    got = estimate_joints(model, skel, 1.75, register.RegisterParams())
    no_level = dataclasses.replace(
        model, joints=tuple(dataclasses.replace(j, level_ratio=None) for j in model.joints))
    want = estimate_joints(no_level, skel, 1.75, register.RegisterParams())
    assert np.allclose(got["left_hip"], want["left_hip"])
    assert np.isfinite(got["left_hip"]).all()


def test_lateral_rule_puts_the_shoulder_of_a_level_arm_off_the_trunk_line():
    model = register.default_body_model()
    sh = next(j for j in model.joints if j.name == "left_shoulder")
    stature = 1.75
    skel = _straight_body()
    z = np.linspace(0.0, 1.0, 20)[:, None]
    # an arm held out level, its chain starting 25 cm from the trunk's line
    skel["left_arm"] = np.array([0.25, 0.0, 1.45]) + z * np.array([0.55, 0.0, 0.0])
    # the lateral rule is the shoulder's rule without the trunk rule (trunk_joints, on by default)
    got = estimate_joints(model, skel, stature, register.RegisterParams(trunk_joints=False))
    assert np.allclose(got["left_shoulder"], [sh.lateral_ratio * stature, 0.0, 1.45], atol=1e-6)


def test_level_on_axis_keeps_the_hip_on_the_thigh_axis():
    model = register.default_body_model()
    on_axis = dataclasses.replace(
        model, joints=tuple(dataclasses.replace(j, level_on_axis=True) if j.name.endswith("_hip") else j
                            for j in model.joints))
    skel = _straight_body()
    params = register.RegisterParams()
    blend = estimate_joints(model, skel, 1.75, params)
    got = estimate_joints(on_axis, skel, 1.75, params)
    # the 3-D blend is pulled off the thigh's line (x = +-0.09) towards the trunk's pelvis end;
    # on the axis it keeps the line and the blend's height
    assert abs(blend["left_hip"][0] - 0.09) > 0.005
    assert np.allclose(got["left_hip"][:2], [0.09, 0.0], atol=1e-6)
    assert np.allclose(got["right_hip"][:2], [-0.09, 0.0], atol=1e-6)
    assert np.isclose(got["left_hip"][2], blend["left_hip"][2], atol=1e-6)


def test_level_rule_is_checked_when_the_model_loads():
    d = {"name": "m", "parts": [
        {"name": "a", "label_id": 1, "proximal_junction": "p", "distal_junction": "q",
         "length": {"median_ratio": 0.3, "sigma": 0.3}, "thickness": {"median_ratio": 0.05, "sigma": 0.3}},
        {"name": "b", "label_id": 2, "proximal_junction": "p", "distal_junction": None,
         "length": {"median_ratio": 0.3, "sigma": 0.3}, "thickness": {"median_ratio": 0.05, "sigma": 0.3}}],
        "joints": [{"name": "j", "part": "b", "kind": "fraction", "level_ratio": 0.03}]}
    with pytest.raises(EigenbodyError, match="level_ratio"):
        register.body_model_from_dict(d)
    d["joints"][0].update(kind="proximal", level_weight=1.5)
    with pytest.raises(EigenbodyError, match="level_weight"):
        register.body_model_from_dict(d)
    d["joints"][0].update(level_weight=0.5)
    assert register.body_model_from_dict(d).joints[0].level_weight == 0.5
    d["joints"][0].update(level_on_axis="yes")
    with pytest.raises(EigenbodyError, match="level_on_axis"):
        register.body_model_from_dict(d)
    d["joints"][0].update(level_on_axis=True)
    assert register.body_model_from_dict(d).joints[0].level_on_axis
    d["joints"][0].pop("level_ratio")
    with pytest.raises(EigenbodyError, match="level_on_axis"):
        register.body_model_from_dict(d)
