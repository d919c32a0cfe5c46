"""Baseline segmentations, registered and scored exactly like the paper's method.

Both produce a :class:`segment.Segmentation` (segments with site values, 3-D
curves, ends and the graph of chain ends), so that :func:`register.register`
takes them unchanged; only the way voxels are cut into chains differs.

``kmeans``
    k-means (k = number of body parts, 6) of the *same* Laplacian eigenmap the
    method uses (scaled so every coordinate has unit mean square). Each
    cluster is a segment; its site value is the projection on the cluster's
    first principal axis in eigenspace.
``geodesic``
    Level sets of the geodesic distance, as in Chu et al. 2003 (Isomap-style
    intrinsic distance) and Reeb-graph skeletonisation: nodes are binned by
    geodesic distance from the node nearest the centroid; the connected
    pieces of each bin are linked to the
    pieces of the next bin they touch; maximal unbranched runs of pieces are
    segments, with the geodesic distance as site value, except that the runs
    that branch again (around the centre: the trunk) are joined into one.
    Self-contact shortcuts
    the geodesic distance, which is the failure the paper's method addresses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components, dijkstra

from capture import EigenbodyError

__all__ = [
    "BaselineParams",
    "BASELINES",
    "kmeans_partition",
    "geodesic_partition",
    "segment_baseline",
    "segmentation_from_partition",
]

#: Names of the baselines, in report order.
BASELINES: tuple[str, ...] = ("kmeans", "geodesic")


@dataclass(frozen=True)
class BaselineParams:
    """Parameters of the baselines.

    Parameters
    ----------
    n_clusters : int
        k of the k-means baseline (the number of parts of the body graph).
    kmeans_init : int
        Restarts of k-means (the best inertia is kept).
    seed : int
        Seed of k-means.
    level_m : float
        Width of the geodesic-distance bins of the geodesic baseline (metres).
    min_segment_fraction : float
        Geodesic segments smaller than this fraction of the nodes are merged
        into the neighbouring segment they share most edges with.
    min_segment_levels : int
        ... and so are segments spanning fewer than this many levels (the
        short pieces between two branchings that are one branching seen at
        two levels, e.g. the two shoulders).
    """

    n_clusters: int = 6
    kmeans_init: int = 4
    seed: int = 0
    level_m: float = 0.04
    min_segment_fraction: float = 0.01
    min_segment_levels: int = 3


# ------------------------------------------------------------------ partitions
def _principal_t(X: np.ndarray) -> np.ndarray:
    c = X - X.mean(axis=0)
    if len(c) < 2:
        return np.zeros(len(X))
    _, _, vt = np.linalg.svd(c, full_matrices=False)
    return c @ vt[0]


def kmeans_partition(embedding: np.ndarray, params: BaselineParams | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
    """k-means of the eigenmap into chains.

    Parameters
    ----------
    embedding : (n, d) float64
        Laplacian eigenmap (``Segmentation.embedding``, ``Y^T Y = I``).

    Returns
    -------
    segment_id : (n,) int64
        Cluster of each node, 0..k-1.
    site_t : (n,) float64
        Position along the cluster's first principal axis (scaled eigenspace).
    """
    from sklearn.cluster import KMeans

    p = params or BaselineParams()
    Y = np.asarray(embedding, np.float64)
    Z = Y * np.sqrt(len(Y))
    k = min(p.n_clusters, len(Z))
    km = KMeans(n_clusters=k, n_init=p.kmeans_init, random_state=p.seed).fit(Z)
    seg = km.labels_.astype(np.int64)
    t = np.full(len(Z), np.nan)
    for s in range(k):
        m = seg == s
        t[m] = _principal_t(Z[m])
    return seg, t


def _distance_graph(W: sp.spmatrix, points_world: np.ndarray) -> sp.csr_matrix:
    W = sp.csr_matrix(W)
    coo = W.tocoo()
    d = np.linalg.norm(points_world[coo.row] - points_world[coo.col], axis=1)
    return sp.csr_matrix((d, (coo.row, coo.col)), shape=W.shape)


def geodesic_partition(W: sp.spmatrix, points_world: np.ndarray,
                       params: BaselineParams | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Chains from level sets of the geodesic distance from the centre (Reeb graph).

    Parameters
    ----------
    W : (n, n) sparse
        Node adjacency (one connected component).
    points_world : (n, 3) float64
        Node positions, metres.

    Returns
    -------
    segment_id : (n,) int64
        Segment of each node (0..m-1).
    site_t : (n,) float64
        Geodesic distance from the root (metres) along the limb chains; the
        position along the principal axis on the core (trunk) chain.
    """
    p = params or BaselineParams()
    pts = np.asarray(points_world, np.float64)
    n = len(pts)
    D = _distance_graph(W, pts)
    # the root is the node nearest the centroid (inside the trunk for most poses): level
    # sets grow up and down the trunk and branch at the shoulders and at the hips
    root = int(np.argmin(np.linalg.norm(pts - pts.mean(axis=0), axis=1)))
    g = dijkstra(D, directed=False, indices=root)
    g[~np.isfinite(g)] = np.nanmax(g[np.isfinite(g)]) if np.isfinite(g).any() else 0.0
    level = np.floor(g / p.level_m).astype(np.int64)

    coo = sp.triu(D, k=1).tocoo()
    same = level[coo.row] == level[coo.col]
    A = sp.csr_matrix((np.ones(int(same.sum())), (coo.row[same], coo.col[same])), shape=(n, n))
    n_pieces, piece = connected_components(A, directed=False)
    piece_level = np.zeros(n_pieces, np.int64)
    piece_level[piece] = level

    # Reeb graph between pieces of adjacent levels
    diff = ~same
    pa, pb = piece[coo.row[diff]], piece[coo.col[diff]]
    R = sp.csr_matrix((np.ones(pa.size), (pa, pb)), shape=(n_pieces, n_pieces))
    R = ((R + R.T) > 0).astype(np.int64).tocsr()
    R.setdiag(0)
    R.eliminate_zeros()

    # chains: a piece continues its parent's chain when it has one parent (piece one
    # level down) and is that parent's only child; otherwise (a branch or a merge) it
    # starts a new chain
    nbrs = [R.indices[R.indptr[a]:R.indptr[a + 1]] for a in range(n_pieces)]
    n_children = np.array([np.count_nonzero(piece_level[nb] == piece_level[a] + 1)
                           for a, nb in enumerate(nbrs)])
    chain = np.full(n_pieces, -1, np.int64)
    next_id = 0
    for a in np.argsort(piece_level, kind="stable"):
        parents = nbrs[a][piece_level[nbrs[a]] == piece_level[a] - 1]
        if parents.size == 1 and n_children[parents[0]] == 1 and chain[parents[0]] >= 0:
            chain[a] = chain[parents[0]]
        else:
            chain[a] = next_id
            next_id += 1
    # chains that branch further (have a child piece in another chain) are the core of
    # the tree: around the root, that is the trunk. They become one chain, with site
    # values along its principal axis; the leaf chains are the limbs and the head.
    site_t = g.copy()
    pc, pd = np.nonzero(sp.triu(R, k=1))
    up = piece_level[pd] > piece_level[pc]
    parent, child = np.where(up, pc, pd), np.where(up, pd, pc)
    core = np.unique(chain[parent][chain[parent] != chain[child]])
    if core.size:
        chain[np.isin(chain, core)] = core[0]
        m = chain[piece] == core[0]
        site_t[m] = _principal_t(pts[m])
    seg = chain[piece]
    seg = _merge_small(seg, D, max(2, int(p.min_segment_fraction * n)), level, p.min_segment_levels)
    return seg, site_t


