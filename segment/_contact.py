"""Two limbs touching at their tips (departure P): a chain grown over both is split into its two limbs.

When two hands are clasped (or a hand holds the other wrist), the two arms
form one loop in the voxel graph: shoulder - arm - hands - arm - shoulder. The
node of largest norm in eigenspace is at the clasp, and both forearms leave it
in nearly the same eigenspace direction (the arms' symmetric mode dominates
there), so spline growing takes both forearms as *one* Type 1 chain, half of
each arm (purity 0.50 on exact voxels and on carves). Across the chain's axis
its attached end is two tubes (exact voxels) or, on a visual hull that fills
the V between the forearms, one plate much wider than thick. Such a chain is
cut in two (two tubes by the sign of the chain's own Fiedler vector, the
path from one limb's attached end through the contact to the other's; a
plate along its midline) into two Type 1 chains whose free ends meet at the
contact; departure I (chains broken at a bend) is told not to join them again.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import scipy.sparse as sp

from capture import EigenbodyError

from ._eigen import laplacian_eigenmap
from ._graph import connected_components

__all__: list[str] = []


def _width_axis(P: np.ndarray, t: np.ndarray, end_fraction: float):
    """(width direction, flatness at the attached end, width ratio attached/free) of a chain's points.

    The end zones (the ``end_fraction`` of the nodes of largest and smallest
    site value) are projected on the plane normal to the chain's first
    principal axis; their principal spreads there ``w1 >= w2`` give the
    flatness ``w1 / w2`` of the attached zone, the ratio of its ``w1`` to the
    free zone's, and its width direction (that of ``w1``).
    """
    a = np.linalg.svd(P - P.mean(axis=0), full_matrices=False)[2][0]
    out = []
    for zone in (t >= np.quantile(t, 1 - end_fraction), t <= np.quantile(t, end_fraction)):
        Q = P[zone] - P[zone].mean(axis=0)
        Q = Q - np.outer(Q @ a, a)
        _, sv, vt = np.linalg.svd(Q, full_matrices=False)
        out.append((sv / np.sqrt(max(len(Q), 1)), vt[0]))
    (s_att, b), (s_free, _) = out
    return b, float(s_att[0] / max(s_att[1], 1e-12)), float(s_att[0] / max(s_free[0], 1e-12))


def _two_pieces(W: sp.csr_matrix, nodes: np.ndarray, t: np.ndarray, end_fraction: float, min_share: float) -> bool:
    """Whether the attached end zone's two largest connected pieces each hold ``min_share`` of it."""
    k = max(2, int(round(end_fraction * nodes.size)))
    zone = np.argsort(t)[-k:]
    nc, lab = connected_components(W[nodes[zone]][:, nodes[zone]].tocsr())
    return nc >= 2 and np.bincount(lab, minlength=nc)[1] >= min_share * k


def _fiedler_sides(Wc: sp.csr_matrix, params) -> np.ndarray | None:
    """0/1 side per node of the chain's subgraph ``Wc``: the sign of its own Fiedler vector (None: no solve).

    Two limbs joined at their tips are a path from one limb's attached end
    through the contact to the other's; the first non-constant eigenvector runs
    along that path and changes sign near the contact.
    """
    try:
        y, _, _ = laplacian_eigenmap(Wc, 1, params)
    except EigenbodyError:
        return None
    return (y[:, 0] > 0).astype(np.int64)


