"""The segment stage: graph -> eigenmap -> spline growing -> segments and the end graph."""

from __future__ import annotations

import time
from collections import deque
from dataclasses import replace

import numpy as np
import scipy.sparse as sp

from capture import EigenbodyError

from ._bend import continue_bent_chains, start_cluster_size
from ._bent_tube import continue_bent_tubes
from ._chains import chain_ends, end_axis
from ._contact import chains_across_contacts, chains_split_by, cut_contacts, split_clasped_chains
from ._continued_trim import trim_continued_chains
from ._crotch import keep_crotch_cuts
from ._eigen import blas_threads, laplacian_eigenmap
from ._fork import continue_forks
from ._graph import build_graph, connected_components
from ._hand import free_hand_ends
from ._neck import cut_necks
from ._params import SegmentParams
from ._records import ChainEnd, EndConnection, EndGraph, Segment, Segmentation
from ._run_on import cut_run_on_chains
from ._shoulder import trim_to_tube
from ._solids import redecide_junctions
from ._spline import (
    EXCESS_FIELDS,
    body_relative_spacing,
    fit_curve,
    grow_chains,
    relative_spacing,
    resolution_params,
)
from ._upperarm import claim_pressed_upper_arms

__all__ = ["segment_grid", "segment_nodes", "build_end_graph", "local_thin_mask"]


def segment_grid(grid, params: SegmentParams | None = None, progress=None) -> Segmentation:
    """Segment the occupied voxels of a :class:`carve.VoxelGrid` into 1-D chains.

    Parameters
    ----------
    grid : carve.VoxelGrid
    params : SegmentParams, optional
    progress : bool or callable(stage: str, fraction: float), optional
        True shows a tqdm bar; a callable is called as the stage advances.

    Returns
    -------
    Segmentation
        Node arrays hold the voxels of the largest connected component, in C
        order of ``grid.occupancy`` (``node_index`` gives their grid index).
    """
    if not hasattr(grid, "occupancy") or not hasattr(grid, "voxel_size_m"):
        raise EigenbodyError(f"segment_grid: grid must be a carve.VoxelGrid, got {type(grid).__name__}")
    idx = grid.occupied_indices()
    return segment_nodes(idx, grid.index_to_world(idx), params, progress=progress, spacing=grid.voxel_size_m)


def segment_nodes(
    node_index: np.ndarray,
    points_world: np.ndarray,
    params: SegmentParams | None = None,
    progress=None,
    spacing: float | None = None,
    embedding: np.ndarray | None = None,
) -> Segmentation:
    """Segment grid nodes (3-D voxels or 2-D pixels) into 1-D chains.

    Parameters
    ----------
    node_index : (n, k) int
        Grid index of each node, k = 2 or 3; rows unique.
    points_world : (n, k) float
        Node positions (metres for voxels; any unit for pixels).
    params : SegmentParams, optional
    progress : bool or callable(stage: str, fraction: float), optional
        True shows a tqdm bar; a callable is called as the stage advances.
    spacing : float, optional
        Node spacing in the units of ``points_world`` (default: estimated from
        the points and indices).
    embedding : (n, d) float, optional
        A precomputed eigenmap of the same nodes (for example a rotated one, to
        test invariance); skips the eigen solve. All nodes must form one
        connected component.

    Returns
    -------
    Segmentation
        ``ok=False`` with the reason in ``message`` when no 1-D structure is found.
    """
    p = params or SegmentParams()
    if not isinstance(p, SegmentParams):
        raise EigenbodyError(f"params: expected a segment.SegmentParams, got {type(p).__name__}")
    with blas_threads(p):
        return _segment_nodes(node_index, points_world, p, progress, spacing, embedding)


