"""Junction label refinement: the voxels around a limb's proximal joint go to the limb's tube.

Segmentation stops limb chains at the edge of the junction voxels (a leg at the
crotch, 4-10 cm below the hip joint; an arm short of the shoulder), and the
label fill (:func:`register._labels.fill_labels`) gives the junction voxels to
the nearest chain through the voxel graph, which is mostly the trunk. A body's
parts, however, meet at their joints: the top of the thigh beside the pelvis
belongs to the leg up to the hip joint. After registration and the joint
estimates, each non-root part gets a *bone*: its proximal joint followed by its
skeleton curve (proximal to distal). Near the proximal joint, a voxel is the
part's when it lies inside the part's tube around the bone (radius measured
from the part's own voxels) and past the plane through the joint across the
bone; voxels of the part behind that plane go back to the root, except, for
a part with ``PartSpec.junction_keep_behind_radii`` (the human arms), those
within that many radii behind the joint: the upper arm's rounded cap reaches
behind the shoulder joint, and a plane through a well-placed shoulder would
otherwise hand it to the trunk. Where tubes of
two parts overlap the one whose axis is nearer (relative to its radius) wins.
A voxel lying deeper in the body (its distance to the nearest empty voxel)
than the tube explains stays the root's: it is inside something larger (the
pelvis beside the top of the thigh), as in synth's rule that a point belongs
to the solid it lies deepest in.
This is a nearest-bone ("skinning") assignment restricted to the junction
regions; it is a departure from the paper (see docs/register.md).
"""

from __future__ import annotations

import numpy as np

from ._model import BodyModel
from ._params import RegisterParams

__all__ = ["refine_junction_labels", "distance_to_polyline"]


