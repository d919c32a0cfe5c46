"""Arms raised onto the head, recovered from the head's side (``RegisterParams.raised_arms``).

On a visual hull of a subject with one hand on the head (``hand_on_head``),
the raised arm, the head and the neck form a loop; segmentation grows no
chain for that arm (docs/segment.md, "hand_on_head: diagnosis"): the arm and
the head lie on one branch of the eigenmap and end in one Type 2 remainder,
whose free-end piece register takes as the head. The registration reports
the arm missing and labels most of its voxels head (standard suite, carves
s1-s3: 791 of 929, 403 of 434 and 103 of 103 right-arm voxels).

A head is about as wide as the model's head (``2 sqrt 2`` times its
thickness ratio, 0.074 S); a head part that also holds a raised arm is two
to three times as wide across the body, on the arm's side only. For each
missing part whose proximal joint has a ``trunk_lateral_ratio`` rule (the
arms) and a ``side``, once the subject's left axis is known:

* the **frame** is the trunk rule's shoulder point, the trunk's chord (up)
  and the direction across it to the arm's side (``register._shoulder``);
* the **nodes** are those labelled as a sideless part that shares the arm's
  proximal junction (the head), at least ``raised_arm_min_height_ratio * S``
  above the shoulder point along the chord (above the shoulders, where a
  head chain that runs into the chest is as wide as the shoulders);
* the **gates**: their lateral width (``hidden_arm_edge_quantile`` of the
  offsets across the body minus the opposite quantile) must be at least
  ``raised_arm_min_width_ratio * S``, and the width must lie on the arm's
  side (the upper edge farther from the median than the lower edge);
* the **arm** is the nodes farther towards the arm's side than the lower
  edge (the head's far side) plus ``raised_arm_head_width_ratio * S``.

Labels only: no skeleton, no joints (the arm's shape, over the head, is no
straight prior), the candidate (Eq. 1) does not change, and the part stays
in ``Registration.missing_parts``.
"""

from __future__ import annotations

import numpy as np

from ._model import BodyModel
from ._params import RegisterParams
from ._shoulder import trunk_frame

__all__ = ["recover_raised_arms"]


def recover_raised_arms(points_world: np.ndarray, labels: np.ndarray, model: BodyModel,
                        skeleton: dict, joints: dict, missing: tuple, left_axis: np.ndarray | None,
                        stature_m: float, params: RegisterParams):
    """Label missing arms that the head's part holds.

    Parameters
    ----------
    points_world : (n, 3) float64
        Node centres, world metres.
    labels : (n,) uint8
        Node labels (model label ids) after the other label steps.
    skeleton, joints : dict
        The registration's skeleton curves (proximal -> distal, (s, 3)) and
        joints ((3,)), world metres (read only: the trunk's curve and the
        shoulder rule's anchor).
    missing : tuple of str
        The missing parts still to try (after the left/right naming).
    left_axis : (3,) float64 or None
        The subject's left, unit; None: nothing is recovered (no side).
    stature_m : float

    Returns
    -------
    labels : (n,) uint8
        A copy, with the recovered arms' nodes relabelled.
    info : dict part name -> dict
        Per part tried: ``recovered`` (bool), ``nodes`` relabelled,
        ``width_ratio`` (the head nodes' lateral width / S), ``reason`` when not.
    """
    out = np.array(labels, np.uint8, copy=True)
    info: dict[str, dict] = {}
    root = skeleton.get(model.root.name)
    if (not params.raised_arms or not missing or left_axis is None or root is None or len(root) < 2
            or not np.isfinite(stature_m) or stature_m <= 0):
        return out, info
    pts = np.asarray(points_world, np.float64)
    S = float(stature_m)
    q_hi = float(params.hidden_arm_edge_quantile)
    q_lo = 1.0 - q_hi
    for name in missing:
        part = model.part(name)
        prox = next((j for j in model.joints if j.part == name and j.trunk_lateral_ratio is not None), None)
        if prox is None or part.side not in ("left", "right"):
            continue
        hosts = [model.label_ids[p.name] for p in model.parts
                 if p.side is None and p.name != model.root.name
                 and p.proximal_junction == part.proximal_junction]
        if not hosts:
            continue
        frame = trunk_frame(prox, model, root, joints, left_axis, S)
        if frame is None:
            continue
        shoulder, up, lat = frame
        h = (pts - shoulder) @ up
        sel = np.isin(out, hosts) & (h >= params.raised_arm_min_height_ratio * S)
        if int(sel.sum()) < 10:
            info[name] = {"recovered": False, "nodes": 0, "reason": "no head nodes above the shoulder"}
            continue
        off = pts[sel] @ lat
        lo, mid, hi = (float(v) for v in np.quantile(off, [q_lo, 0.5, q_hi]))
        rec = {"width_ratio": (hi - lo) / S}
        if hi - lo < params.raised_arm_min_width_ratio * S:
            rec.update(recovered=False, nodes=0, reason="head no wider than a head")
        elif hi - mid <= mid - lo:
            rec.update(recovered=False, nodes=0, reason="head wider on the side away from the arm")
        else:
            take = np.flatnonzero(sel)[off > lo + params.raised_arm_head_width_ratio * S]
            if len(take) < 10:
                rec.update(recovered=False, nodes=0, reason="too few nodes beyond the head's width")
            else:
                out[take] = model.label_ids[name]
                rec.update(recovered=True, nodes=int(len(take)))
        info[name] = rec
    return out, info