def _segment_nodes(node_index, points_world, p, progress, spacing, embedding) -> Segmentation:
    idx = np.asarray(node_index)
    pts = np.asarray(points_world, dtype=np.float64)
    if idx.ndim != 2 or idx.shape[1] not in (2, 3):
        raise EigenbodyError(f"node_index: expected an (n, 2) or (n, 3) integer array, got shape {idx.shape}")
    if pts.shape != idx.shape:
        raise EigenbodyError(f"points_world: expected shape {idx.shape} like node_index, got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise EigenbodyError("points_world: contains non-finite values")
    k = idx.shape[1]
    conn = p.connectivity
    if k == 2 and conn not in (4, 8):
        conn = 8 if conn in (18, 26) else 4
    if k == 3 and conn not in (6, 18, 26):
        raise EigenbodyError(f"SegmentParams.connectivity: {conn} is a 2-D connectivity; voxels need 6, 18 or 26")
    if spacing is None:
        spacing = _estimate_spacing(idx, pts)
    timings: dict = {}
    report, close = _reporter(progress)
    t0 = time.perf_counter()
    info: dict = {"params": p.as_dict(), "timings_s": timings, "connectivity": conn}

    def fail(msg, **kw):
        close()
        d = kw.get("d", p.n_dims)
        n_ = kw.get("n", 0)
        return Segmentation(
            ok=False, message=msg, node_index=kw.get("idx", idx[:0].astype(np.int64)),
            points_world=kw.get("pts", pts[:0]), embedding=kw.get("Y", np.zeros((n_, d))),
            eigenvalues=kw.get("lam", np.zeros(d)), segment_id=np.full(n_, -1, np.int64),
            site_t=np.full(n_, np.nan), segments=(), end_graph=EndGraph((), ()),
            dropped_components=kw.get("dropped", ()), info=info,
        )

    if idx.shape[0] == 0:
        return fail("no nodes to segment (empty input)")
    W_all = build_graph(idx, conn, p.weights, spacing)
    ncomp, comp = connected_components(W_all)
    sizes = np.bincount(comp, minlength=ncomp)
    dropped = tuple(int(s) for s in sizes[1:])
    keep = np.flatnonzero(comp == 0)
    W = W_all[keep][:, keep].tocsr()
    idx = idx[keep].astype(np.int64)
    pts = pts[keep]
    n = keep.size
    # thresholds rescaled to the node spacing relative to the reference (2 cm), in metres or by the body's size
    info["resolution_relative_spacing"] = relative_spacing(p, spacing, n if k == 3 else None)
    info["resolution_body_relative_spacing"] = body_relative_spacing(p, n if k == 3 else None)
    p = resolution_params(p, spacing, n if k == 3 else None)
    info["resolution_scaled"] = {k_: getattr(p, k_) for k_ in ("end_error_threshold", "end_trim_factor", "step_fraction", *EXCESS_FIELDS)}
    timings["graph"] = time.perf_counter() - t0
    report("graph", 0.1)
    comp_msg = f"; {len(dropped)} smaller component(s) dropped ({sum(dropped)} nodes)" if dropped else ""
    if n < max(2 * p.n0, p.n_dims + 2):
        return fail(f"largest connected component has {n} nodes, too few for 1-D chains (need >= {2 * p.n0})"
                    + comp_msg, idx=idx, pts=pts, n=n, dropped=dropped)
    t1 = time.perf_counter()
    # one-node-thin strands (a carve's hair of voxels) are left out of the eigenmap and of growing (departure J)
    core = np.arange(n)
    if p.strand_max_degree > 0:
        keep = _strand_free(W, p.strand_max_degree)
        if not keep.all() and keep.sum() >= max(2 * p.n0, p.n_dims + 2):
            _, lab_k = connected_components(W[keep][:, keep].tocsr())
            core = np.flatnonzero(keep)[lab_k == 0]
    info["strand_nodes"] = int(n - core.size)
    Wc = W if core.size == n else W[core][:, core].tocsr()
    if embedding is not None:
        Y = np.asarray(embedding, dtype=np.float64)
        if Y.ndim != 2 or Y.shape[0] != n or dropped:
            raise EigenbodyError(
                f"embedding: expected ({n}, d) for one connected component of {n} nodes, got {Y.shape}"
                f" with {len(dropped)} other component(s)"
            )
        lam = np.full(Y.shape[1], np.nan)
        einfo = {"solver": "given"}
        Yc = Y[core]
    else:
        try:
            Yc, lam, einfo = laplacian_eigenmap(Wc, p.n_dims, p)
        except EigenbodyError as exc:
            return fail(f"eigenmap failed: {exc}" + comp_msg, idx=idx, pts=pts, n=n, dropped=dropped)
    timings["eigenmap"] = time.perf_counter() - t1
    info["eigen"] = einfo
    report("eigenmap", 0.5)
    t2 = time.perf_counter()
    segid = np.full(n, -1, np.int64)
    site = np.full(n, np.nan)
    types: list[int] = []
    chains_info = []
    reasons = []
    sub = core  # nodes of this round's graph
    Z = Yc * np.sqrt(core.size)
    Wr = Wc
    cut_pairs = np.zeros((0, 2), np.int64)
    wide_later = p.contact_grow_ratio > 0 and p.contact_grow_across_only
    Wc0, Yc0, lam0 = Wc, Yc, lam
    if p.contact_edge_ratio > 0 and embedding is None:
        # grid edges between touching surfaces (a hand on a hip): cut them and re-embed, until none is left
        Wr, Yc, lam, cut_pairs = cut_contacts(Wc, Yc, lam, p, 0.0 if wide_later else p.contact_grow_ratio)
        Z = Yc * np.sqrt(core.size)
        info["contact_edges"] = int(len(cut_pairs))
    Y = _fill_embedding(W, core, Yc, n)
    for rnd in range(p.max_rounds):
        chains, reason, attempts = grow_chains(Z, p, Wr, n_ref=n, norm_fallback=rnd == 0)
        across = chains_across_contacts(chains, cut_pairs, core.size) if rnd == 0 and wide_later else []
        if across:
            # a chain grew across a cut contact: the contact is wider than its cut edges. Cut it with its
            # neighbourhood (contact_grow_ratio); where that divides the chain in two, grow again (G, wide)
            wide = cut_contacts(Wc0, Yc0, lam0, p, p.contact_grow_ratio)
            if chains_split_by(chains, across, wide[0], start_cluster_size(p, n)):
                Wr, Yc, lam, cut_pairs = wide
                Z = Yc * np.sqrt(core.size)
                Y = _fill_embedding(W, core, Yc, n)
                info["contact_edges_wide"] = int(len(cut_pairs))
                chains, reason, attempts = grow_chains(Z, p, Wr, n_ref=n, norm_fallback=True)
        info.setdefault("attempts", []).append(attempts)
        if p.bend_chains:
            # a chain stopped at a bend is grown on from its end (departure R)
            bent = continue_bent_chains(Z, Wr, chains, p, start_cluster_size(p, n), n, _node_depth(idx)[sub])
            info.setdefault("bend_chains", []).append(bent)
        reasons.append(f"round {rnd + 1}: {len(chains)} chain(s), {reason}")
        for c in chains:
            segid[sub[c.nodes]] = len(types)
            site[sub[c.nodes]] = c.site_t
            types.append(c.seg_type)
            chains_info.append({
                "round": rnd + 1, "type": c.seg_type, "nodes": int(c.nodes.size), "start": int(sub[c.start_node]),
                "stops": c.stop_reasons, "directions": len(c.directions), "linearity": c.linearity,
                "spread": c.straightness,
            })
        if not chains or rnd + 1 == p.max_rounds:
            break
        # re-embed what is left: its own eigenmap is no longer dominated by the chains just removed
        free = np.flatnonzero(segid < 0)
        if free.size < max(2 * p.n0, p.min_segment_fraction * n, p.n_dims + 2):
            break
        Wf = W[free][:, free].tocsr()
        _, lab_f = connected_components(Wf)
        sub = free[lab_f == 0]
        Wr = W[sub][:, sub].tocsr()
        try:
            Yr, _, _ = laplacian_eigenmap(Wr, p.n_dims, p)
        except EigenbodyError:
            break
        Z = Yr * np.sqrt(sub.size)
    clasp_pairs = []
    if p.clasp_split:
        # two limbs joined at their tips (clasped hands) grown as one chain: split it (departure P)
        info["clasp_split"] = split_clasped_chains(W, pts, segid, site, types, len(types), p)
        for rec in info["clasp_split"]:
            chains_info.append(dict(chains_info[rec["chain"]], split_from=rec["chain"]))
            clasp_pairs.append(rec["pair"])
    reason = "; ".join(reasons)
    timings["grow"] = time.perf_counter() - t2
    info["stop_reason"] = reason
    info["chains"] = chains_info
    report("grow", 0.8)
    t3 = time.perf_counter()
    n_grown = len(types)
    if n_grown == 0:
        # a remainder alone is no evidence of 1-D structure (a solid cube ends here)
        return fail(f"no 1-D structure found: no chain with a strong 1-D structure was grown ({reason})"
                    + comp_msg, idx=idx, pts=pts, Y=Y, lam=lam, n=n, dropped=dropped)
    if p.trim_splitting_chains:
        info["trimmed_chains"] = _trim_splitting_chains(
            W, segid, site, types, n_grown, max(p.n0, p.min_segment_fraction * n), p.trim_max_fraction,
            p.trim_step_fraction, p.trim_touch_fraction)
    cut_back: list = []
    if p.runon_cut:
        # a limb chain that ran on into a thicker part (off an aligned lattice: a leg up the pelvis), cut back
        before = (segid.copy(), site.copy()) if p.crotch_keep else None
        info["runon_cut"] = cut_run_on_chains(idx, W, segid, site, types, n_grown, p)
        # the legs Z cut back by junction_gate_min_cut of their nodes or more, by their kept nodes (ids change
        # when chains merge): S's end gate reads them as O finds them (junction_gate_as_grown)
        cut_back = [np.flatnonzero(segid == c) for c, _, g in info["runon_cut"]
                    if g >= p.junction_gate_min_cut * (g + np.sum(segid == c))]
        if before is not None:
            # a leg cut at the crotch beside its partner (not run on into the pelvis) keeps its nodes (AB)
            info["crotch_keep"] = keep_crotch_cuts(idx, W, *before, segid, site, info["runon_cut"], n_grown, p)
    depth = None
    if p.extend_chains:
        depth = _node_depth(idx)
        info["extended_chains"] = _extend_chains(idx, W, segid, site, types, n_grown, depth, p,
                                                 p.merge_end_fraction)
    if p.hand_free_end and idx.shape[1] == 3:
        # a Type 2 chain whose one end is a free hand lying against another part: Type 1 (departure V)
        depth = _node_depth(idx) if depth is None else depth
        info["hand_free_end"] = free_hand_ends(
            idx, segid, site, types, n_grown, depth, p,
            lambda c: sum(e[1] for e in _extend_chains(idx, W, segid, site, types, n_grown, depth,
                                                        replace(p, extend_type2_chains=True),
                                                        p.merge_end_fraction, only=c)))
    if p.shoulder_trim:
        depth = _node_depth(idx) if depth is None else depth
        info["shoulder_trim"] = trim_to_tube(idx, W, segid, site, types, n_grown, depth, p)
    if p.continued_trim and p.extend_chains:
        # the chains M continued, held to their own tube without U's margin (departure X)
        depth = _node_depth(idx) if depth is None else depth
        info["continued_trim"] = trim_continued_chains(
            idx, W, segid, site, types, n_grown, depth, [e[0] for e in info.get("extended_chains", [])], p)
    n_thin = 0
    radii: list = []
    if p.thin_part_radius_m > 0 or p.thin_part_radius_fraction > 0:
        thin_info: list = []
        info["thin_parts"] = thin_info
        depth = _node_depth(idx) if depth is None else depth
        if p.thin_part_radius_m > 0:
            radii = [p.thin_part_radius_m / spacing]
        else:
            fr = [p.thin_part_radius_fraction]
            if 0 < p.thin_part_radius_fraction_min < p.thin_part_radius_fraction:
                nstep = int(np.floor((p.thin_part_radius_fraction - p.thin_part_radius_fraction_min)
                                     / max(p.thin_part_radius_step, 1e-6) + 1e-9))
                fr = [p.thin_part_radius_fraction_min + i * p.thin_part_radius_step for i in range(nstep + 1)]
                if fr[-1] < p.thin_part_radius_fraction - 1e-9:
                    fr.append(p.thin_part_radius_fraction)
            radii = [f * float(depth.max()) for f in fr]
        info["thin_part_radii_m"] = [float(r * spacing) for r in radii]
        for r_nodes in radii:
            buf = p.thin_part_buffer_fraction * r_nodes if p.thin_part_buffer_fraction > 0 else p.thin_part_buffer_m / spacing
            for nodes, t, typ in _thin_parts(idx, pts, Y, W, segid, p, n, r_nodes, int(round(buf)), thin_info,
                                             spacing, depth):
                segid[nodes] = len(types)
                site[nodes] = t
                types.append(typ)
                n_thin += 1
    info["n_thin_part_segments"] = n_thin
    if p.bent_tube and idx.shape[1] == 3:
        # a chain stopped at a bend (a knee) continued along the next segment's own tube (departure Y)
        depth = _node_depth(idx) if depth is None else depth
        info["bent_tube"] = continue_bent_tubes(
            idx, W, segid, site, types, n_grown, depth, [e[0] for e in info.get("extended_chains", [])], p,
            _extend_layers, local_thin_mask)
    if p.remainder_segments:
        for nodes, t, typ in _remainder_chains(W, segid, p, n):
            segid[nodes] = len(types)
            site[nodes] = t
            types.append(typ)
    info["n_remainder_segments"] = len(types) - n_grown
    n_left0 = int(np.sum(segid < 0))
    _assign_leftovers(W, segid, site, p.leftover_max_hops)
    info["leftover_before"] = n_left0
    info["leftover_after"] = int(np.sum(segid < 0))
    if n_thin and p.thin_part_attach_cos > 0:
        attached = _attach_thin_parts(segid, site, types, pts, n_grown, n_thin, p.merge_end_fraction,
                                      p.thin_part_attach_cos, p.thin_part_attach_gap * max(radii) * spacing)
        n_thin -= len(attached)
        info["thin_parts_attached"] = attached
        info["n_thin_part_segments"] = n_thin  # pieces left as segments of their own
    if p.merge_broken_chains:
        merged = _merge_broken_chains(W, segid, site, types, n_grown, p.merge_end_fraction, clasp_pairs)
        n_grown -= len(merged)
        info["merged_chains"] = merged
    # The junction re-decision (departures O and S) runs on the finished chains; what it changes is kept
    # apart from the chains as grown (``Segmentation.core``), on which register fits its geometry.
    core_state = None
    if (p.fork_chains or p.junction_solids or p.upper_arm_claim or p.neck_cut) and idx.shape[1] == 3:
        core_state = (segid.copy(), site.copy())
        depth = _node_depth(idx) if depth is None else depth
        if p.neck_cut:
            # a head run on past its neck into the shoulders, cut back where the body widens (AC)
            info["neck_cut"] = cut_necks(idx, W, segid, site, types, n_grown, depth, p)
        before_fork = None
        if p.junction_gate_as_grown:
            # S's end gate reads the legs Z cut as O found them (segment/_solids.py)
            cut = [int(np.bincount(segid[v][segid[v] >= 0]).argmax()) for v in cut_back if np.any(segid[v] >= 0)]
            before_fork = np.where(np.isin(segid, cut), segid, -1)
        if p.fork_chains:
            # the leg chains past the crotch into their own tube (departure O)
            info["fork_chains"] = continue_forks(idx, W, segid, site, types, n_grown, depth, p)
        if p.junction_solids:
            # each voxel near a limb's junction to the solid (limb tube or trunk) it lies deepest in (S)
            info["junction_solids"] = redecide_junctions(idx, W, segid, site, types, n_grown, depth, p,
                                                         before_fork)
        if p.upper_arm_claim:
            # the rind of a pressed upper arm left in the trunk, back to the arm's chain (segment/_upperarm.py)
            info["upper_arm_claim"] = claim_pressed_upper_arms(idx, W, segid, site, types, n_grown, depth, p)
    segments = tuple(
        _make_segment(i, types[i], np.flatnonzero(segid == i), site, pts, Y, p) for i in range(len(types))
    )
    for s in segments:
        site[s.nodes] = s.site_t
    end_graph = build_end_graph(segments, n, spacing, p, points_world=pts)
    core = None
    if core_state is not None and not np.array_equal(core_state[0], segid):
        c_segid, c_site = core_state
        moved = c_segid != segid
        changed = set(np.unique(c_segid[moved]).tolist()) | set(np.unique(segid[moved]).tolist())
        c_segments = tuple(
            _make_segment(i, types[i], np.flatnonzero(c_segid == i), c_site, pts, Y, p) if i in changed
            else segments[i] for i in range(len(types))
        )
        for s in c_segments:
            c_site[s.nodes] = s.site_t
        core = Segmentation(
            ok=True, message="the chains as grown, before the junction re-decision", node_index=idx,
            points_world=pts, embedding=Y, eigenvalues=lam, segment_id=c_segid, site_t=c_site,
            segments=c_segments, end_graph=build_end_graph(c_segments, n, spacing, p, points_world=pts),
            dropped_components=dropped, info=info)
        info["junction_nodes_moved"] = int(moved.sum())
    timings["segments"] = time.perf_counter() - t3
    timings["total"] = time.perf_counter() - t0
    report("done", 1.0)
    close()
    n_un = int(np.sum(segid < 0))
    if not einfo.get("converged", True):
        comp_msg += (f"; warning: the eigen solve did not reach its tolerance (max residual "
                     f"{float(np.max(einfo['residuals'])):.2g} > {einfo['tol_abs']:.2g})")
    msg = (
        f"{len(segments)} segment(s) ({sum(t == 2 for t in types)} of Type 2, {n_thin} thin part(s), "
        f"{len(types) - n_grown - n_thin} from the remainder) from {n} nodes; {n_un} unassigned; growing stopped: {reason}; solver {einfo['solver']}"
        + comp_msg
    )
    return Segmentation(
        ok=True, message=msg, node_index=idx, points_world=pts, embedding=Y, eigenvalues=lam, segment_id=segid,
        site_t=site, segments=segments, end_graph=end_graph, dropped_components=dropped, info=info,
        core=core,
    )


def _reporter(progress):
    """(report(stage, fraction), close()) for a progress argument: None, True (tqdm) or a callable."""
    if progress is None or progress is False:
        return (lambda stage, frac: None), (lambda: None)
    if progress is True:
        from tqdm import tqdm

        bar = tqdm(total=100, desc="segment", unit="%", leave=False)

        def report(stage, frac):
            bar.set_postfix_str(stage)
            bar.update(max(0, int(round(100 * frac)) - bar.n))

        return report, bar.close
    if not callable(progress):
        raise EigenbodyError(f"progress: expected None, True or a callable, got {type(progress).__name__}")
    return progress, (lambda: None)


def _estimate_spacing(idx, pts) -> float:
    if idx.shape[0] < 2:
        return 1.0
    di = idx - idx[0]
    dp = pts - pts[0]
    m = np.abs(di).sum(axis=1) > 0
    if not np.any(m):
        return 1.0
    return float(np.median(np.linalg.norm(dp[m], axis=1) / np.linalg.norm(di[m], axis=1)))


def _remainder_chains(W, segid, p: SegmentParams, n):
    """The connected pieces of the nodes left after growing, large enough to be segments.

    Each is parameterised by the Fiedler vector of its own subgraph (its
    1-D coordinate); Type 2 when it touches two or more grown segments.
    """
    free = np.flatnonzero(segid < 0)
    if free.size == 0:
        return []
    Wf = W[free][:, free].tocsr()
    nc, lab = connected_components(Wf)
    out = []
    min_size = max(p.n0, p.min_segment_fraction * n)
    for c in range(nc):
        nodes = free[lab == c]
        if nodes.size < min_size:
            break  # components are sorted by size
        sub = W[nodes][:, nodes].tocsr()
        try:
            y, _, _ = laplacian_eigenmap(sub, 1, p)
            t = y[:, 0] * np.sqrt(nodes.size)
        except EigenbodyError:
            t = np.zeros(nodes.size)
        touching = np.unique(segid[W[nodes].indices])
        touching = touching[touching >= 0]
        out.append((nodes, t - t.min(), 2 if touching.size >= 2 else 1))
    return out


def local_thin_mask(node_index: np.ndarray, radius_nodes: float, depth: np.ndarray | None = None) -> np.ndarray:
    """Nodes not covered by any ball of ``radius_nodes`` (node spacings) that fits inside the node set.

    The complement of the morphological opening of the occupancy by a ball: a
    voxel is *thin* when its local thickness (the radius of the largest
    inscribed ball containing it) is below the radius.

    Parameters
    ----------
    node_index : (n, k) int
        Grid indices of the nodes (k = 2 or 3).
    radius_nodes : float
        Ball radius in node spacings.
    depth : (n,) float, optional
        The nodes' depth (their Euclidean distance transform, ``_node_depth``)
        when already computed: the same mask, one distance transform fewer.

    Returns
    -------
    (n,) bool
    """
    from scipy import ndimage

    if depth is None:
        occ, rel = _occupancy(node_index, int(np.ceil(radius_nodes)) + 2)
        core = ndimage.distance_transform_edt(occ) >= radius_nodes  # centres of balls inside the nodes
    else:
        occ, rel = _occupancy(node_index, 1)
        core = np.zeros(occ.shape, bool)
        core[rel] = np.asarray(depth) >= radius_nodes
    if not core.any():
        return np.ones(len(rel[0]), bool)
    covered = ndimage.distance_transform_edt(~core) <= radius_nodes
    return ~covered[rel]


def max_inscribed_radius(node_index: np.ndarray) -> float:
    """The largest distance (node spacings) from a node to the outside of the node set: the maximum of its
    Euclidean distance transform (a body's is the trunk's half-thickness).

    Parameters
    ----------
    node_index : (n, k) int
        Grid indices of the nodes.

    Returns
    -------
    float
    """
    return float(_node_depth(node_index).max())


def _node_depth(node_index: np.ndarray) -> np.ndarray:
    """(n,) Euclidean distance (node spacings) of each node to the nearest cell outside the node set (1 at the surface)."""
    from scipy import ndimage

    occ, rel = _occupancy(node_index, 1)
    return ndimage.distance_transform_edt(occ)[rel]


def _occupancy(node_index: np.ndarray, pad: int):
    """(occupancy grid (bool) with ``pad`` empty cells on every side, the nodes' grid positions in it)."""
    idx = np.asarray(node_index, dtype=np.int64)
    lo = idx.min(axis=0) - pad
    occ = np.zeros(tuple(idx.max(axis=0) - lo + pad + 1), bool)
    rel = tuple((idx - lo).T)
    occ[rel] = True
    return occ, rel


def _join_thin_pieces(W, thin, lab, nc, allowed, hops: int, min_nodes: int) -> np.ndarray:
    """``thin`` plus the bridges between its pieces: for each two pieces of at least ``min_nodes`` nodes
    (labels ``lab`` of the ``nc`` connected pieces of ``thin``) at most 2 ``hops`` graph hops apart, the
    allowed (free, outside the buffer) nodes on their shortest paths (a limb's thin part broken at its elbow
    or where it presses into the trunk).

    Returns
    -------
    (m,) int64, sorted node ids
    """
    sizes = np.bincount(lab, minlength=nc)
    big = np.flatnonzero(sizes >= min_nodes)
    if big.size < 2:
        return thin
    n = W.shape[0]
    ok = np.zeros(n, bool)
    ok[allowed] = True
    ok[thin] = True
    Wa = W[ok][:, ok].tocsr()
    pos = np.full(n, -1)
    pos[np.flatnonzero(ok)] = np.arange(int(ok.sum()))
    # hop distance of every allowed node to each big piece (up to ``hops``), then the nodes on the shortest
    # paths between two pieces at most 2 ``hops`` apart: a bridge one path wide, not the lens between them
    dist = np.full((big.size, Wa.shape[0]), np.iinfo(np.int64).max // 4)
    for j, c in enumerate(big):
        reach = np.zeros(Wa.shape[0], bool)
        reach[pos[thin[lab == c]]] = True
        dist[j, reach] = 0
        for h in range(1, hops + 1):
            reach = reach | (Wa @ reach.astype(np.float64) > 0)
            dist[j, reach & (dist[j] > h)] = h
    on = np.zeros(Wa.shape[0], bool)
    for a in range(big.size):
        for b in range(a + 1, big.size):
            tot = dist[a] + dist[b]
            gap = tot.min()
            if gap <= 2 * hops:
                on |= tot == gap
    bridge = np.flatnonzero(ok)[on]
    return np.union1d(thin, bridge)


def _fill_collinear_pieces(idx, pts, Y, W, thin, lab, nc, allowed, depth, radius_nodes, p: SegmentParams,
                           record: list) -> np.ndarray:
    """``thin`` plus the filled tubes of collinear thin pieces (an arm pressed into the trunk, thin in pieces).

    Thin pieces of at least ``n0`` nodes are grouped while two of them lie within ``thin_part_fill_gap`` x
    the radius of each other and the group's 3-D points keep a first principal variance fraction of at
    least ``thin_part_linearity`` (pieces of one straight tube). Each group of two or more pieces is given
    a skeleton curve (a smoothing spline of its points against their projection on the group's axis), and
    the allowed nodes (free, outside the buffer) that are thin at ``thin_part_fill_fraction`` x the body's
    largest inscribed radius and lie within ``thin_part_fill_tube`` x the pieces' median distance of that
    curve, inside its span, are added (the limb's layer pressed into the trunk, covered by the trunk's
    balls at the split's radius but not by larger ones near the limb's axis), unless they are more than
    ``thin_part_fill_max_added`` x the pieces' own nodes. Appends one record per group.

    Returns
    -------
    thin : (m,) int64
        Sorted node ids, ``thin`` with the added nodes.
    added : (k,) int64
        The added nodes.
    """
    sizes = np.bincount(lab, minlength=nc)
    big = np.flatnonzero(sizes >= p.n0)
    if big.size < 2:
        return thin, np.zeros(0, np.int64)
    X = idx.astype(np.float64)
    pieces = [thin[lab == c] for c in big]

    def axis(nodes):
        x = X[nodes]
        _, s, vt = np.linalg.svd(x - x.mean(axis=0), full_matrices=False)
        return vt[0], float(s[0] ** 2 / max(float(np.sum(s ** 2)), 1e-12))

    axes = [axis(q)[0] for q in pieces]

    # pairs by their smallest point distance, nearest first
    gap = p.thin_part_fill_gap * radius_nodes
    pairs = []
    for a in range(len(pieces)):
        for b in range(a + 1, len(pieces)):
            d, _ = _nearest(X[pieces[a]], X[pieces[b]])
            if d.min() <= gap:
                pairs.append((float(d.min()), a, b))
    group = list(range(len(pieces)))
    members = {i: [i] for i in group}
    for _, a, b in sorted(pairs):
        ga, gb = group[a], group[b]
        if ga == gb:
            continue
        both = members[ga] + members[gb]
        u, lin = axis(np.concatenate([pieces[i] for i in both]))
        # one straight tube: the union is elongated and every piece runs along its axis
        if lin < p.thin_part_linearity or min(abs(float(axes[i] @ u)) for i in both) < p.thin_part_fill_cos:
            continue
        for i in members[gb]:
            group[i] = ga
        members[ga] = both
        del members[gb]
    thin_fill = None
    add = []
    for mem in members.values():
        if len(mem) < 2:
            continue
        nodes = np.concatenate([pieces[i] for i in mem])
        x = X[nodes]
        c0 = x.mean(axis=0)
        u = axis(nodes)[0]
        site = np.full(idx.shape[0], np.nan)
        site[nodes] = (x - c0) @ u
        sg = _make_segment(0, 1, nodes, site, pts, Y, p)
        dn, _ = _nearest(pts[nodes], sg.curve_world)
        rho = p.thin_part_fill_tube * float(np.median(dn))
        if thin_fill is None:
            thin_fill = local_thin_mask(idx, p.thin_part_fill_fraction * float(depth.max()), depth)
        cand = np.flatnonzero(allowed & thin_fill)
        dc, jc = _nearest(pts[cand], sg.curve_world)
        inside = (dc <= rho) & (jc > 0) & (jc < sg.curve_world.shape[0] - 1)
        new = np.setdiff1d(cand[inside], nodes)
        # a pressed limb is thin along most of its tube: a fill larger than that builds the tube out of the
        # trunk's surface (a carve's crease-filled side)
        ok = new.size <= p.thin_part_fill_max_added * nodes.size
        if ok:
            add.append(new)
        record.append({"pieces": [int(pieces[i].size) for i in mem], "added": int(new.size),
                       "tube_m": rho, "filled": bool(ok)})
    if not add:
        return thin, np.zeros(0, np.int64)
    add = np.concatenate(add)
    return np.union1d(thin, add), add


def _inside_span(nodes, pts, curve, depth, min_depth: float, spacing: float) -> np.ndarray:
    """Mask of ``nodes`` between the first and the last slab (one node spacing of arc length along ``curve``)
    whose deepest node has a body depth of at least ``min_depth``: the end slabs without an inside (a strip
    of surface) are left out."""
    _, j = _nearest(pts[nodes], curve)
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(curve, axis=0), axis=1))] / spacing
    b = np.floor(arc[j]).astype(np.int64)
    deep = np.zeros(b.max() + 1, bool)
    np.logical_or.at(deep, b, depth[nodes] >= min_depth)
    ok = np.flatnonzero(deep)
    if ok.size == 0:
        return np.zeros(nodes.size, bool)
    return (b >= ok[0]) & (b <= ok[-1])


