"""Arms hidden in the trunk's segment, recovered with the body prior (``RegisterParams.hidden_arms``).

On a visual hull of a subject whose arms hang against the sides (arms at
the sides, arms crossed, one hand on the head or the knee), carving fills the
crease between arm and torso: the trunk's cross-section is a rounded block
with the arms at its two lateral corners, segmentation finds no arm chain
(docs/segment.md, "Contact poses") and the registration reports the arm
missing. The trunk's voxels still hold it: the arm hangs from the shoulder,
along the trunk, at the trunk's lateral edge.

For each missing part whose proximal joint has a ``trunk_lateral_ratio``
rule (the shoulders) and a ``side``, once the subject's left axis is known:

* the **shoulder** is the trunk rule's point (``register._shoulder``);
* the **band**: root-labelled nodes from ``hidden_arm_top_ratio * S`` above
  the shoulder to ``hidden_arm_length_ratio * S`` below it along the trunk's
  chord (``S`` the registration's stature);
* **lateral offsets** are taken across the trunk's curve at each node's
  height, towards the arm's side;
* the **gates**: the band's lateral edge (``hidden_arm_edge_quantile`` of
  the offsets) must lie at least ``hidden_arm_min_half_width_ratio * S``
  out, wider than a trunk without arms at its sides, and, where the other
  arm of the pair was found, ``hidden_arm_min_excess_ratio * S`` farther out
  than the edge on that other side (the trunk's own half-width there);
* the **slab**: nodes of the band farther out than that edge minus the arm's
  width (``hidden_arm_width_scale`` times the model's arm diameter, ``2 *
  sqrt(2) * thickness.median_ratio * S``) become the arm's;
* with ``hidden_arm_joints``, a straight prior **skeleton**: from the
  shoulder along the slab's principal direction (down the trunk), the wrist
  ``extend_ratio * S`` of the part's ``along`` joint rule away, the elbow at
  the bend rule's ``fraction`` of that; joints are placed there.

Labels (and, with ``hidden_arm_joints``, skeleton and joints) change; the
candidate (Eq. 1) does not, and the part stays in
``Registration.missing_parts`` (no chain plays it).
"""

from __future__ import annotations

import numpy as np

from ._model import BodyModel
from ._params import RegisterParams
from ._shoulder import trunk_frame

__all__ = ["recover_hidden_arms"]


