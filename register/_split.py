"""Cutting chains at T-junctions (a limb that segmentation grew into the trunk).

Segmentation sometimes grows one spline through a junction: the trunk chain
continues down one leg, and the other leg's chain ends beside the middle of
it. Before registering, such a chain is cut in two at the point nearest that
end. The two pieces are joined end to end by a strong connection, so the
merge step still offers the uncut chain: the registration chooses.

A cut is made where the end of another segment lies within ``split_scale *
(thickness_a + thickness_b)`` of an interior point of a chain's curve, at
least ``split_min_end_ratio * stature_guess`` (and 3 thicknesses) from both of
its ends, where ``stature_guess`` is the segmentation's extent. An end that the end graph already joins to one of the chain's ends (p >=
``merge_min_probability``) is an ordinary junction and cuts nothing. At most
``max_splits`` cuts are made, the closest first.
"""

from __future__ import annotations

import numpy as np

from segment import ChainEnd, EndConnection, EndGraph, Segment, Segmentation

from ._params import RegisterParams

__all__ = ["split_t_junctions", "cut_free_ends", "repair_curves"]


def _cumlen(c):
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(c, axis=0), axis=1))])


def _cut(seg: Segmentation, s: Segment, arc_m: float, new_id: int):
    """Two Segment records from ``s`` cut at arc length ``arc_m`` (ids s.segment_id, new_id)."""
    c = np.asarray(s.curve_world, np.float64)
    ct = np.asarray(s.curve_t, np.float64)
    L = _cumlen(c)
    t_cut = float(np.interp(arc_m, L, ct))
    p_cut = np.array([np.interp(arc_m, L, c[:, k]) for k in range(3)])
    th = np.asarray(s.thickness_m, np.float64)
    th_cut = float(np.interp(arc_m, L, th)) if len(th) == len(c) else float(s.mean_thickness_m)
    nodes = np.asarray(s.nodes, np.int64)
    site = np.asarray(s.site_t, np.float64)
    emb = np.asarray(seg.embedding, np.float64)
    out = []
    for k, keep in enumerate((L < arc_m, L > arc_m)):
        if k == 0:
            curve = np.concatenate([c[keep], p_cut[None]])
            cts = np.concatenate([ct[keep], [t_cut]])
            ths = np.concatenate([th[keep], [th_cut]]) if len(th) == len(c) else np.full(len(curve), th_cut)
            m = site <= t_cut
        else:
            curve = np.concatenate([p_cut[None], c[keep]])
            cts = np.concatenate([[t_cut], ct[keep]])
            ths = np.concatenate([[th_cut], th[keep]]) if len(th) == len(c) else np.full(len(curve), th_cut)
            m = site > t_cut
        n = nodes[m]
        near_cut = n[np.argsort(np.abs(site[m] - t_cut))[: max(1, min(20, len(n)))]] if len(n) else n
        e_cut = emb[near_cut].mean(axis=0) if len(near_cut) else np.zeros(emb.shape[1])
        ends_eig = np.asarray(s.ends_eig, np.float64)
        ends_eig = np.stack([ends_eig[0], e_cut]) if k == 0 else np.stack([e_cut, ends_eig[1]])
        out.append(Segment(
            segment_id=s.segment_id if k == 0 else new_id, seg_type=s.seg_type, nodes=n,
            site_t=site[m], curve_world=curve, curve_t=cts,
            length_m=float(_cumlen(curve)[-1]), thickness_m=ths,
            mean_thickness_m=float(np.mean(ths)), ends_world=np.stack([curve[0], curve[-1]]),
            ends_eig=ends_eig,
        ))
    return out


def _arc_mean_thickness_m(s: Segment) -> float:
    """Mean of the curve's thickness profile weighted by arc length (metres).

    The curve's samples are unevenly spaced (a piece cut from a longer chain
    keeps its samples' spacing, which moves with the chain's length), so the
    plain mean of the samples (``mean_thickness_m``) weighs wherever samples
    cluster; ``mean_thickness_m`` where there is no profile or no length.
    """
    c = np.asarray(s.curve_world, np.float64)
    th = np.asarray(s.thickness_m, np.float64)
    if len(th) != len(c) or len(c) < 2:
        return float(s.mean_thickness_m)
    step = np.linalg.norm(np.diff(c, axis=0), axis=1)
    if step.sum() <= 0:
        return float(s.mean_thickness_m)
    return float(np.sum(step * 0.5 * (th[1:] + th[:-1])) / step.sum())