def _thin_parts(idx, pts, Y, W, segid, p: SegmentParams, n, radius_nodes, buffer_hops: int, record: list,
                spacing: float = 1.0, depth=None):
    """Elongated connected pieces of the free nodes' thin part: limbs fused with the trunk along their length.

    Thin nodes are those of :func:`local_thin_mask`, less those within
    ``buffer_hops`` graph hops of a grown chain. Each piece of at least ``max(N0, min_segment_fraction n)`` nodes whose 3-D
    points have a first principal variance fraction >= ``thin_part_linearity``
    and whose voxels lie on average within ``thin_part_max_spread *
    thin_part_radius_m`` of its own 3-D skeleton curve becomes a segment, parameterised by its own Fiedler vector; Type 2 when it
    touches two or more grown chains.
    """
    free = np.flatnonzero(segid < 0)
    if free.size == 0:
        return []
    keep = local_thin_mask(idx, radius_nodes, depth)
    near = segid >= 0
    for _ in range(buffer_hops):  # leave out the grown chains' stubs (shoulder, hip)
        near = near | (W @ near.astype(np.float64) > 0)
    keep &= ~near
    thin = free[keep[free]]
    if thin.size == 0:
        return []
    nc, lab = connected_components(W[thin][:, thin].tocsr())
    if p.thin_part_join_hops > 0 and nc > 1:
        thin = _join_thin_pieces(W, thin, lab, nc, free[~near[free]], p.thin_part_join_hops, p.n0)
        nc, lab = connected_components(W[thin][:, thin].tocsr())
    filled = np.zeros(0, np.int64)
    if p.thin_part_fill_fraction > 0 and nc > 1:
        allowed = np.zeros(n, bool)
        allowed[free[~near[free]]] = True
        fill_rec: list = []
        thin, filled = _fill_collinear_pieces(idx, pts, Y, W, thin, lab, nc, allowed, depth, radius_nodes, p,
                                              fill_rec)
        if fill_rec:
            record.append({"fill": fill_rec, "radius_m": float(radius_nodes * spacing)})
        nc, lab = connected_components(W[thin][:, thin].tocsr())
    min_size = max(p.n0, p.min_segment_fraction * n)
    out = []
    max_spread = p.thin_part_max_spread * radius_nodes * spacing

    def piece_test(nodes, t, rec):
        if depth is not None:
            # a limb has an inside; a strip of the trunk's surface (between a quadruped's legs) does not
            rec["depth90"] = d90 = float(np.percentile(depth[nodes], 90))
            if d90 < p.thin_part_min_depth:
                return False
        x = idx[nodes].astype(np.float64)
        s = np.linalg.svd(x - x.mean(axis=0), compute_uv=False) ** 2
        rec["linearity"] = lin = float(s[0] / max(s.sum(), 1e-12))
        if lin < p.thin_part_linearity:
            return False
        if t is None:
            sub = W[nodes][:, nodes].tocsr()
            try:
                y, _, _ = laplacian_eigenmap(sub, 1, p)
            except EigenbodyError:
                return False
            t = y[:, 0] * np.sqrt(nodes.size)
        # one limb lies close to its own skeleton curve; two limbs in contact (a hand on a
        # thigh) make a branched piece whose curve follows one branch only
        site_tmp = np.full(n, np.nan)
        site_tmp[nodes] = t
        rec["spread"] = spread = float(_make_segment(0, 1, nodes, site_tmp, pts, Y, p).mean_thickness_m)
        return t if spread <= max_spread else False

    def keep(nodes, t):
        if p.thin_part_tube > 0:
            site_tmp = np.full(n, np.nan)
            site_tmp[nodes] = t
            sg = _make_segment(0, 1, nodes, site_tmp, pts, Y, p)
            dist, _ = _nearest(pts[sg.nodes], sg.curve_world)
            m = dist <= p.thin_part_tube * np.median(dist)
            nodes, t = sg.nodes[m], sg.site_t[m]
            # the largest connected piece of what is kept
            nc2, lab2 = connected_components(W[nodes][:, nodes].tocsr())
            nodes, t = nodes[lab2 == 0], t[lab2 == 0]
            if filled.size and depth is not None and np.isin(nodes, filled).any():
                # a filled tube ends where it has no inside (a strip of the hip's skin past the elbow)
                m = _inside_span(nodes, pts, sg.curve_world, depth, p.thin_part_fill_end_depth, spacing)
                nodes, t = nodes[m], t[m]
                nc2, lab2 = connected_components(W[nodes][:, nodes].tocsr())
                nodes, t = nodes[lab2 == 0], t[lab2 == 0]
        touching = np.unique(segid[W[nodes].indices])
        touching = touching[touching >= 0]
        out.append((nodes, t - t.min(), 2 if touching.size >= 2 else 1))

    for c in range(nc):
        nodes = thin[lab == c]
        if nodes.size < min_size:
            break  # components are sorted by size
        rec = {"nodes": int(nodes.size), "kept": False, "radius_m": float(radius_nodes * spacing)}
        record.append(rec)
        t = piece_test(nodes, None, rec)
        if t is not False:
            rec["kept"] = True
            keep(nodes, t)
            continue
        if p.thin_part_neck_conductance > 0 and "linearity" in rec and nodes.size >= 2 * min_size:
            # two limbs joined through a neck of a few voxels (a hand on a thigh): split at the Fiedler sweep cut
            phi, sides = _neck_split(W, nodes, p)
            rec["neck_conductance"] = phi
            if phi <= p.thin_part_neck_conductance:
                rec["neck_sides"] = []
                for side in sides:
                    r2 = {"nodes": int(side.size), "kept": False}
                    rec["neck_sides"].append(r2)
                    if side.size < min_size:
                        continue
                    t2 = piece_test(side, None, r2)
                    if t2 is not False:
                        r2["kept"] = True
                        keep(side, t2)
                continue
        if not p.thin_part_regrow or "spread" not in rec or nodes.size < 2 * min_size:
            continue
        # two limbs in contact: grow chains on the piece's own eigenmap (a tree of 1-D parts)
        sub = W[nodes][:, nodes].tocsr()
        try:
            y, _, _ = laplacian_eigenmap(sub, p.n_dims, p)
        except EigenbodyError:
            continue
        chains, _, _ = grow_chains(y * np.sqrt(nodes.size), p, sub, n_ref=n)
        rec["regrown"] = []
        for ch in chains:
            cn = nodes[ch.nodes]
            r2 = {"nodes": int(cn.size), "kept": False}
            rec["regrown"].append(r2)
            if cn.size < min_size:
                continue
            t2 = piece_test(cn, ch.site_t, r2)
            if t2 is not False:
                r2["kept"] = True
                keep(cn, np.asarray(t2, np.float64))
    return out


