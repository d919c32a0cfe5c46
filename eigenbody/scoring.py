"""Scores of a reconstruction against ground truth.

Everything here works on plain arrays, so that it can be checked on cases
built by hand; :func:`score_frame` adds the glue to synth's truth.

Definitions (also in ``docs/evaluation.md``):

label accuracy
    Fraction of the *carved* voxels whose predicted part id equals the truth
    part id. The truth label of a voxel is the part whose solid holds its
    centre, or the nearest part (``synth.Body.label_points``), so phantom
    voxels that carving adds between limbs count too. A voxel the pipeline
    left unassigned (0) is wrong.
part accuracy
    Per truth part: the fraction of its voxels predicted as that part (recall).
part IoU
    Per part: |predicted ∩ truth| / |predicted ∪ truth| over carved voxels.
registration correct
    The registration succeeded and, for **every** one of the six parts, the
    voxels labelled with that part are non-empty and their majority truth
    label is that same part. (Six distinct predicted parts whose majorities are
    themselves: the segment-to-part assignment is the true one.)
joint error
    Euclidean distance in millimetres between each predicted joint and the
    truth joint; a joint the registration did not estimate is listed as
    missing and left out of the median and 90th percentile.
curve distance
    Per part: the mean distance (mm) from the predicted skeleton curve,
    resampled every 1 cm along its length, to the true bone polyline of that
    part (:data:`TRUE_BONES`).
strict / mirror-invariant
    *Strict* scores take the left/right call as given. *Mirror-invariant*
    scores are the better (by label accuracy) of the prediction as given and
    the prediction with every left and right swapped (labels, joints and
    curves together; :data:`capture.MIRROR_PART`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from capture import JOINTS, MIRROR_JOINT, MIRROR_PART, PART_IDS, PARTS, EigenbodyError

__all__ = [
    "TRUE_BONES",
    "Score",
    "FrameScore",
    "mirror_labels",
    "mirror_joints",
    "mirror_skeleton",
    "label_accuracy",
    "part_accuracy",
    "part_iou",
    "registration_correct",
    "joint_errors_mm",
    "curve_distance_mm",
    "score",
    "score_frame",
]

#: The true skeleton of each part, as a polyline through truth joints.
TRUE_BONES: dict[str, tuple[str, ...]] = {
    "trunk": ("pelvis", "neck"),
    "head": ("neck", "head_top"),
    "left_arm": ("left_shoulder", "left_elbow", "left_wrist"),
    "right_arm": ("right_shoulder", "right_elbow", "right_wrist"),
    "left_leg": ("left_hip", "left_knee", "left_ankle"),
    "right_leg": ("right_hip", "right_knee", "right_ankle"),
}

_MIRROR_ID = np.arange(len(PARTS) + 1, dtype=np.uint8)
for _p, _q in MIRROR_PART.items():
    _MIRROR_ID[PART_IDS[_p]] = PART_IDS[_q]


def _labels(a, what: str) -> np.ndarray:
    arr = np.asarray(a)
    if arr.ndim != 1:
        raise EigenbodyError(f"scoring: {what} must be a 1-D array of part ids, got shape {arr.shape}")
    if arr.size and (arr.min() < 0 or arr.max() > len(PARTS)):
        raise EigenbodyError(
            f"scoring: {what} holds ids outside 0..{len(PARTS)}: {sorted(set(arr.tolist()))[:10]}"
        )
    return arr.astype(np.uint8, copy=False)


def _pair(pred, truth) -> tuple[np.ndarray, np.ndarray]:
    p = _labels(pred, "predicted labels")
    t = _labels(truth, "truth labels")
    if p.shape != t.shape:
        raise EigenbodyError(
            f"scoring: predicted labels ({p.shape[0]}) and truth labels ({t.shape[0]}) differ in length"
        )
    return p, t


# ------------------------------------------------------------------ mirroring
def mirror_labels(labels: np.ndarray) -> np.ndarray:
    """(n,) uint8 part ids with every left and right part swapped."""
    return _MIRROR_ID[_labels(labels, "labels")]


def mirror_joints(joints_world: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Joint name -> position, with left and right names swapped."""
    return {MIRROR_JOINT.get(k, k): v for k, v in joints_world.items()}


