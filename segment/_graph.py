"""The neighbourhood graph of grid nodes, built from index offsets."""

from __future__ import annotations

import itertools

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components as _cc

from capture import EigenbodyError

__all__ = ["build_graph", "connected_components", "neighbour_offsets", "contact_edges", "drop_edges"]

_ORDER = {2: {4: 1, 8: 2}, 3: {6: 1, 18: 2, 26: 3}}


def neighbour_offsets(k: int, connectivity: int) -> np.ndarray:
    """Half of the neighbour offsets of a k-D grid (one of each +-pair).

    Parameters
    ----------
    k : int
        Grid dimension, 2 or 3.
    connectivity : int
        4 or 8 in 2-D; 6, 18 or 26 in 3-D.

    Returns
    -------
    (m, k) int64
        Offsets with at most ``order`` non-zero entries whose first non-zero
        entry is positive; ``2 m == connectivity``.
    """
    if k not in _ORDER or connectivity not in _ORDER[k]:
        raise EigenbodyError(
            f"connectivity: expected one of {sorted(_ORDER.get(k, {}))} for {k}-D nodes, got {connectivity}"
        )
    order = _ORDER[k][connectivity]
    out = []
    for off in itertools.product((-1, 0, 1), repeat=k):
        nz = np.flatnonzero(off)
        if 0 < len(nz) <= order and off[nz[0]] > 0:
            out.append(off)
    return np.asarray(out, dtype=np.int64)


def build_graph(
    node_index: np.ndarray,
    connectivity: int = 26,
    weights: str = "unit",
    spacing: float | np.ndarray = 1.0,
) -> sp.csr_matrix:
    """Adjacency matrix of grid nodes: W_ij > 0 when nodes i and j are grid neighbours.

    Nodes are hashed by ravelling their (shifted) indices into one int64 key;
    neighbours are found by adding each offset's key and ``searchsorted`` in
    the sorted keys (no k-d tree).

    Parameters
    ----------
    node_index : (n, k) int
        Grid index of each node, k = 2 (pixels) or 3 (voxels); rows must be unique.
    connectivity : int
        6, 18 or 26 (3-D); 4 or 8 (2-D).
    weights : {"unit", "distance"}
        ``"unit"``: W_ij = 1. ``"distance"``: W_ij = 1 / (distance between
        the node centres in units of the smallest spacing), so face neighbours
        weigh 1, edge neighbours 1/sqrt(2), corner neighbours 1/sqrt(3).
    spacing : float or (k,) float
        Grid spacing per axis (only used by ``"distance"``).

    Returns
    -------
    scipy.sparse.csr_matrix (n, n) float64
        Symmetric, zero diagonal.
    """
    idx = np.asarray(node_index)
    if idx.ndim != 2 or idx.shape[1] not in (2, 3):
        raise EigenbodyError(f"node_index: expected an (n, 2) or (n, 3) integer array, got shape {idx.shape}")
    if idx.size and not np.issubdtype(idx.dtype, np.integer):
        raise EigenbodyError(f"node_index: expected integer grid indices, got dtype {idx.dtype}")
    if weights not in ("unit", "distance"):
        raise EigenbodyError(f"weights: expected 'unit' or 'distance', got {weights!r}")
    n, k = idx.shape
    offsets = neighbour_offsets(k, connectivity)
    if n == 0:
        return sp.csr_matrix((0, 0))
    idx = idx.astype(np.int64)
    shifted = idx - idx.min(axis=0) + 1  # one cell of padding: offsets never wrap
    dims = shifted.max(axis=0) + 2
    if np.prod(dims.astype(np.float64)) >= 2.0**62:
        raise EigenbodyError(f"node_index: grid extent {tuple(dims)} is too large to hash")
    keys = np.ravel_multi_index(shifted.T, tuple(dims))
    order = np.argsort(keys, kind="stable")
    skeys = keys[order]
    if n > 1 and np.any(skeys[1:] == skeys[:-1]):
        raise EigenbodyError("node_index: rows must be unique (found a repeated grid index)")
    strides = np.array([int(np.prod(dims[i + 1 :])) for i in range(k)], dtype=np.int64)
    sp_axis = np.broadcast_to(np.asarray(spacing, dtype=np.float64), (k,))
    rows, cols, vals = [], [], []
    for off in offsets:
        target = keys + int(off @ strides)
        pos = np.searchsorted(skeys, target)
        pos[pos == n] = n - 1
        hit = skeys[pos] == target
        i = np.flatnonzero(hit)
        j = order[pos[hit]]
        rows.append(i)
        cols.append(j)
        if weights == "unit":
            w = 1.0
        else:
            w = sp_axis.min() / float(np.linalg.norm(off * sp_axis))
        vals.append(np.full(i.size, w))
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    v = np.concatenate(vals)
    W = sp.coo_matrix((np.r_[v, v], (np.r_[r, c], np.r_[c, r])), shape=(n, n)).tocsr()
    W.sort_indices()
    return W