def recover_hidden_arms(points_world: np.ndarray, labels: np.ndarray, model: BodyModel,
                        skeleton: dict, joints: dict, missing: tuple, left_axis: np.ndarray | None,
                        stature_m: float, params: RegisterParams):
    """Label the missing arms from the trunk's lateral slabs.

    Parameters
    ----------
    points_world : (n, 3) float64
        Node centres, world metres.
    labels : (n,) uint8
        Node labels (model label ids) after the other label steps.
    skeleton, joints : dict
        The registration's skeleton curves (proximal -> distal, (s, 3)) and
        joints ((3,)), world metres; copies are returned.
    missing : tuple of str
        The registration's missing parts (after the left/right naming).
    left_axis : (3,) float64 or None
        The subject's left, unit; None: nothing is recovered (no side).
    stature_m : float

    Returns
    -------
    labels : (n,) uint8
    skeleton, joints : dict
        With the recovered parts' curves and joints added.
    info : dict part name -> dict
        Per part tried: ``recovered`` (bool), ``nodes`` relabelled,
        ``half_width_ratio`` (the band's edge / S), ``reason`` when not.
    """
    out = np.array(labels, np.uint8, copy=True)
    skel = dict(skeleton)
    jts = dict(joints)
    info: dict[str, dict] = {}
    root = skeleton.get(model.root.name)
    if (not params.hidden_arms or not missing or left_axis is None or root is None or len(root) < 2
            or not np.isfinite(stature_m) or stature_m <= 0):
        return out, skel, jts, info
    pts = np.asarray(points_world, np.float64)
    S = float(stature_m)
    root_id = model.label_ids[model.root.name]
    for name in missing:
        part = model.part(name)
        specs = [j for j in model.joints if j.part == name]
        prox = next((j for j in specs if j.trunk_lateral_ratio is not None), None)
        if prox is None or part.side not in ("left", "right"):
            continue
        frame = trunk_frame(prox, model, root, jts, left_axis, S)
        if frame is None:
            continue
        shoulder, up, lat = frame
        # heights along the trunk's chord, lateral offsets across the trunk's curve at that height
        h = (pts - shoulder) @ up
        band = (out == root_id) & (h <= params.hidden_arm_top_ratio * S) \
            & (h >= -params.hidden_arm_length_ratio * S)
        if int(band.sum()) < 10:
            info[name] = {"recovered": False, "nodes": 0, "reason": "no trunk nodes below the shoulder"}
            continue
        ch = (root - shoulder) @ up
        order = np.argsort(ch)
        cl = (root @ lat)[order]
        centre_lat = np.interp(h[band], ch[order], cl)
        off = pts[band] @ lat - centre_lat
        edge = float(np.quantile(off, params.hidden_arm_edge_quantile))
        rec = {"half_width_ratio": edge / S}
        # the other side of the same band: the trunk's own half-width where that arm was found
        rec["mirror_half_width_ratio"] = float(np.quantile(-off, params.hidden_arm_edge_quantile)) / S
        if edge < params.hidden_arm_min_half_width_ratio * S:
            rec.update(recovered=False, nodes=0, reason="trunk no wider than the model's at the side")
            info[name] = rec
            continue
        mirror_found = part.mirror is not None and part.mirror not in missing
        if mirror_found and edge - rec["mirror_half_width_ratio"] * S < params.hidden_arm_min_excess_ratio * S:
            rec.update(recovered=False, nodes=0,
                       reason="trunk no wider at this side than at the side of the arm found")
            info[name] = rec
            continue
        width = params.hidden_arm_width_scale * 2.0 * np.sqrt(2.0) * part.thickness.median_ratio * S
        take_band = off >= edge - width
        take = np.flatnonzero(band)[take_band]
        if len(take) < 10:
            rec.update(recovered=False, nodes=0, reason="slab too small")
            info[name] = rec
            continue
        q = pts[take]
        fwd = np.cross(up, lat)
        hq, fq = h[take], q @ fwd
        bins = np.floor(hq / (0.03 * S)).astype(np.int64)
        spans = [float(np.quantile(fq[bins == b], 0.9) - np.quantile(fq[bins == b], 0.1))
                 for b in np.unique(bins) if int((bins == b).sum()) >= 5]
        rec["reach_ratio"] = float(-np.quantile(hq, 0.05)) / S
        rec["depth_ratio"] = float(np.median(spans)) / S if spans else float("nan")
        c = q.mean(axis=0)
        _, _, vt = np.linalg.svd(q - c, full_matrices=False)
        d = vt[0] if float(vt[0] @ up) < 0 else -vt[0]
        if float(d @ -up) < 0.5:  # the slab must hang along the trunk
            d = -up
        along = next((j for j in specs if j.kind == "along" and j.extend_ratio), None)
        bend = next((j for j in specs if j.kind == "bend"), None)
        reach = (along.extend_ratio if along is not None else 0.33) * S
        frac = bend.fraction if bend is not None and bend.fraction is not None else 0.5
        out[take] = model.label_ids[name]
        elbow = shoulder + frac * reach * d
        wrist = shoulder + reach * d
        if params.hidden_arm_joints:
            skel[name] = np.linspace(shoulder, wrist, 9)
        for j in (specs if params.hidden_arm_joints else ()):
            if j is prox:
                jts[j.name] = shoulder
            elif j.kind == "bend":
                jts[j.name] = elbow
            elif j.kind in ("from_distal", "distal"):
                jts[j.name] = wrist
        rec.update(recovered=True, nodes=int(len(take)))
        info[name] = rec
    # joints in the model's order
    order_names = [j.name for j in model.joints]
    jts = {k: jts[k] for k in order_names if k in jts} | {k: v for k, v in jts.items() if k not in order_names}
    return out, skel, jts, info