def _merge_small(seg: np.ndarray, D: sp.spmatrix, min_nodes: int, level: np.ndarray,
                 min_levels: int) -> np.ndarray:
    """Merge segments below ``min_nodes`` nodes or spanning fewer than ``min_levels``
    levels into the neighbour they share most edges with (smallest first)."""
    seg = seg.copy()
    coo = sp.triu(D, k=1).tocoo()
    while True:
        ids, counts = np.unique(seg, return_counts=True)
        if ids.size <= 1:
            break
        span = np.array([np.ptp(level[seg == i]) + 1 for i in ids])
        small = (counts < min_nodes) | (span < min_levels)
        if not small.any():
            break
        order = np.flatnonzero(small)[np.argsort(counts[small], kind="stable")]
        merged = False
        for k in order:
            s = ids[k]
            a, b = seg[coo.row], seg[coo.col]
            touching = np.r_[b[(a == s) & (b != s)], a[(b == s) & (a != s)]]
            if touching.size:
                vals, cnt = np.unique(touching, return_counts=True)
                seg[seg == s] = vals[np.argmax(cnt)]
                merged = True
                break
        if not merged:
            break
    _, seg = np.unique(seg, return_inverse=True)
    return seg.astype(np.int64)


def segment_baseline(method: str, segmentation, params: BaselineParams | None = None,
                     segment_params=None):
    """A baseline :class:`segment.Segmentation` on the nodes (and eigenmap) of ``segmentation``.

    Parameters
    ----------
    method : {"kmeans", "geodesic"}
    segmentation : segment.Segmentation
        The method's own segmentation of the frame: its nodes, positions and
        eigenmap are reused, so every method sees the same voxels (k-means
        re-solves the eigenmap of the whole graph when the method cut contact
        edges before embedding, so that it stays the paper's eigenmap).
    params : BaselineParams, optional
    segment_params : segment.SegmentParams, optional
        For the graph, the curve fitting and the end graph (as the method uses).
    """
    import segment

    p = params or BaselineParams()
    sp_ = segment_params or segment.SegmentParams()
    if method == "kmeans":
        Y = segmentation.embedding
        if segmentation.info.get("contact_edges", 0):
            # the method re-embedded a graph with its contact edges cut; the baseline stays
            # k-means of the paper's eigenmap, of the whole neighbourhood graph
            W = segment.build_graph(segmentation.node_index, sp_.connectivity, sp_.weights,
                                    _spacing(segmentation.node_index, segmentation.points_world))
            Y = segment.laplacian_eigenmap(W, Y.shape[1], sp_)[0]
        seg_id, t = kmeans_partition(Y, p)
    elif method == "geodesic":
        W = segment.build_graph(segmentation.node_index, sp_.connectivity, "unit")
        seg_id, t = geodesic_partition(W, segmentation.points_world, p)
    else:
        raise EigenbodyError(f"baseline: expected one of {', '.join(BASELINES)}, got {method!r}")
    return segmentation_from_partition(segmentation, seg_id, t, sp_, f"{method} baseline")