def _neck_split(W, nodes, p: SegmentParams):
    """(conductance, (side a, side b)) of the best sweep cut of the piece ``nodes`` along its Fiedler vector.

    The prefixes of the nodes ordered by their Fiedler value are the candidate sides; the conductance of a
    side is the number of graph edges it cuts over the smaller of the two sides' degree sums. A piece made
    of two parts joined through a neck of a few voxels has a cut of a few edges there (conductance ~1e-3).
    """
    sub = W[nodes][:, nodes].tocsr()
    try:
        y, _, _ = laplacian_eigenmap(sub, 1, p)
    except EigenbodyError:
        return np.inf, (nodes, nodes[:0])
    order = np.argsort(y[:, 0], kind="stable")
    pos = np.empty(nodes.size, np.int64)
    pos[order] = np.arange(nodes.size)
    coo = sp.triu(sub, k=1).tocoo()
    lo = np.minimum(pos[coo.row], pos[coo.col])
    hi = np.maximum(pos[coo.row], pos[coo.col])
    # an edge is cut by the prefixes of lengths lo + 1 .. hi
    diff = np.zeros(nodes.size + 1)
    np.add.at(diff, lo + 1, coo.data)
    np.add.at(diff, hi + 1, -coo.data)
    cut = np.cumsum(diff)[1:nodes.size]
    deg = np.asarray(sub.sum(axis=1)).ravel()[order]
    vol = np.cumsum(deg)[: nodes.size - 1]
    phi = cut / np.maximum(np.minimum(vol, deg.sum() - vol), 1e-12)
    k = int(np.argmin(phi))
    return float(phi[k]), (np.sort(nodes[order[: k + 1]]), np.sort(nodes[order[k + 1:]]))