def distance_to_polyline(points: np.ndarray, poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance (m,) of each point (m, 3) to the polyline (s, 3) and the arc length of the foot."""
    pts = np.asarray(points, np.float64)
    poly = np.asarray(poly, np.float64)
    if len(poly) == 1:
        return np.linalg.norm(pts - poly[0], axis=1), np.zeros(len(pts))
    a = poly[:-1]
    ab = poly[1:] - a
    seg_len = np.linalg.norm(ab, axis=1)
    l2 = np.maximum(seg_len ** 2, 1e-18)
    # per component, (m, s-1): |rel|^2 - 2 u rel.ab + u^2 |ab|^2 without (m, s-1, 3) arrays
    rel_ab = np.zeros((len(pts), len(a)))
    rel2 = np.zeros((len(pts), len(a)))
    for k in range(3):
        r = pts[:, k:k + 1] - a[None, :, k]
        rel_ab += r * ab[None, :, k]
        rel2 += r * r
    u = np.clip(rel_ab / l2, 0.0, 1.0)
    d2 = rel2 - 2.0 * u * rel_ab + u * u * l2
    k = np.argmin(d2, axis=1)
    rows = np.arange(len(pts))
    arc0 = np.concatenate([[0.0], np.cumsum(seg_len)])[:-1]
    d = np.sqrt(np.maximum(d2[rows, k], 0.0))
    return d, arc0[k] + u[rows, k] * seg_len[k]


def body_depth(node_index: np.ndarray, spacing_m: float, which: np.ndarray,
               reach_m: float) -> np.ndarray:
    """Distance (m,) of the nodes ``which`` to the nearest empty voxel (metres, less half a voxel).

    Exact up to ``reach_m``: the distance transform runs on the box around
    those nodes grown by ``reach_m`` only (larger depths come out at least
    ``reach_m``).
    """
    from scipy import ndimage

    idx = np.asarray(node_index, np.int64)
    pad = int(np.ceil(reach_m / spacing_m)) + 2
    lo = idx[which].min(axis=0) - pad
    hi = idx[which].max(axis=0) + pad
    inbox = np.all((idx >= lo) & (idx <= hi), axis=1)
    rel = idx[inbox] - lo + 1
    occ = np.zeros(tuple(hi - lo + 3), bool)
    occ[tuple(rel.T)] = True
    edt = ndimage.distance_transform_edt(occ)
    return edt[tuple((idx[which] - lo + 1).T)] * spacing_m - 0.5 * spacing_m


def _proximal_joint(model: BodyModel, part: str, joints: dict):
    for spec in model.joints:
        if spec.part == part and spec.kind in ("along", "proximal") and spec.name in joints:
            return np.asarray(joints[spec.name], np.float64)
    return None


def _bone(curve: np.ndarray, joint: np.ndarray, n_max: int = 16) -> np.ndarray:
    """The joint followed by the part of the curve beyond the curve point nearest the joint.

    Resampled to at most ``n_max`` vertices evenly spaced in arc length.
    """
    d = np.linalg.norm(curve - joint, axis=1)
    i = int(np.argmin(d))
    rest = curve[i + 1:] if i > 0 else curve
    if len(rest) == 0:
        rest = curve[-1:]
    bone = np.concatenate([joint[None], rest], axis=0)
    if len(bone) <= n_max:
        return bone
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(bone, axis=0), axis=1))])
    u = np.linspace(0.0, s[-1], n_max)
    return np.stack([np.interp(u, s, bone[:, k]) for k in range(3)], axis=1)


def refine_junction_labels(points_world: np.ndarray, labels: np.ndarray, model: BodyModel,
                           skeleton_world: dict, joints_world: dict, stature_m: float,
                           params: RegisterParams, node_index: np.ndarray | None = None,
                           spacing_m: float = 0.0) -> tuple[np.ndarray, dict]:
    """Relabel the voxels around each non-root part's proximal joint by the part's tube.

    Parameters
    ----------
    points_world : (n, 3) float64
        Node centres, world metres.
    labels : (n,) uint8
        Part label ids (the model's ``label_id``), 0 = unassigned.
    model : BodyModel
        Each part's ``junction_keep_behind_radii`` (None: none kept).
    skeleton_world : dict part name -> (s, 3) float64
        Skeleton curves, proximal -> distal (left/right names already decided).
    joints_world : dict joint name -> (3,) float64
    stature_m : float
    params : RegisterParams
        ``junction_region_ratio``, ``junction_radius_scale``, ``junction_depth_test``,
        ``junction_depth_margin_voxels``,
        ``junction_cut_ratio``, ``junction_radius_quantile``,
        ``junction_max_radius_ratio``.

    node_index : (n, 3) int, optional
        The nodes' voxel indices (``Segmentation.node_index``), for the depth test.
    spacing_m : float
        Voxel size in metres (with ``node_index``).

    Returns
    -------
    labels : (n,) uint8
        A new array.
    info : dict
        ``to_part`` / ``to_root`` (voxels moved, per part), ``radius_m`` per part,
        ``skipped`` (part -> why its junction was left as it was).
    """
    out = np.asarray(labels, np.uint8).copy()
    info = {"to_part": {}, "to_root": {}, "radius_m": {}, "skipped": {}}
    pts = np.asarray(points_world, np.float64)
    if len(pts) == 0 or pts.ndim != 2 or pts.shape[1] != 3 or params.junction_region_ratio <= 0:
        return out, info
    depth_test = node_index is not None and spacing_m > 0 and params.junction_depth_test \
        and len(node_index) == len(pts)
    root = model.root.name
    ids = dict(model.label_ids)
    root_id = ids[root]
    region_r = params.junction_region_ratio * stature_m
    n = len(pts)
    best_score = np.full(n, np.inf)
    best_id = np.zeros(n, np.uint8)
    to_root = np.zeros(n, bool)
    moved_from = {}
    for part in model.part_names:
        if part == root or part not in skeleton_world:
            continue
        curve = np.asarray(skeleton_world[part], np.float64)
        joint = _proximal_joint(model, part, joints_world)
        if len(curve) < 2 or joint is None:
            continue
        pid = ids[part]
        bone = _bone(curve, joint)
        # the part's radius from its own voxels over the proximal part of the bone
        bone_len = float(np.sum(np.linalg.norm(np.diff(bone, axis=0), axis=1)))
        own = np.flatnonzero(out == pid)
        if len(own) < 10:
            continue
        d_j = np.linalg.norm(pts - joint, axis=1)
        own_near = own[d_j[own] <= 0.4 * bone_len + region_r]
        if len(own_near) >= 10:
            own = own_near
        own = own[:: max(1, len(own) // 1500)]  # the quantile needs no more
        d_own, s_own = distance_to_polyline(pts[own], bone)
        near = s_own <= 0.4 * bone_len
        if near.sum() < 10:
            near = np.ones(len(own), bool)
        radius = float(np.quantile(d_own[near], params.junction_radius_quantile))
        info["radius_m"][part] = radius
        cap = params.junction_max_radius_ratio * model.part(part).thickness.median_ratio * stature_m
        if radius > cap:
            # a tube this fat means the bone is off its voxels (a misplaced joint, a chain
            # that holds trunk voxels): leave this junction as the fill labelled it
            info["skipped"][part] = f"radius {radius:.3f} m > {cap:.3f} m"
            continue
        # the junction region: root, this part or unassigned, near the proximal joint
        cand = np.flatnonzero((d_j <= max(region_r, 2.5 * radius))
                              & ((out == root_id) | (out == pid) | (out == 0)))
        if len(cand) == 0:
            continue
        dist, _s = distance_to_polyline(pts[cand], bone)
        ahead = bone[np.searchsorted(np.concatenate(
            [[0.0], np.cumsum(np.linalg.norm(np.diff(bone, axis=0), axis=1))]),
            min(max(2.0 * radius, 0.05 * stature_m), 0.5 * bone_len)).clip(1, len(bone) - 1)]
        axis = ahead - joint
        axis /= max(np.linalg.norm(axis), 1e-12)
        t = (pts[cand] - joint) @ axis
        past = t >= params.junction_cut_ratio * radius
        keep = model.part(part).junction_keep_behind_radii
        # the part's own voxels behind the plane go to the root; with keep_behind, those
        # within that many radii behind the joint stay the part's (an arm's rounded cap)
        gone = ~past if keep is None else t < -keep * radius
        score = dist / (params.junction_radius_scale * radius)
        inside = past & (score <= 1.0)
        if depth_test and inside.any():
            # synth's (and anatomy's) rule: a point belongs to the solid it lies deepest in.
            # Past the joint plane and in the tube, the tube explains a depth of
            # (radius - distance to the bone); a voxel lying deeper in the body than that
            # is inside something larger (the pelvis beside the top of the thigh): root's.
            limb_depth = params.junction_radius_scale * radius - dist
            margin = params.junction_depth_margin_voxels * spacing_m
            sel = np.flatnonzero(inside)
            depth = body_depth(node_index, spacing_m, cand[sel], float(limb_depth[sel].max()) + margin)
            inside[sel] = depth <= limb_depth[sel] + margin
        c_in = cand[inside]
        better = score[inside] < best_score[c_in]
        best_score[c_in[better]] = score[inside][better]
        best_id[c_in[better]] = pid
        back = cand[gone & (out[cand] == pid)]
        to_root[back] = True
        moved_from[part] = pid
    claim = best_id > 0
    for part, pid in moved_from.items():
        info["to_part"][part] = int(np.count_nonzero(claim & (best_id == pid) & (out != pid)))
        info["to_root"][part] = int(np.count_nonzero(to_root & ~claim & (out == pid)))
    out[to_root & ~claim] = root_id
    out[claim] = best_id[claim]
    return out, info