def _spacing(node_index: np.ndarray, points_world: np.ndarray) -> float:
    """Node spacing (metres) from the grid indices and positions of the nodes."""
    ext_i = np.ptp(node_index, axis=0).astype(float)
    ext_p = np.ptp(points_world, axis=0)
    ok = ext_i > 0
    return float(np.median(ext_p[ok] / ext_i[ok])) if ok.any() else 1.0


def segmentation_from_partition(segmentation, segment_id: np.ndarray, site_t: np.ndarray,
                                segment_params, message: str):
    """A :class:`segment.Segmentation` of the same nodes cut by ``segment_id``.

    Segment records (curve, length, thickness, ends) and the end graph are
    built by the segment stage's own code, so that a baseline differs from
    the method only in the partition. Every baseline segment is Type 1 (the
    baselines have no notion of a loop-back).

    Parameters
    ----------
    segmentation : segment.Segmentation
        Gives the nodes, positions, eigenmap.
    segment_id : (n,) int64
        Segment of each node (-1 = unassigned).
    site_t : (n,) float64
        Position of each node along its segment.
    """
    import segment

    # The record builder is segment's private helper (segment exposes build_end_graph but
    # not yet the per-segment builder); using it keeps curve and thickness definitions
    # identical to the method's.
    from segment import build_segment

    seg_id = np.asarray(segment_id, np.int64).copy()
    ids = [i for i in np.unique(seg_id) if i >= 0]
    remap = {old: new for new, old in enumerate(ids)}
    seg_id = np.array([remap.get(int(i), -1) for i in seg_id], np.int64)
    site = np.asarray(site_t, np.float64).copy()
    pts = segmentation.points_world
    Y = segmentation.embedding
    segments = tuple(
        build_segment(i, 1, np.flatnonzero(seg_id == i), site, pts, Y, segment_params)
        for i in range(len(ids))
    )
    for sg in segments:
        site[sg.nodes] = sg.site_t
    end_graph = segment.build_end_graph(segments, len(seg_id),
                                        _spacing(segmentation.node_index, pts), segment_params)
    return segment.Segmentation(
        ok=bool(segments),
        message=f"{message}: {len(segments)} segment(s) from {len(seg_id)} nodes",
        node_index=segmentation.node_index,
        points_world=pts,
        embedding=Y,
        eigenvalues=segmentation.eigenvalues,
        segment_id=seg_id,
        site_t=site,
        segments=segments,
        end_graph=end_graph,
        dropped_components=segmentation.dropped_components,
        info={"baseline": message},
    )