def _strand_free(W, max_degree: int) -> np.ndarray:
    """Mask of the nodes left after peeling, repeatedly, every node with at most ``max_degree`` neighbours left."""
    deg = np.diff(W.indptr).astype(np.int64)
    keep = np.ones(W.shape[0], bool)
    ptr, ind = W.indptr, W.indices
    todo = list(np.flatnonzero(deg <= max_degree))
    while todo:
        i = todo.pop()
        if not keep[i]:
            continue
        keep[i] = False
        for j in ind[ptr[i] : ptr[i + 1]]:
            if keep[j]:
                deg[j] -= 1
                if deg[j] <= max_degree:
                    todo.append(int(j))
    return keep


def _fill_embedding(W, core, Yc, n) -> np.ndarray:
    """(n, d) embedding: ``Yc`` on the core nodes, copied breadth-first from the nearest core node elsewhere."""
    if core.size == n:
        return Yc
    Y = np.zeros((n, Yc.shape[1]))
    Y[core] = Yc
    done = np.zeros(n, bool)
    done[core] = True
    q = deque(int(i) for i in core)
    ptr, ind = W.indptr, W.indices
    while q:
        i = q.popleft()
        for j in ind[ptr[i] : ptr[i + 1]]:
            if not done[j]:
                done[j] = True
                Y[j] = Y[i]
                q.append(int(j))
    return Y


def _end_contacts(W, segid, site, sid, frac):
    """For both ends of segment ``sid``: {other segment id: grid edges} from its end zone (``frac`` of its t range)."""
    nodes = np.flatnonzero(segid == sid)
    t = site[nodes]
    out = []
    rows = np.repeat(np.arange(W.shape[0]), np.diff(W.indptr))
    for zone in (nodes[t <= np.quantile(t, frac)], nodes[t >= np.quantile(t, 1 - frac)]):
        inz = np.zeros(segid.size, bool)
        inz[zone] = True
        m = inz[rows]
        other = segid[W.indices[m]]
        other = other[(other != sid) & (other >= 0)]
        ids, cnt = np.unique(other, return_counts=True)
        out.append(dict(zip(ids.tolist(), cnt.tolist(), strict=True)))
    return out