def connected_components(W: sp.spmatrix) -> tuple[int, np.ndarray]:
    """Connected components of a graph, numbered by decreasing size.

    Parameters
    ----------
    W : (n, n) sparse
        Symmetric adjacency.

    Returns
    -------
    n_components : int
    labels : (n,) int64
        Component of each node; 0 is the largest (ties: the one holding the
        lowest node index).
    """
    n = W.shape[0]
    if n == 0:
        return 0, np.zeros(0, np.int64)
    ncomp, lab = _cc(W, directed=False)
    sizes = np.bincount(lab, minlength=ncomp)
    first = np.full(ncomp, n, np.int64)
    np.minimum.at(first, lab, np.arange(n))
    rank = np.lexsort((first, -sizes))
    remap = np.empty(ncomp, np.int64)
    remap[rank] = np.arange(ncomp)
    return int(ncomp), remap[lab].astype(np.int64)


def contact_edges(W: sp.csr_matrix, Z: np.ndarray, ratio: float, grow_ratio: float = 0.0,
                  grow_hops: int = 0) -> np.ndarray:
    """Mask of the stored entries of ``W`` that join two touching surfaces rather than one body.

    An edge (i, j) is a *contact* when its eigenspace length ``|Z_i - Z_j|``
    exceeds ``ratio`` times the larger of the two nodes' local gradients ``g``
    (``g_i``: the median eigenspace length of the edges at i). Inside a part and
    across a junction neighbouring nodes change smoothly (measured at most 2.9
    times the local gradient on synth bodies at 2 cm), while a hand touching a
    hip joins nodes far apart in eigenspace through a few edges (5.5-7.4).

    Parameters
    ----------
    W : (n, n) sparse csr
        The grid graph (symmetric).
    Z : (n, d) float
        Eigenspace coordinates of the nodes.
    ratio : float
        Threshold on the edge length over the local gradient.
    grow_ratio, grow_hops : float, int
        When both > 0 and some contact is found, the edges whose two nodes lie
        within ``grow_hops`` grid hops of a contact edge's nodes and whose ratio
        exceeds ``grow_ratio`` are contacts too (a hand lying against a hip over
        many voxels: the strongest edges pass ``ratio``, their neighbours less).

    Returns
    -------
    (W.nnz,) bool
        True at the contact entries of ``W.data`` (in W's storage order; symmetric).
    """
    n = W.shape[0]
    rows = np.repeat(np.arange(n), np.diff(W.indptr))
    cols = W.indices
    dz = np.linalg.norm(Z[rows] - Z[cols], axis=1)
    order = np.lexsort((dz, rows))
    counts = np.diff(W.indptr)
    mid = W.indptr[:-1] + counts // 2
    g = np.zeros(n)
    has = counts > 0
    g[has] = dz[order][mid[has]]
    scale = np.maximum(g[rows], g[cols])
    r = dz / np.maximum(scale, 1e-300)
    mask = r > ratio
    if grow_ratio > 0 and grow_hops > 0 and mask.any():
        near = np.zeros(n, bool)
        near[rows[mask]] = True
        near[cols[mask]] = True
        for _ in range(grow_hops):
            near |= W @ near.astype(np.float64) > 0
        mask |= (r > grow_ratio) & near[rows] & near[cols]
    return mask


def drop_edges(W: sp.csr_matrix, mask: np.ndarray) -> sp.csr_matrix:
    """A copy of ``W`` without the stored entries where ``mask`` is True."""
    A = W.copy()
    A.data = np.where(mask, 0.0, A.data)
    A.eliminate_zeros()
    return A