def mirror_skeleton(skeleton_world: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Part name -> curve, with left and right parts swapped."""
    return {MIRROR_PART.get(k, k): v for k, v in skeleton_world.items()}


# ------------------------------------------------------------------ labels
def label_accuracy(pred: np.ndarray, truth: np.ndarray) -> float:
    """Fraction of voxels with ``pred == truth`` (unassigned predictions are wrong).

    Parameters
    ----------
    pred, truth : (n,) uint8
        Part ids (``capture.PART_IDS``), 0 = unassigned.

    Returns
    -------
    float in [0, 1]; NaN for no voxels.
    """
    p, t = _pair(pred, truth)
    if p.size == 0:
        return float("nan")
    return float(np.mean(p == t))


def part_accuracy(pred: np.ndarray, truth: np.ndarray) -> dict[str, float]:
    """Per part: fraction of the part's truth voxels predicted as it (NaN if it has none)."""
    p, t = _pair(pred, truth)
    out = {}
    for name in PARTS:
        k = PART_IDS[name]
        m = t == k
        out[name] = float(np.mean(p[m] == k)) if m.any() else float("nan")
    return out


def part_iou(pred: np.ndarray, truth: np.ndarray) -> dict[str, float]:
    """Per part: intersection over union of predicted and truth voxels (NaN if both empty)."""
    p, t = _pair(pred, truth)
    out = {}
    for name in PARTS:
        k = PART_IDS[name]
        union = np.count_nonzero((p == k) | (t == k))
        inter = np.count_nonzero((p == k) & (t == k))
        out[name] = inter / union if union else float("nan")
    return out


def _majority(pred: np.ndarray, truth: np.ndarray) -> dict[str, str | None]:
    out: dict[str, str | None] = {}
    for name in PARTS:
        m = pred == PART_IDS[name]
        if not m.any():
            out[name] = None
            continue
        counts = np.bincount(truth[m], minlength=len(PARTS) + 1)
        best = int(np.argmax(counts))
        out[name] = PARTS[best - 1] if best > 0 else None
    return out


def registration_correct(pred: np.ndarray, truth: np.ndarray, ok: bool = True) -> bool:
    """True when ``ok`` and every part's predicted voxels have that part as majority truth."""
    p, t = _pair(pred, truth)
    if not ok:
        return False
    return all(v == k for k, v in _majority(p, t).items())


# ------------------------------------------------------------------ joints
def joint_errors_mm(
    pred_joints: Mapping[str, np.ndarray], truth_joints: Mapping[str, np.ndarray]
) -> tuple[dict[str, float], tuple[str, ...]]:
    """Per-joint Euclidean error in millimetres.

    Parameters
    ----------
    pred_joints, truth_joints : mapping joint name -> (3,) float64, world, metres

    Returns
    -------
    errors : dict joint name -> float (mm), for joints in both
    missing : tuple of truth joints (of ``capture.JOINTS``) with no prediction
    """
    errors: dict[str, float] = {}
    missing = []
    for name in JOINTS:
        if name not in truth_joints:
            continue
        if name not in pred_joints or pred_joints[name] is None:
            missing.append(name)
            continue
        d = np.asarray(pred_joints[name], np.float64).reshape(3) - np.asarray(
            truth_joints[name], np.float64
        ).reshape(3)
        errors[name] = float(np.linalg.norm(d) * 1000.0)
    return errors, tuple(missing)


# ------------------------------------------------------------------ curves
def _resample(curve: np.ndarray, step_m: float) -> np.ndarray:
    curve = np.asarray(curve, np.float64).reshape(-1, 3)
    if len(curve) < 2:
        return curve
    seg = np.linalg.norm(np.diff(curve, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0:
        return curve[:1]
    n = max(2, int(np.ceil(s[-1] / step_m)) + 1)
    q = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(q, s, curve[:, i]) for i in range(3)], axis=1)


def _point_polyline_distance(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """(m,) distance of each point to the polyline ``poly`` (k, 3)."""
    best = np.full(len(points), np.inf)
    if len(poly) == 1:
        return np.linalg.norm(points - poly[0], axis=1)
    for a, b in zip(poly[:-1], poly[1:], strict=True):
        ab = b - a
        L2 = float(ab @ ab)
        t = np.zeros(len(points)) if L2 == 0 else np.clip((points - a) @ ab / L2, 0.0, 1.0)
        d = np.linalg.norm(points - (a + t[:, None] * ab), axis=1)
        best = np.minimum(best, d)
    return best


def curve_distance_mm(
    skeleton_world: Mapping[str, np.ndarray],
    truth_joints: Mapping[str, np.ndarray],
    step_m: float = 0.01,
) -> dict[str, float]:
    """Per part: mean distance (mm) from the predicted curve to the true bone polyline.

    Parameters
    ----------
    skeleton_world : mapping part name -> (s, 3) float64, world, metres
    truth_joints : mapping joint name -> (3,) float64, world, metres
    step_m : float
        Resampling step along the predicted curve.

    Returns
    -------
    dict part name -> float (mm); parts without a predicted curve are absent.
    """
    out = {}
    for part, chain in TRUE_BONES.items():
        if part not in skeleton_world or any(j not in truth_joints for j in chain):
            continue
        curve = np.asarray(skeleton_world[part], np.float64)
        if curve.size == 0:
            continue
        samples = _resample(curve, step_m)
        poly = np.stack([np.asarray(truth_joints[j], np.float64).reshape(3) for j in chain])
        out[part] = float(np.mean(_point_polyline_distance(samples, poly)) * 1000.0)
    return out


# ------------------------------------------------------------------ records
def _nanmedian(values) -> float:
    v = np.asarray(list(values), np.float64)
    return float(np.median(v)) if v.size else float("nan")


def _nanp90(values) -> float:
    v = np.asarray(list(values), np.float64)
    return float(np.percentile(v, 90)) if v.size else float("nan")


@dataclass(frozen=True)
class Score:
    """One set of scores (strict or mirror-invariant) of one frame.

    Attributes
    ----------
    label_accuracy : float
    part_accuracy, part_iou : dict part name -> float
    mean_iou : float
        Mean of ``part_iou`` over parts present in prediction or truth.
    registration_correct : bool
    majority : dict part name -> truth part name or None
        The majority truth part of each predicted part.
    joint_error_mm : dict joint name -> float
    joint_median_mm, joint_p90_mm : float
        Over the frame's estimated joints (NaN when none).
    joints_missing : tuple of str
    curve_distance_mm : dict part name -> float
    curve_distance_mean_mm : float
    """

    label_accuracy: float
    part_accuracy: dict
    part_iou: dict
    mean_iou: float
    registration_correct: bool
    majority: dict
    joint_error_mm: dict
    joint_median_mm: float
    joint_p90_mm: float
    joints_missing: tuple
    curve_distance_mm: dict
    curve_distance_mean_mm: float

    def to_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class FrameScore:
    """Strict and mirror-invariant scores of one frame.

    ``mirrored`` says whether the mirror-invariant score swapped left and right.
    """

    strict: Score
    mirror_invariant: Score
    mirrored: bool
    n_voxels: int
    info: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {
            "n_voxels": self.n_voxels,
            "mirrored": self.mirrored,
            "strict": self.strict.to_dict(),
            "mirror_invariant": self.mirror_invariant.to_dict(),
            **({"info": self.info} if self.info else {}),
        }


def _one(pred, truth, ok, pred_joints, truth_joints, skeleton) -> Score:
    iou = part_iou(pred, truth)
    errs, missing = joint_errors_mm(pred_joints, truth_joints)
    curves = curve_distance_mm(skeleton, truth_joints)
    iou_present = [v for v in iou.values() if np.isfinite(v)]
    return Score(
        label_accuracy=label_accuracy(pred, truth),
        part_accuracy=part_accuracy(pred, truth),
        part_iou=iou,
        mean_iou=float(np.mean(iou_present)) if iou_present else float("nan"),
        registration_correct=registration_correct(pred, truth, ok),
        majority=_majority(pred, truth),
        joint_error_mm=errs,
        joint_median_mm=_nanmedian(errs.values()),
        joint_p90_mm=_nanp90(errs.values()),
        joints_missing=missing,
        curve_distance_mm=curves,
        curve_distance_mean_mm=float(np.mean(list(curves.values()))) if curves else float("nan"),
    )


def score(
    pred_labels: np.ndarray,
    truth_labels: np.ndarray,
    pred_joints: Mapping[str, np.ndarray] | None = None,
    truth_joints: Mapping[str, np.ndarray] | None = None,
    skeleton_world: Mapping[str, np.ndarray] | None = None,
    ok: bool = True,
) -> FrameScore:
    """Strict and mirror-invariant scores of one labelled frame.

    Parameters
    ----------
    pred_labels, truth_labels : (n,) uint8
        Part id per carved voxel: predicted, and truth.
    pred_joints, truth_joints : mapping joint name -> (3,) float64, metres, optional
    skeleton_world : mapping part name -> (s, 3) float64, metres, optional
        The predicted skeleton curves.
    ok : bool
        Whether the registration succeeded (a failed one is never "correct").
    """
    pred, truth = _pair(pred_labels, truth_labels)
    pj = dict(pred_joints or {})
    tj = dict(truth_joints or {})
    sk = dict(skeleton_world or {})
    strict = _one(pred, truth, ok, pj, tj, sk)
    mirrored = _one(mirror_labels(pred), truth, ok, mirror_joints(pj), tj, mirror_skeleton(sk))
    use_mirror = bool(mirrored.label_accuracy > strict.label_accuracy)
    return FrameScore(
        strict=strict,
        mirror_invariant=mirrored if use_mirror else strict,
        mirrored=use_mirror,
        n_voxels=int(pred.size),
    )


def score_frame(points_world: np.ndarray, pred_labels: np.ndarray, registration, truth) -> FrameScore:
    """Score one frame's result against synth's truth.

    Parameters
    ----------
    points_world : (n, 3) float64
        Centres of the carved voxels (metres), in the order of ``pred_labels``.
    pred_labels : (n,) uint8
        Predicted part id per voxel.
    registration : register.Registration or None
        Gives joints, skeleton curves and ``ok``; None scores the labels only
        (and counts the registration as not correct).
    truth : mapping
        ``frame.truth`` as written by synth.
    """
    if not truth:
        raise EigenbodyError("scoring: this frame has no ground truth (frame.truth is empty)")
    import synth

    body = synth.body_from_truth(truth)
    pts = np.asarray(points_world, np.float64).reshape(-1, 3)
    truth_labels = np.asarray(body.label_points(pts), np.uint8) if len(pts) else np.zeros(0, np.uint8)
    if registration is None:
        return score(pred_labels, truth_labels, {}, body.joints_world, {}, ok=False)
    return score(
        pred_labels,
        truth_labels,
        registration.joints_world,
        body.joints_world,
        registration.skeleton_world,
        ok=bool(registration.ok),
    )