def _merge_broken_chains(W, segid, site, types, n_grown, frac, apart=()) -> list:
    """Join two grown chains that meet end to end with no other segment there (a limb broken at a bend).

    Chains A and B are merged when an end zone of A touches B only (no other
    segment, the remainder included, shares more than a tenth of its edges)
    and the end zone of B it touches touches A only: a knee bent so sharply that
    growing stopped there and the thigh was grown as a second chain. At a real
    junction (limb and trunk) the remainder touches the ends, so it is never
    merged. The merged chain runs from A's other end to B's other end, Type 1
    when one of those is a free end. Modifies ``segid``, ``site`` and ``types``
    in place; returns the (kept id, merged id) pairs. ``apart``: (node, node)
    pairs whose two chains are never merged (the halves of a split clasp, P).
    """
    merged = []
    while True:
        keep_apart = {frozenset((int(segid[i]), int(segid[j]))) for i, j in apart}
        ends = [_end_contacts(W, segid, site, i, frac) for i in range(len(types))]
        found = None
        for a in range(n_grown):
            for ea in (0, 1):
                ca = ends[a][ea]
                if not ca:
                    continue
                b = max(ca, key=ca.get)
                if b >= n_grown or b == a or ca[b] < 10 or sum(ca.values()) - ca[b] > 0.1 * ca[b]:
                    continue
                if frozenset((a, b)) in keep_apart:
                    continue
                for eb in (0, 1):
                    cb = ends[b][eb]
                    if cb.get(a, 0) >= 10 and sum(cb.values()) - cb[a] <= 0.1 * cb[a]:
                        found = (a, ea, b, eb)
                        break
                if found:
                    break
            if found:
                break
        if found is None:
            return merged
        a, ea, b, eb = found
        _join_chains(segid, site, types, a, ea, b, eb)
        n_grown -= 1
        merged.append((a, b))


def _join_chains(segid, site, types, a, ea, b, eb) -> None:
    """Merge segment ``b`` into ``a``, A's end ``ea`` meeting B's end ``eb``; ids above ``b`` shift down."""
    na, nb = np.flatnonzero(segid == a), np.flatnonzero(segid == b)
    ta, tb = site[na], site[nb]
    ta = ta.max() - ta if ea == 0 else ta - ta.min()  # A's touching end at its largest t
    tb = tb - tb.min() if eb == 0 else tb.max() - tb  # B's touching end at its smallest t
    # free ends: a Type 1 chain's end 0 (site values grow from the free end)
    free_a = types[a] == 1 and ea == 1
    free_b = types[b] == 1 and eb == 1
    t_all = np.r_[ta, ta.max() + tb]
    if free_b and not free_a:
        t_all = t_all.max() - t_all  # the free end first
    site[na], site[nb] = t_all[: na.size], t_all[na.size:]
    segid[nb] = a
    types[a] = 1 if (free_a or free_b) else 2
    segid[segid > b] -= 1
    del types[b]


def _attach_thin_parts(segid, site, types, pts, n_grown, n_thin, frac, min_cos, max_gap) -> list:
    """Join a thin piece to the grown chain of the same limb when it continues that chain's attached end.

    A chain grown from a hand can stop where the upper arm lies against the
    trunk; the thin-part split then finds the upper arm as a piece of its own,
    beyond the buffer. The piece is joined to a Type 1 chain when the centroid
    of one of its end zones lies within ``max_gap`` of the centroid of the
    chain's attached end zone (end 1), the piece's axis is aligned with the
    chain's end direction and the step from the chain's end to the piece's end
    continues that direction (both ``|cos| >= min_cos``; a head chain's neck end
    beside an upper arm fails the second). Returns the (chain id, piece id) pairs
    joined, ids at the time of each join.
    """
    joined = []

    def zones(i):
        nodes = np.flatnonzero(segid == i)
        t = site[nodes]
        return nodes, (nodes[t <= np.quantile(t, frac)], nodes[t >= np.quantile(t, 1 - frac)])

    def axis(x):
        return np.linalg.svd(x - x.mean(axis=0), full_matrices=False)[2][0]

    while True:
        found = None
        for b in range(n_grown, n_grown + n_thin):
            nb, zb = zones(b)
            db = axis(pts[nb])
            for a in range(n_grown):
                if types[a] != 1:
                    continue
                na, za = zones(a)
                ta = site[na]
                end_a = pts[za[1]].mean(axis=0)
                da = axis(pts[na[ta >= np.quantile(ta, 1 - 2 * frac)]])
                gaps = [float(np.linalg.norm(pts[z].mean(axis=0) - end_a)) for z in zb]
                eb = int(np.argmin(gaps))
                step = pts[zb[eb]].mean(axis=0) - end_a
                if (gaps[eb] <= max_gap and abs(float(da @ db)) >= min_cos
                        and abs(float(step @ da)) >= min_cos * max(float(np.linalg.norm(step)), 1e-12)):
                    found = (a, b, eb)
                    break
            if found:
                break
        if found is None:
            return joined
        a, b, eb = found
        _join_chains(segid, site, types, a, 1, b, eb)
        n_thin -= 1
        joined.append((a, b))


def _assign_leftovers(W: sp.csr_matrix, segid: np.ndarray, site: np.ndarray, max_hops: int) -> None:
    """Give unassigned nodes within ``max_hops`` graph hops the segment (and site) of the nearest assigned node.

    A breadth-first search one hop level at a time, in queue order: a node takes
    the first frontier node (in the order a FIFO queue would hold them) that
    reaches it, so ties go exactly as in a node-by-node queue.
    """
    if max_hops <= 0:
        return
    ptr, ind = W.indptr, W.indices
    seen = segid >= 0
    front = np.flatnonzero(seen)
    for _ in range(max_hops):
        if front.size == 0:
            break
        starts = ptr[front]
        lens = ptr[front + 1] - starts
        tot = int(lens.sum())
        if tot == 0:
            break
        pos = np.repeat(starts - (np.cumsum(lens) - lens), lens) + np.arange(tot)
        nb = ind[pos]
        parent = np.repeat(front, lens)
        new = ~seen[nb]
        nb, parent = nb[new], parent[new]
        if nb.size == 0:
            break
        _, first = np.unique(nb, return_index=True)
        first.sort()  # queue order: by first arrival
        nb, parent = nb[first], parent[first]
        seen[nb] = True
        segid[nb] = segid[parent]
        site[nb] = site[parent]
        front = nb


def build_segment(segment_id: int, seg_type: int, nodes: np.ndarray, site_t: np.ndarray,
                  points_world: np.ndarray, embedding: np.ndarray,
                  params: SegmentParams | None = None) -> Segment:
    """Build a :class:`Segment` record (curve, length, thickness, ends) from a node partition.

    The record builder the spline growing uses, for other segmentations (the
    evaluation baselines) that must be seen by ``register`` exactly as the
    method's own.

    Parameters
    ----------
    segment_id : int
    seg_type : int
        1 or 2 (see :class:`Segment`).
    nodes : (m,) int
        Indices of the segment's nodes into ``points_world`` / ``embedding``.
    site_t : (n,) float
        Site value of every node (only ``site_t[nodes]`` is read); the curve
        runs from the smallest to the largest.
    points_world : (n, k) float
        Node positions, metres.
    embedding : (n, d) float
        The nodes' eigenmap coordinates (for ``ends_eig``).
    params : SegmentParams, optional
        Spline knots, smoothing and curve sampling.
    """
    nodes = np.asarray(nodes, np.int64)
    if nodes.ndim != 1 or nodes.size == 0:
        raise EigenbodyError(f"build_segment: nodes must be a non-empty 1-D index array, got shape {nodes.shape}")
    return _make_segment(int(segment_id), int(seg_type), nodes, np.asarray(site_t, np.float64),
                         np.asarray(points_world, np.float64), np.asarray(embedding, np.float64),
                         params or SegmentParams())