def _extent_m(seg: Segmentation) -> float:
    """Diagonal of the nodes' bounding box (metres, world frame); 0 with no nodes."""
    pts = np.asarray(seg.points_world, np.float64)
    return float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0))) if len(pts) else 0.0


def _cut_and_rewire(seg: Segmentation, segs: list, conns: list, origin: list, breakable: list, sid: int,
                    arc_m: float, params: RegisterParams, drop=None):
    """Cut ``segs[sid]`` at ``arc_m`` in place; return the rewired connections, or None if a piece is empty.

    Piece a keeps the id and end 0; piece b gets the next id, and the
    connections at the old end 1 move to its end 1. The two pieces are joined
    end to end by ``split_join_probability``. ``drop(c)`` true leaves a
    connection out. ``segs``, ``origin`` and ``breakable`` are extended.
    """
    new_id = len(segs)
    a, b = _cut(seg, segs[sid], arc_m, new_id)
    if len(a.nodes) == 0 or len(b.nodes) == 0:
        return None
    moved = []
    for c in conns:
        if drop is not None and drop(c):
            continue
        ea = ChainEnd(new_id, 1) if c.a == ChainEnd(sid, 1) else c.a
        eb = ChainEnd(new_id, 1) if c.b == ChainEnd(sid, 1) else c.b
        moved.append(EndConnection(ea, eb, c.probability, c.distance_world_m, c.distance_eig,
                                   c.gap_world_m, getattr(c, "side_arc_m", np.nan)))
    moved.append(EndConnection(ChainEnd(sid, 1), ChainEnd(new_id, 0), params.split_join_probability, 0.0, 0.0))
    segs[sid] = a
    segs.append(b)
    origin.append(origin[sid])
    breakable.append(breakable[sid])
    return moved


def split_t_junctions(seg: Segmentation, params: RegisterParams):
    """Return (segmentation with cut chains, origin segment id per segment, notes).

    Segment ids of the result: the originals keep theirs (a cut segment keeps
    its id for the piece at its end 0); second pieces are appended.
    """
    n = len(seg.segments)
    origin = list(range(n))
    if params.max_splits <= 0 or n < 2:
        return seg, origin, []
    extent = _extent_m(seg)
    joined = {}
    for c in seg.end_graph.connections:
        if np.isfinite(getattr(c, "side_arc_m", np.nan)):
            continue  # a side join (segment's departure N) touches the chain's side: a T-junction may cut there
        for x, y in ((c.a, c.b), (c.b, c.a)):
            joined[(x, y.segment_id)] = max(joined.get((x, y.segment_id), 0.0), c.probability)
    cands = []
    for s in seg.segments:
        c0 = np.asarray(s.curve_world, np.float64)
        L0 = _cumlen(c0)
        if len(c0) < 2 or L0[-1] <= 0:
            continue
        # resample finely: distances to the curve, not to its few samples
        L = np.linspace(0.0, L0[-1], 200)
        c = np.stack([np.interp(L, L0, c0[:, k]) for k in range(3)], axis=1)
        margin = max(params.split_min_end_ratio * extent, 3.0 * float(s.mean_thickness_m))
        interior = (L > margin) & (L < L[-1] - margin)
        if not interior.any():
            continue
        for o in seg.segments:
            if o.segment_id == s.segment_id:
                continue
            if o.seg_type == 2:
                # a Type 2 segment's ends touching a chain's middle are its
                # loop-back contacts (a hand on the hip), not a junction to cut at
                continue
            for e in (0, 1):
                if joined.get((ChainEnd(o.segment_id, e), s.segment_id), 0.0) >= params.merge_min_probability:
                    continue  # already joined to one of the chain's ends: an ordinary junction
                q = np.asarray(o.ends_world[e], np.float64)
                d = np.linalg.norm(c - q, axis=1)
                d[~interior] = np.inf
                i = int(np.argmin(d))
                lim = params.split_scale * (float(s.mean_thickness_m) + float(o.mean_thickness_m))
                if d[i] <= lim:
                    cands.append((float(d[i]), s.segment_id, float(L[i]), ChainEnd(o.segment_id, e)))
    if not cands:
        return seg, origin, []
    cands.sort(key=lambda x: x[0])
    segs = list(seg.segments)
    conns = list(seg.end_graph.connections)
    breakable = list(seg.end_graph.breakable) + [False] * max(0, n - len(seg.end_graph.breakable))
    done: set[int] = set()
    notes = []
    for d, sid, arc, other in cands:
        if len(done) >= params.max_splits:
            break
        if sid in done or other.segment_id in done:
            continue
        def replaced(c, other=other, sid=sid):
            # the side join of the end that cuts this chain: the cut replaces it
            return bool(np.isfinite(getattr(c, "side_arc_m", np.nan)) and {c.a, c.b} & {other}
                        and sid in (c.a.segment_id, c.b.segment_id))

        new_id = len(segs)
        cut = _cut_and_rewire(seg, segs, conns, origin, breakable, sid, arc, params, drop=replaced)
        if cut is None:
            continue
        conns = cut
        done.update({sid, other.segment_id})
        notes.append(f"segment {sid} cut at {arc:.2f} m of its length, where segment "
                     f"{other.segment_id}'s end {other.end} meets it ({d:.3f} m): pieces {sid}, {new_id}")
    return _with_segments(seg, segs, conns, breakable), origin, notes


