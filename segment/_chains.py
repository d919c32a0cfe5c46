"""Iteration over the grown chains of a partial segmentation (shared by the departures that edit them)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np


def grown_type1_chains(segid: np.ndarray, site: np.ndarray, types, n_grown: int,
                       min_nodes: int) -> Iterator[tuple[int, np.ndarray]]:
    """(chain id, its nodes in ascending site value) of every grown Type 1 chain of ``min_nodes`` or more.

    Parameters
    ----------
    segid : (n,) int
        Segment id per node (-1 free).
    site : (n,) float
        Site value t per node.
    types : sequence of int
        Segment type per segment id (1 or 2).
    n_grown : int
        Ids below this are grown chains (the rest are remainder or thin-part segments).
    min_nodes : int
        Smaller chains are skipped.

    The ids and nodes are read when each chain is reached, so a caller may
    modify ``segid`` and ``site`` of the chains already yielded.
    """
    for c in range(n_grown):
        if types[c] != 1:
            continue
        nodes = np.flatnonzero(segid == c)
        if nodes.size < min_nodes:
            continue
        yield c, nodes[np.argsort(site[nodes], kind="stable")]


def chain_ends(segid, site, types, n_grown: int, type2: bool):
    """(chain id, its nodes in site order towards the end to continue, +1 / -1: site values rise / fall towards
    it) for every grown Type 1 chain of 20 nodes or more (its attached end: the high site values), and with
    ``type2`` both ends of every such Type 2 chain (grown from its middle, either end may be attached). Read when
    each is reached (a Type 2 chain's second end sees its first end's continuation)."""
    for c in range(n_grown):
        if types[c] != 1 and not (type2 and types[c] == 2):
            continue
        for sgn in ((1.0, -1.0) if types[c] == 2 else (1.0,)):
            nodes = np.flatnonzero(segid == c)
            if nodes.size < 20:
                break
            order = nodes[np.argsort(site[nodes], kind="stable")]
            yield c, (order if sgn > 0 else order[::-1]), sgn


def end_axis(X: np.ndarray, order: np.ndarray, frac: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The end zone of a chain and the axis out of it.

    Parameters
    ----------
    X : (n, 3) float64
        Grid indices of all nodes.
    order : (m,) int
        The chain's nodes ordered towards the end measured.
    frac : float
        The end zone is the last ``frac`` of ``order``; the axis is fitted to the last ``2 frac``.

    Returns
    -------
    end, win : int arrays
        The end zone's nodes and the axis window's.
    axis : (3,) float64
        Unit principal axis of the window, pointing out of the end (from the window's first half to the end
        zone).
    centre : (3,) float64
        The end zone's centroid (grid units).
    """
    m = order.size
    end = order[int((1 - frac) * m):]
    back = order[int((1 - 2 * frac) * m): int((1 - frac) * m)]
    win = order[int((1 - 2 * frac) * m):]
    a = np.linalg.svd(X[win] - X[win].mean(axis=0), full_matrices=False)[2][0]
    if (X[end].mean(axis=0) - X[back].mean(axis=0)) @ a < 0:
        a = -a
    return end, win, a, X[end].mean(axis=0)