def _make_segment(sid, seg_type, nodes, site, pts, Y, p: SegmentParams) -> Segment:
    t = site[nodes].astype(np.float64)
    order = np.argsort(t, kind="stable")
    nodes, t = nodes[order], t[order]
    t = t - t[0]
    V = pts[nodes]
    k = V.shape[1]
    spl = fit_curve(t, V, p.spline_knots, p.smoothing_lam)
    if spl is None or t[-1] <= t[0]:
        ts = np.linspace(t[0], t[-1], p.curve_samples)
        curve = np.repeat(V.mean(axis=0, keepdims=True), p.curve_samples, axis=0)
    else:
        # sampled over the fitted range only: a smoothing spline extrapolates wildly
        ts = np.linspace(*spl.t_range, p.curve_samples)
        curve = spl(ts)
    seg_len = np.linalg.norm(np.diff(curve, axis=0), axis=1)
    length = float(seg_len.sum())
    # thickness: distance of each node to the curve (nearest of densely resampled points)
    dense_t = np.linspace(ts[0], ts[-1], 8 * p.curve_samples)
    dense = spl(dense_t) if spl is not None and t[-1] > t[0] else np.repeat(curve[:1], dense_t.size, axis=0)
    dist, nearest = _nearest(V, dense)
    which = np.clip(np.rint(nearest / 8).astype(int), 0, p.curve_samples - 1)
    thick = np.full(p.curve_samples, np.nan)
    for j in range(p.curve_samples):
        m = which == j
        if np.any(m):
            thick[j] = np.median(dist[m])
    good = np.isfinite(thick)
    if np.any(good) and not np.all(good):
        thick = np.interp(np.arange(p.curve_samples), np.flatnonzero(good), thick[good])
    nq = max(1, nodes.size // 10)
    ends_eig = np.stack([Y[nodes[:nq]].mean(axis=0), Y[nodes[-nq:]].mean(axis=0)])
    return Segment(
        segment_id=int(sid), seg_type=int(seg_type), nodes=nodes.astype(np.int64), site_t=t, curve_world=curve,
        curve_t=ts, length_m=length, thickness_m=thick, mean_thickness_m=float(np.mean(dist)),
        ends_world=np.stack([curve[0], curve[-1]]) if k else curve[:2], ends_eig=ends_eig,
    )


def _nearest(P, Q, chunk=4096):
    """Distance and index of the nearest row of Q for each row of P.

    The squared distance is summed one coordinate at a time (the same sums in
    the same order as ``norm(axis=2)``), without the (m, q, k) temporary.
    """
    d = np.empty(P.shape[0])
    j = np.empty(P.shape[0], np.int64)
    for a in range(0, P.shape[0], chunk):
        Pc = P[a : a + chunk]
        s = np.subtract.outer(Pc[:, 0], Q[:, 0])
        s *= s
        for c in range(1, P.shape[1]):
            e = np.subtract.outer(Pc[:, c], Q[:, c])
            e *= e
            s += e
        np.sqrt(s, out=s)
        jj = np.argmin(s, axis=1)
        j[a : a + chunk] = jj
        d[a : a + chunk] = s[np.arange(s.shape[0]), jj]
    return d, j


def build_end_graph(segments, n_nodes: int, spacing: float, params: SegmentParams | None = None, *,
                    points_world: np.ndarray | None = None) -> EndGraph:
    """The graph of chain ends (paper Section 2.3), measured in 3-D.

    The gap between two ends of different segments is their 3-D distance less
    the two chains' thicknesses there (``thickness_m`` at that end): the
    distance between the end caps' surfaces. Ends with a gap below
    ``max(end_distance_m, end_distance_voxels * spacing)`` are joined (with
    ``reference_body_rule="all"`` ``end_distance_m`` is taken relative to the
    body: ``end_distance_units``), with
    probability ``exp(-(gap / sigma)^2 / 2)``, ``sigma = end_sigma_fraction *
    threshold``. The eigenspace distance (scaled by sqrt(n)) is recorded beside
    it.

    With ``points_world``, a segment that no end-to-end join reaches gets a
    side join (departure N): where one of its end points lies within
    ``side_join_voxels`` spacings plus its end thickness of another segment's
    nodes, and the point of that segment's curve nearest it is within
    ``side_join_end_fraction`` of the curve's length from an end, it is joined
    to that end (gap: the distance to the nearest node less its end thickness;
    ``side_arc_m`` records where along the curve it touches).

    Parameters
    ----------
    segments : sequence of Segment
    n_nodes : int
        Number of nodes (scales the eigenspace distance).
    spacing : float
        Node spacing (metres for voxels).
    params : SegmentParams, optional
    points_world : (n_nodes, k) float64, optional
        Node positions (the frame of the segments' curves); without them no
        side joins are made.

    Returns
    -------
    EndGraph
    """
    p = params or SegmentParams()
    thr = max(end_distance_units(p, spacing, n_nodes, _dims(segments, points_world)), p.end_distance_voxels * spacing)
    sigma = p.end_sigma_fraction * thr
    ends = [(s.segment_id, e) for s in segments for e in (0, 1)]

    def radius(s, e):
        r = s.thickness_m[0 if e == 0 else -1]
        return float(r) if np.isfinite(r) else 0.0

    conns = []
    for a in range(len(ends)):
        for b in range(a + 1, len(ends)):
            sa, ea = ends[a]
            sb, eb = ends[b]
            if sa == sb:
                continue
            A, B = segments[sa], segments[sb]
            dw = float(np.linalg.norm(A.ends_world[ea] - B.ends_world[eb]))
            gap = max(0.0, dw - radius(A, ea) - radius(B, eb))
            if gap >= thr:
                continue
            de = float(np.linalg.norm(A.ends_eig[ea] - B.ends_eig[eb]) * np.sqrt(n_nodes))
            conns.append(EndConnection(ChainEnd(sa, ea), ChainEnd(sb, eb), float(np.exp(-0.5 * (gap / sigma) ** 2)),
                                       dw, de, gap))
    if points_world is not None and p.side_join_voxels > 0:
        conns += _side_joins(segments, conns, np.asarray(points_world, np.float64), n_nodes, spacing, p, thr,
                             sigma, radius)
    conns.sort(key=lambda c: -c.probability)
    return EndGraph(tuple(conns), tuple(s.seg_type == 2 for s in segments))


def end_distance_units(p: SegmentParams, spacing: float, n_nodes: int | None, dims: int | None = 3) -> float:
    """``end_distance_m`` in the points' units.

    The metric rules (``reference_body_rule`` ``"off"`` or ``"coarse"``): ``end_distance_m`` as given (metres;
    for pixels the points' units). With ``"all"`` the body says what a metre is: the reference body at the
    reference spacing (``reference_body_nodes`` nodes of ``reference_voxel_m``), so the threshold is
    ``end_distance_m / (reference_voxel_m * body_relative_spacing)`` node spacings, the same join in any
    units. 3-D voxels only (``dims`` 3); else, or without a node count, as given.
    """
    if p.reference_body_rule != "all" or dims != 3 or not p.reference_voxel_m > 0 or not spacing > 0:
        return float(p.end_distance_m)
    f = body_relative_spacing(p, n_nodes)
    if f is None:
        return float(p.end_distance_m)
    return float(p.end_distance_m / (p.reference_voxel_m * f) * spacing)


def _dims(segments, points_world) -> int | None:
    """The dimension of the nodes' points (3 for voxels, 2 for pixels), or None when nothing says."""
    if points_world is not None:
        return int(np.asarray(points_world).shape[1])
    for s in segments:
        return int(np.asarray(s.curve_world).shape[1])
    return None


def _side_joins(segments, conns, pts, n_nodes, spacing, p: SegmentParams, thr, sigma, radius) -> list:
    """Departure N: join each segment no connection reaches where an end cap touches another segment's side."""
    from scipy.spatial import cKDTree

    joined = {c.a.segment_id for c in conns} | {c.b.segment_id for c in conns}
    trees = {}
    out = []
    for A in segments:
        if A.segment_id in joined or A.nodes.size == 0:
            continue
        best = None
        for ea in (0, 1):
            q = np.asarray(A.ends_world[ea], np.float64)
            for B in segments:
                if B.segment_id == A.segment_id or B.nodes.size == 0:
                    continue
                if B.segment_id not in trees:
                    trees[B.segment_id] = cKDTree(pts[B.nodes])
                dv = float(trees[B.segment_id].query(q)[0])
                gap = max(0.0, dv - radius(A, ea))
                if gap > p.side_join_voxels * spacing or gap >= thr:
                    continue
                c = np.asarray(B.curve_world, np.float64)
                L = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(c, axis=0), axis=1))])
                if len(c) < 2 or not L[-1] > 0:
                    continue
                Lf = np.linspace(0.0, L[-1], 256)
                cf = np.stack([np.interp(Lf, L, c[:, k]) for k in range(c.shape[1])], axis=1)
                arc = float(Lf[int(np.argmin(np.linalg.norm(cf - q, axis=1)))])
                eb = 0 if arc <= L[-1] / 2 else 1
                arc_end = arc if eb == 0 else float(L[-1]) - arc
                if arc_end > p.side_join_end_fraction * L[-1]:
                    continue  # the middle of B: a T-junction (register cuts B there)
                if best is None or gap < best[0]:
                    best = (gap, ea, B, eb, arc_end, dv)
        if best is None:
            continue
        gap, ea, B, eb, arc_end, dv = best
        de = float(np.linalg.norm(A.ends_eig[ea] - B.ends_eig[eb]) * np.sqrt(n_nodes))
        dw = float(np.linalg.norm(A.ends_world[ea] - B.ends_world[eb]))
        out.append(EndConnection(ChainEnd(A.segment_id, ea), ChainEnd(B.segment_id, eb),
                                 float(np.exp(-0.5 * (gap / sigma) ** 2)), dw, de, gap, arc_end))
    return out


