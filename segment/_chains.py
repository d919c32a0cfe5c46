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