def _midline_sides(P: np.ndarray, t: np.ndarray, b: np.ndarray) -> np.ndarray:
    """0/1 side per node: the sign of ``(x - midline(t)) . b``, the midline the centroids of 12 bins of t.

    A plate (the V between two forearms filled by a visual hull) has no seam to
    follow, and its own Fiedler vector runs along its length; its two limbs lie
    on either side of its midline, across its width direction ``b``.
    """
    m = t.size
    bins = np.empty(m, np.int64)
    bins[np.argsort(t)] = np.minimum(np.arange(m) * 12 // m, 11)
    cent = np.stack([P[bins == k].mean(axis=0) if np.any(bins == k) else P.mean(axis=0) for k in range(12)])
    return ((P - cent[bins]) @ b > 0).astype(np.int64)


def _connected_sides(Wc: sp.csr_matrix, side: np.ndarray) -> np.ndarray | None:
    """``side`` with each side one connected piece: nodes of its smaller pieces join the other side where they
    touch it (breadth-first); None when a side is empty or a node is left over."""
    side = side.copy()
    for s in (0, 1):
        idx = np.flatnonzero(side == s)
        if idx.size == 0:
            return None
        nc, lab = connected_components(Wc[idx][:, idx].tocsr())
        side[idx[lab != 0]] = -1
    q: deque = deque(np.flatnonzero(side >= 0).tolist())
    while q:
        i = q.popleft()
        for j in Wc.indices[Wc.indptr[i]:Wc.indptr[i + 1]]:
            if side[j] < 0:
                side[j] = side[i]
                q.append(j)
    return None if np.any(side < 0) else side


def split_clasped_chains(W: sp.csr_matrix, pts: np.ndarray, segid: np.ndarray, site: np.ndarray, types: list,
                         n_grown: int, params) -> list:
    """Split every grown Type 1 chain that is two limbs joined at their tips (clasped hands) into its two limbs.

    A chain is two limbs when its attached end zone (``end_fraction`` of its
    nodes of largest site value) is two separate tubes (its two largest
    connected pieces each hold ``min_share`` of it: voxels of the body itself),
    or one plate (a visual hull fills the V between the forearms): projected on
    the plane normal to the chain's axis, the zone is at least ``min_flatness``
    times wider than thick and ``min_widening`` times wider than the free end
    zone (a V opening from the contact). Two tubes are cut apart by the sign of
    the chain's own Fiedler vector, a plate along its midline (the centroids
    of its nodes in 12 bins of site value) across its width; each side is
    then made one connected piece.

    Parameters
    ----------
    W : (n, n) sparse csr
        The grid graph.
    pts : (n, 3) float64
        Node positions (world, metres).
    segid : (n,) int64
        Segment id per node (-1 free); modified in place.
    site : (n,) float64
        Site values; a Type 1 chain's grow from its free end. Kept as they are.
    types : list of int
        Segment type per id (1 or 2); modified in place (new halves appended).
    n_grown : int
        The grown chains are ids ``0 .. n_grown - 1``.
    params : SegmentParams
        ``clasp_end_fraction`` (``end_fraction``), ``clasp_min_share``
        (``min_share``), ``clasp_min_flatness`` (``min_flatness``),
        ``clasp_min_widening`` (``min_widening``); the eigen-solver settings
        for the Fiedler vector.

    Returns
    -------
    list of dict
        One per split: ``chain``, ``new`` (the second half's id, ``len(types)``
        onwards), ``nodes`` (sizes of the halves), ``test`` ("pieces" or
        "plate"), ``flatness``, ``widening``, and ``pair`` (the free-end node of
        each half, to tell the halves apart after later id changes).
    """
    end_fraction, min_share = params.clasp_end_fraction, params.clasp_min_share
    out = []
    for cid in range(n_grown):
        if types[cid] != 1:
            continue
        nodes = np.flatnonzero(segid == cid)
        if nodes.size < 8:
            continue
        t = site[nodes]
        P = pts[nodes]
        b, flat, widen = _width_axis(P, t, end_fraction)
        if _two_pieces(W, nodes, t, end_fraction, min_share):
            test = "pieces"
        elif flat >= params.clasp_min_flatness and widen >= params.clasp_min_widening:
            test = "plate"
        else:
            continue
        Wc = W[nodes][:, nodes].tocsr()
        side = _fiedler_sides(Wc, params) if test == "pieces" else _midline_sides(P, t, b)
        side = None if side is None else _connected_sides(Wc, side)
        if side is None:
            continue
        new_id = len(types)
        segid[nodes[side == 1]] = new_id
        types.append(1)
        out.append({"chain": cid, "new": new_id, "nodes": (int(np.sum(side == 0)), int(np.sum(side == 1))),
                    "test": test, "flatness": flat, "widening": widen,
                    "pair": tuple(int(nodes[side == k][np.argmin(t[side == k])]) for k in (0, 1))})
    return out


def cut_contacts(W: sp.csr_matrix, Y: np.ndarray, lam: np.ndarray, params, grow_ratio: float):
    """Cut the grid edges between touching surfaces and re-embed, pass by pass (departure G).

    Each pass cuts the edges :func:`segment._graph.contact_edges` finds in the
    current embedding (with the neighbourhood rule when ``grow_ratio`` > 0)
    and re-embeds the cut graph, until none is found, ``contact_max_passes``
    passes are made, a cut would split the graph or the eigen solve fails.

    Parameters
    ----------
    W : (n, n) sparse csr
        The grid graph of the nodes being embedded.
    Y : (n, d) float64
        Its eigenmap (unit columns); ``lam`` (d,) its eigenvalues.
    params : SegmentParams
        ``n_dims``, ``contact_edge_ratio``, ``contact_grow_hops``, ``contact_max_passes`` and the solver's.
    grow_ratio : float
        The neighbourhood rule's ratio (0: off).

    Returns
    -------
    W_cut : (n, n) sparse csr
    Y_cut : (n, d) float64
    lam_cut : (d,) float64
    pairs : (k, 2) int64
        The cut edges' node pairs (i < j), all passes.
    """
    from ._graph import contact_edges, drop_edges

    n = W.shape[0]
    pairs = []
    for _ in range(params.contact_max_passes):
        Z = Y * np.sqrt(n)
        cmask = contact_edges(W, Z, params.contact_edge_ratio, grow_ratio, params.contact_grow_hops)
        if not cmask.any():
            break
        W_try = drop_edges(W, cmask)
        if connected_components(W_try)[0] > 1:
            break
        try:
            Y2, lam2, _ = laplacian_eigenmap(W_try, params.n_dims, params)
        except EigenbodyError:
            break
        rows = np.repeat(np.arange(n), np.diff(W.indptr))[cmask]
        cols = W.indices[cmask]
        pairs.append(np.stack([rows, cols], axis=1)[rows < cols])
        W, Y, lam = W_try, Y2, lam2
    return W, Y, lam, (np.concatenate(pairs) if pairs else np.zeros((0, 2), np.int64))


def chains_across_contacts(chains, pairs: np.ndarray, n: int) -> list:
    """Indices of the grown chains that hold both nodes of some cut contact edge.

    A chain grown from a hand resting on the hip that runs on into the hip
    through the edges left beside the cut ones holds both sides of the
    contact: the cut was narrower than the contact (walk, random_subject(3):
    3 of its 4 cut edges lie inside the hand + hip chain ``1:0.57(143)``; on
    the other 79 synth cases and 82 of the standard suite's 86 carves no chain
    holds a cut edge).

    Parameters
    ----------
    chains : sequence of Chain
        Grown chains (``nodes``: indices into the embedded graph).
    pairs : (k, 2) int
        Cut edges' node pairs, as :func:`cut_contacts` returns them.
    n : int
        Number of nodes of the embedded graph.
    """
    out = []
    for k, c in enumerate(chains):
        mine = np.zeros(n, bool)
        mine[c.nodes] = True
        if pairs.size and np.any(mine[pairs[:, 0]] & mine[pairs[:, 1]]):
            out.append(k)
    return out


def chains_split_by(chains, which, W_cut: sp.csr_matrix, min_nodes: int) -> list:
    """Those of ``chains[which]`` that ``W_cut`` (a wider contact cut) divides into two pieces of at least
    ``min_nodes`` nodes each: two parts glued by the contact, not one limb that a cut edge merely touches.

    Measured at 2 cm: walk, random_subject(3), the hand + hip chain (143 nodes) falls into 82 + 61 under
    the neighbourhood cut; the carves' leg chain of stand s4 (2497) and hand_on_knee s4's chain (160), which
    also hold a cut edge, stay whole (the neighbourhood cut there lowers stand s4's label accuracy by 1.1
    points).
    """
    out = []
    for k in which:
        nodes = chains[k].nodes
        nc, lab = connected_components(W_cut[nodes][:, nodes].tocsr())
        if nc >= 2 and np.sort(np.bincount(lab))[-2] >= min_nodes:
            out.append(k)
    return out