def cut_free_ends(seg: Segmentation, params: RegisterParams):
    """Return (segmentation with Type 2 segments cut near a free end, origin, notes).

    A Type 2 segment (a loop-back) with exactly one free end (no end-graph
    join of p >= ``merge_min_probability`` at it) is cut
    ``free_end_cut_ratio`` times the segmentation's extent from that end, when
    it is at least ``free_end_cut_min_length_ratio`` times that long and at least
    ``free_end_cut_min_thickness_ratio`` times as thick as the thickest
    segment (thickness: the arc-weighted mean of the curve's profile,
    :func:`_arc_mean_thickness_m`), and when the other piece is at least
    ``free_end_cut_min_rest_ratio`` times the extent long. A hand held on the head makes one Type 2
    segment of the upper trunk, the arm and the head; the cut offers a
    head-length piece at its top. The pieces are joined end to end by
    ``split_join_probability``, so the uncut chain stays a candidate. Segment
    ids as in :func:`split_t_junctions` (the piece at end 0 keeps the id).
    """
    n = len(seg.segments)
    origin = list(range(n))
    if params.free_end_cut_ratio <= 0 or n < 1:
        return seg, origin, []
    extent = _extent_m(seg)
    cut_m = params.free_end_cut_ratio * extent
    best: dict = {}
    for c in seg.end_graph.connections:
        for x in (c.a, c.b):
            best[x] = max(best.get(x, 0.0), c.probability)
    segs = list(seg.segments)
    conns = list(seg.end_graph.connections)
    breakable = list(seg.end_graph.breakable) + [False] * max(0, n - len(seg.end_graph.breakable))
    notes = []
    min_thick = params.free_end_cut_min_thickness_ratio * max(_arc_mean_thickness_m(s) for s in segs)
    for sid in range(n):
        s = segs[sid]
        if s.seg_type != 2 or cut_m <= 0 or s.length_m < params.free_end_cut_min_length_ratio * cut_m or _arc_mean_thickness_m(s) < min_thick:
            continue
        free = [e for e in (0, 1) if best.get(ChainEnd(sid, e), 0.0) < params.merge_min_probability]
        if len(free) != 1:
            continue
        L = float(_cumlen(np.asarray(s.curve_world, np.float64))[-1])
        if L - cut_m < params.free_end_cut_min_rest_ratio * extent:
            continue  # the cut would leave a stub on the other side
        arc = cut_m if free[0] == 0 else L - cut_m
        new_id = len(segs)
        cut = _cut_and_rewire(seg, segs, conns, origin, breakable, sid, arc, params)
        if cut is None:
            continue
        conns = cut
        notes.append(f"Type 2 segment {sid} cut {cut_m:.2f} m from its free end {free[0]}: "
                     f"pieces {sid}, {new_id}")
    if not notes:
        return seg, origin, []
    return _with_segments(seg, segs, conns, breakable), origin, notes