def _trim_splitting_chains(W, segid, site, types, n_grown, min_size, max_fraction, step_fraction,
                           touch_fraction) -> list:
    """Give back the attached end of a grown chain that cuts the free nodes (the trunk) in two (departure K).

    A Type 1 chain grown from a limb's tip whose end test did not fire at the
    junction (a heavy subject's thigh runs smoothly into the hip in eigenspace)
    goes on up the side of the trunk; what is left of the trunk then falls
    apart into pieces on either side of it, each of at least ``min_size``
    nodes. A limb never divides the trunk, so such a chain is cut where it
    begins to run along the free nodes: walking from its free end (smallest
    site value) in steps of ``step_fraction`` of its nodes, the first step
    in which at least ``touch_fraction`` of the nodes have a free grid
    neighbour (a limb touches the trunk only at its attached cap; a chain
    lying along the trunk's side touches it all the way). The cut is searched
    only in the attached ``max_fraction`` of the chain (a foot resting on
    something must not cut the leg off). Without such a step the nodes are
    given back from the attached end, step by step, until the chain touches
    one free piece only (at most ``max_fraction`` of them; otherwise the chain
    is left as grown). Modifies ``segid`` and ``site`` in place; returns
    ``(chain id, nodes given back)`` pairs.
    """
    trimmed = []
    ptr, ind = W.indptr, W.indices
    rows = np.repeat(np.arange(W.shape[0]), np.diff(ptr))

    def big_pieces():
        free = np.flatnonzero(segid < 0)
        piece = np.full(segid.size, -1, np.int64)
        if free.size == 0:
            return piece, 0
        nc, lab = connected_components(W[free][:, free].tocsr())
        sizes = np.bincount(lab, minlength=nc)
        piece[free] = np.where(sizes[lab] >= min_size, lab, -1)
        return piece, int(np.sum(sizes >= min_size))

    def touched(nodes, piece):
        nb = piece[W[nodes].indices]
        return np.unique(nb[nb >= 0])

    for c in range(n_grown):
        if types[c] != 1:
            continue
        piece, nbig = big_pieces()
        if nbig < 2:
            break
        nodes = np.flatnonzero(segid == c)
        if touched(nodes, piece).size < 2:
            continue
        order = nodes[np.argsort(site[nodes], kind="stable")]  # free end first
        step = max(1, int(round(step_fraction * nodes.size)))
        # nodes with a free grid neighbour
        has_free = np.zeros(segid.size, bool)
        np.logical_or.at(has_free, rows, segid[ind] < 0)
        k_cut = None
        first = int(np.ceil((1 - max_fraction) * nodes.size))
        for a in range(first - first % step, nodes.size, step):
            if a >= first and np.mean(has_free[order[a : a + step]]) >= touch_fraction:
                k_cut = a
                break
        if k_cut is None:
            # give back from the attached end until the chain touches one free piece
            for k in range(nodes.size - step, first - 1, -step):
                segid[order[k:]] = -1
                if touched(order[:k], big_pieces()[0]).size < 2:
                    k_cut = k
                    break
            segid[order] = c
        if k_cut is None:
            continue
        segid[order[k_cut:]] = -1
        site[order[k_cut:]] = np.nan
        trimmed.append((c, int(nodes.size - k_cut)))
    return trimmed


def _extend_chains(idx, W, segid, site, types, n_grown, depth, p: SegmentParams, frac, only=None) -> list:
    """Continue grown Type 1 chains past their attached end through free nodes as thin as their tube (departure M).

    A chain grown from a hanging arm's hand stops where the upper arm begins to
    lie against the trunk: the contact joins the arm to the trunk in the
    eigenmap, but in the body the upper arm is still a tube of the forearm's
    radius, thinner than the trunk beside it. From the chain's attached end zone
    (``frac`` of its nodes by site value), free grid neighbours are taken layer
    by layer while they are thin at ``extend_thin_factor`` x the end radius (the
    90th percentile of the end zone's body depth) and lie within
    ``extend_tube_factor`` x that radius of the chain's 3-D axis, re-estimated
    each layer from the nodes nearest the front. It stops when no such node is
    left, when a layer holds fewer than ``extend_min_layer_fraction`` of the
    first layers' median (a strip of surface, not a tube), when the axis has
    turned by more than ``extend_max_turn_deg`` or after ``extend_max_length``
    radii; an extension shorter than ``extend_min_length`` radii is given back.
    Where it is given back, it is retried with the trunk's ball
    (``extend_thin_from_body``); with ``extend_retry_longer`` the retry is made
    for a kept continuation too and replaces it when it reaches
    ``extend_retry_min_gain`` radii farther. The added nodes' site values
    continue the chain's, at its own rate along the axis. ``only``: continue that chain alone (departure V).
    Modifies ``segid`` and ``site`` in place; returns ``(chain id, nodes added, length in radii)`` triples.
    """
    X = idx.astype(np.float64)
    dmax = float(depth.max())
    thin_cache: dict = {}
    out = []
    for c, order, sgn in chain_ends(segid, site, types, n_grown, p.extend_type2_chains):
        if only is not None and c != only:
            continue
        end = order[int((1 - frac) * order.size):]
        r = float(np.percentile(depth[end], p.extend_radius_percentile))
        if r > p.extend_max_radius_fraction * dmax:
            continue
        end, win, a, o0 = end_axis(X, order, frac)
        s0 = float(((X[end] - o0) @ a).max())
        # site value per grid unit along the axis near the end (the chain's own t scale)
        sw = (X[win] - o0) @ a
        slope = sgn * float(np.polyfit(sw, site[win], 1)[0]) if np.ptp(sw) > 0 else 0.0
        if not slope > 0:
            slope = float(np.ptp(site[order]) / max(np.ptp((X[order] - o0) @ a), 1e-9))
        # the thin test's ball: the chain's own (a multiple of its end radius), then, where that continuation
        # is too short to keep, the trunk's (a fraction of the body's largest inscribed radius)
        balls = [min(p.extend_thin_factor * r, p.extend_max_thin_fraction * dmax)]
        if p.extend_thin_from_body and p.extend_max_thin_fraction * dmax > balls[0] + 1e-9:
            balls.append(p.extend_max_thin_fraction * dmax)
        best = None
        for R in balls:
            key = round(R, 2)
            if key not in thin_cache:
                thin_cache[key] = local_thin_mask(idx, R, depth)
            taken, length, n_tube = _extend_layers(X, W, segid, order, end, win, a, o0, s0, r, thin_cache[key], p)
            # the trunk's ball is kept for a tube (a limb, pressed into the trunk or not: most of its cross-section
            # thin), not for a strip of the trunk's surface past the shoulder (about a third)
            tube_ok = R == balls[0] or sum(x.size for x in taken) >= p.extend_retry_min_thin_fraction * n_tube
            if not (taken and length >= p.extend_min_length * r and tube_ok):
                continue
            if best is None:
                best = (taken, length)
                if not p.extend_retry_longer:
                    break
            elif length >= best[1] + p.extend_retry_min_gain * r:
                # the chain's own ball stopped where the upper arm presses into the trunk; the trunk's ball
                # follows the tube on
                best = (taken, length)
        if best is None:
            continue
        taken, length = best
        a0 = a
        add = np.concatenate(taken)
        segid[add] = c
        step = slope * np.maximum((X[add] - o0) @ a0 - s0, 0.0) + 1e-9
        site[add] = site[order].max() + step if sgn > 0 else site[order].min() - step
        out.append((c, int(add.size), round(length / max(r, 1e-9), 1)))
    return out


def _extend_layers(X, W, segid, order, end, win, a, o0, s0, r, thin, p: SegmentParams):
    """(layers taken, length along the end axis in node spacings, tube candidates of the layers taken) of one
    continuation of a chain (departure M).

    From the attached end zone ``end``, layer by layer (grid hops), the free
    neighbours of the front that lie within ``extend_tube_factor * r`` of the
    axis (``a`` through ``o0``; re-estimated from the nodes within ``4 r`` of
    the front once they span ``3 r``) and are ``thin`` join; the stops are those
    of :func:`_extend_chains`.
    """
    a0, o = a.copy(), o0
    inset = np.zeros(segid.size, bool)
    inset[order] = True
    taken: list = []
    frontier = end
    recent = win
    length = 0.0
    n_tube = 0
    while frontier.size and length <= p.extend_max_length * r:
        nb = np.unique(W[frontier].indices)
        nb = nb[(segid[nb] < 0) & ~inset[nb]]
        if nb.size == 0:
            break
        d = X[nb] - o
        ax = d @ a
        perp = np.linalg.norm(d - ax[:, None] * a, axis=1)
        nb = nb[(perp <= p.extend_tube_factor * r) & (ax >= -r)]
        n_in_tube = nb.size
        nb = nb[thin[nb]]
        if nb.size == 0:
            break
        if len(taken) >= 3 and nb.size < p.extend_min_layer_fraction * np.median([x.size for x in taken[:3]]):
            break
        n_tube += n_in_tube
        inset[nb] = True
        taken.append(nb)
        frontier = nb
        length = max(length, float(((X[nb] - o0) @ a0).max()) - s0)
        # the axis from the nodes nearest the front (the chain's end and what was taken)
        recent = np.concatenate([recent, nb])
        sr = (X[recent] - o) @ a
        recent = recent[sr >= sr.max() - 4 * r]
        if recent.size >= 10 and np.ptp((X[recent] - o) @ a) >= 3 * r:
            an = np.linalg.svd(X[recent] - X[recent].mean(axis=0), full_matrices=False)[2][0]
            a = an if an @ a >= 0 else -an
            o = X[recent].mean(axis=0)
            if a @ a0 < np.cos(np.radians(p.extend_max_turn_deg)):
                break
    return taken, length, n_tube
