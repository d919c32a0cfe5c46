"""Scoring functions on cases built by hand."""

import numpy as np
import pytest

from capture import JOINTS, PART_IDS, PARTS, EigenbodyError
from eigenbody import scoring


def _truth(n_per_part=50):
    return np.repeat(np.arange(1, len(PARTS) + 1, dtype=np.uint8), n_per_part)


def _joints(offset=(0.0, 0.0, 0.0)):
    rng = np.random.default_rng(0)
    base = {j: rng.normal(size=3) for j in JOINTS}
    # make left/right distinct and symmetric-ish: left at -x, right at +x
    for j in JOINTS:
        if j.startswith("left_"):
            base[j][0] = -abs(base[j][0]) - 0.2
        elif j.startswith("right_"):
            base[j] = base["left_" + j[6:]] * np.array([-1, 1, 1]) if "left_" + j[6:] in base else base[j]
    return {j: v + np.asarray(offset) for j, v in base.items()}


def _skeleton(joints):
    return {p: np.stack([joints[j] for j in chain]) for p, chain in scoring.TRUE_BONES.items()}


def test_perfect_labelling_scores_one():
    t = _truth()
    j = _joints()
    s = scoring.score(t.copy(), t, j, j, _skeleton(j))
    for sc in (s.strict, s.mirror_invariant):
        assert sc.label_accuracy == 1.0
        assert sc.registration_correct
        assert all(v == 1.0 for v in sc.part_iou.values())
        assert all(v == 1.0 for v in sc.part_accuracy.values())
        assert sc.joint_median_mm == 0.0 and sc.joint_p90_mm == 0.0
        assert sc.curve_distance_mean_mm == pytest.approx(0.0, abs=1e-9)
    assert not s.mirrored


def test_mirrored_labelling_is_zero_strict_one_mirror_invariant():
    t = _truth()
    j = _joints()
    pred = scoring.mirror_labels(t)
    s = scoring.score(pred, t, scoring.mirror_joints(j), j, scoring.mirror_skeleton(_skeleton(j)))
    # trunk and head are not mirrored: they stay right; the four limbs are all wrong
    limbs = [p for p in PARTS if p.startswith(("left_", "right_"))]
    assert all(s.strict.part_accuracy[p] == 0.0 for p in limbs)
    assert s.strict.part_accuracy["trunk"] == 1.0
    assert s.strict.label_accuracy == pytest.approx(2 / 6)
    assert not s.strict.registration_correct
    assert s.strict.joint_median_mm > 0
    assert s.mirrored
    assert s.mirror_invariant.label_accuracy == 1.0
    assert s.mirror_invariant.registration_correct
    assert s.mirror_invariant.joint_median_mm == 0.0


def test_limbs_only_mirrored_labelling_scores_zero_strict():
    # a labelling of limbs only (no trunk/head voxels): mirrored gives exactly 0 strict
    t = np.repeat(np.array([3, 4, 5, 6], np.uint8), 10)
    s = scoring.score(scoring.mirror_labels(t), t)
    assert s.strict.label_accuracy == 0.0
    assert s.mirror_invariant.label_accuracy == 1.0


def test_unassigned_voxels_count_as_wrong():
    t = _truth(10)
    pred = t.copy()
    pred[:6] = 0  # six trunk voxels unassigned
    assert scoring.label_accuracy(pred, t) == pytest.approx(1 - 6 / 60)
    assert scoring.part_accuracy(pred, t)["trunk"] == pytest.approx(0.4)
    assert scoring.part_iou(pred, t)["trunk"] == pytest.approx(0.4)
    # the majority of every predicted part is still right
    assert scoring.registration_correct(pred, t)


def test_iou_counts_false_positives():
    t = np.array([1, 1, 1, 1, 2, 2, 2, 2], np.uint8)
    p = np.array([1, 1, 1, 1, 1, 1, 2, 2], np.uint8)
    iou = scoring.part_iou(p, t)
    assert iou["trunk"] == pytest.approx(4 / 6)
    assert iou["head"] == pytest.approx(2 / 4)
    assert np.isnan(iou["left_arm"])


def test_registration_incorrect_when_parts_swapped_or_missing():
    t = _truth(10)
    swapped = t.copy()
    swapped[t == PART_IDS["left_arm"]] = PART_IDS["left_leg"]
    swapped[t == PART_IDS["left_leg"]] = PART_IDS["left_arm"]
    assert not scoring.registration_correct(swapped, t)
    missing = t.copy()
    missing[t == PART_IDS["head"]] = PART_IDS["trunk"]  # head merged into trunk
    assert not scoring.registration_correct(missing, t)
    assert not scoring.registration_correct(t, t, ok=False)


def test_joint_errors_in_mm_and_missing():
    j = _joints()
    pred = {k: v + np.array([0.01, 0.0, 0.0]) for k, v in j.items()}
    del pred["head_top"]
    errs, missing = scoring.joint_errors_mm(pred, j)
    assert missing == ("head_top",)
    assert set(errs) == set(JOINTS) - {"head_top"}
    assert all(e == pytest.approx(10.0) for e in errs.values())


def test_joint_percentiles():
    t = _truth(5)
    j = {name: np.zeros(3) for name in JOINTS}
    pred = {name: np.array([0.001 * (i + 1), 0, 0]) for i, name in enumerate(JOINTS)}
    s = scoring.score(t, t, pred, j)
    errs = np.arange(1, len(JOINTS) + 1, dtype=float)
    assert s.strict.joint_median_mm == pytest.approx(np.median(errs))
    assert s.strict.joint_p90_mm == pytest.approx(np.percentile(errs, 90))


def test_curve_distance_of_offset_curve():
    j = _joints()
    sk = _skeleton(j)
    shifted = {p: c + np.array([0.0, 0.0, 0.0]) for p, c in sk.items()}
    # a trunk curve 3 cm off a straight truth bone, perpendicular to it
    a, b = j["pelvis"], j["neck"]
    axis = (b - a) / np.linalg.norm(b - a)
    perp = np.cross(axis, [1.0, 0.0, 0.0])
    perp /= np.linalg.norm(perp)
    shifted["trunk"] = np.stack([a + 0.03 * perp, b + 0.03 * perp])
    d = scoring.curve_distance_mm(shifted, j)
    assert d["trunk"] == pytest.approx(30.0, rel=1e-6)
    assert d["head"] == pytest.approx(0.0, abs=1e-9)


def test_bad_inputs_raise_clear_errors():
    with pytest.raises(EigenbodyError, match="differ in length"):
        scoring.label_accuracy(np.ones(3, np.uint8), np.ones(4, np.uint8))
    with pytest.raises(EigenbodyError, match="outside"):
        scoring.label_accuracy(np.array([9]), np.array([1]))
    with pytest.raises(EigenbodyError, match="no ground truth"):
        scoring.score_frame(np.zeros((1, 3)), np.ones(1, np.uint8), None, None)