def _with_segments(seg: Segmentation, segs, conns, breakable) -> Segmentation:
    """``seg`` with its segments, node labels and end graph replaced (a cut's result)."""
    return Segmentation(
        ok=seg.ok, message=seg.message, node_index=seg.node_index, points_world=seg.points_world,
        embedding=seg.embedding, eigenvalues=seg.eigenvalues,
        segment_id=_relabel(seg, segs), site_t=seg.site_t, segments=tuple(segs),
        end_graph=EndGraph(tuple(conns), tuple(breakable)), dropped_components=seg.dropped_components,
        info=dict(seg.info),
    )


def _relabel(seg: Segmentation, segs) -> np.ndarray:
    sid = np.array(seg.segment_id, np.int64, copy=True)
    for s in segs:
        sid[np.asarray(s.nodes, np.int64)] = s.segment_id
    return sid


def repair_curves(seg: Segmentation, margin_thicknesses: float = 3.0):
    """Trim skeleton curves that leave their own voxels (a spline overshooting its data).

    A curve sample that is not finite, or farther than ``margin_thicknesses``
    thicknesses (and two voxel spacings) outside the bounding box of its
    segment's nodes, is dropped; when fewer than two samples remain (or the
    length is not a positive number), the curve is rebuilt from the nodes
    (centroids of 16 bins of site value). Returns (segmentation, notes).
    """
    pts = np.asarray(seg.points_world, np.float64)
    if pts.shape[1] != 3 or not seg.segments:
        return seg, []
    spacing = float(np.median(np.linalg.norm(np.diff(pts[: min(len(pts), 64)], axis=0), axis=1))) \
        if len(pts) > 1 else 0.0
    segs, notes = [], []
    for s in seg.segments:
        nodes = np.asarray(s.nodes, np.int64)
        c = np.asarray(s.curve_world, np.float64)
        if len(nodes) == 0:
            segs.append(s)
            continue
        p = pts[nodes]
        m = margin_thicknesses * float(s.mean_thickness_m) + 2.0 * spacing
        lo, hi = p.min(axis=0) - m, p.max(axis=0) + m
        inside = np.all((c >= lo) & (c <= hi), axis=1) & np.all(np.isfinite(c), axis=1)
        if inside.all() and len(c) >= 2 and np.isfinite(s.length_m) and s.length_m > 0:
            segs.append(s)
            continue
        ct = np.asarray(s.curve_t, np.float64)
        th = np.asarray(s.thickness_m, np.float64)
        if inside.sum() >= 2 and inside.sum() < len(c):
            curve, cts = c[inside], ct[inside] if len(ct) == len(c) else np.arange(inside.sum())
            ths = th[inside] if len(th) == len(c) else np.full(len(curve), s.mean_thickness_m)
            how = f"trimmed {int((~inside).sum())} of {len(c)} samples"
        else:
            t = np.asarray(s.site_t, np.float64)
            edges = np.linspace(t.min(), t.max() + 1e-12, 17)
            which = np.clip(np.digitize(t, edges) - 1, 0, 15)
            keep = [b for b in range(16) if np.any(which == b)]
            curve = np.array([p[which == b].mean(axis=0) for b in keep])
            cts = np.array([t[which == b].mean() for b in keep])
            ths = np.full(len(curve), s.mean_thickness_m)
            how = "rebuilt from its voxels"
            if len(curve) < 2:
                curve = np.stack([p.min(axis=0), p.max(axis=0)])
                cts, ths = np.array([t.min(), t.max()]), np.full(2, s.mean_thickness_m)
        L = float(_cumlen(curve)[-1])
        notes.append(f"segment {s.segment_id}'s curve left its voxels (length {s.length_m:.2f} m); "
                     f"{how}, length now {L:.2f} m")
        segs.append(Segment(
            segment_id=s.segment_id, seg_type=s.seg_type, nodes=s.nodes, site_t=s.site_t,
            curve_world=curve, curve_t=cts, length_m=max(L, 1e-6), thickness_m=ths,
            mean_thickness_m=s.mean_thickness_m, ends_world=np.stack([curve[0], curve[-1]]),
            ends_eig=s.ends_eig,
        ))
    if not notes:
        return seg, []
    out = Segmentation(
        ok=seg.ok, message=seg.message, node_index=seg.node_index, points_world=seg.points_world,
        embedding=seg.embedding, eigenvalues=seg.eigenvalues, segment_id=seg.segment_id,
        site_t=seg.site_t, segments=tuple(segs), end_graph=seg.end_graph,
        dropped_components=seg.dropped_components, info=dict(seg.info),
    )
    return out, notes
