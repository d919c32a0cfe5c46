"""A chain continued by departure M trimmed to its own tube without a margin (departure X, ``continued_trim``).

Departure M continues a chain layer by layer through free nodes that are thin and lie within
``extend_tube_factor`` x its end radius of an axis it re-estimates as it goes; departure U then gives back
the end nodes more than ``shoulder_trim_margin`` (one node spacing) outside the tube measured a few radii
behind the end. Where M's tube ran along the side of the shoulder (run, ``random_subject(2)``: the swinging
upper arm's medial side at the shoulder is the trunk's, 25 trunk voxels in the arm chain, 0.922), the
trunk voxels it took lie just outside that tube, within the margin. For the chains M continued (and only
those: a chain as grown has its own end test), U's tube test is run again with ``continued_trim_margin``
(0 by default: every node beyond the tube's largest radius ``R`` near the end goes back to the remainder).
The shape does not tell those trunk voxels from the arm voxels the same test gives back elsewhere (a
continued arm's top where it widens into the shoulder, walk: 10-17 arm voxels an arm): the rule trades a
little trunk purity for limb purity (figures: ``SegmentParams.continued_trim``, docs/segment.md X).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import scipy.sparse as sp

from ._params import SegmentParams
from ._shoulder import trim_to_tube

__all__ = ["trim_continued_chains"]


def trim_continued_chains(idx: np.ndarray, W: sp.csr_matrix, segid: np.ndarray, site: np.ndarray, types,
                          n_grown: int, depth: np.ndarray, continued, p: SegmentParams) -> list:
    """Give back the nodes of each M-continued chain's attached end that lie outside its tube (no margin).

    Parameters
    ----------
    idx : (n, k) int
        Grid index of each node (3-D only; 2-D input is left as it is).
    W : (n, n) sparse
        The grid graph of the nodes.
    segid, site : (n,) int64, (n,) float64
        Segment id and site value per node (-1 / NaN free); modified in place (given-back nodes become free).
    types : sequence of int
        Segment type (1 or 2) per segment id.
    n_grown : int
        Ids below this are grown chains.
    depth : (n,) float
        Body depth of each node (node spacings, 1 at the surface).
    continued : iterable of int
        Ids of the chains departure M continued (``info["extended_chains"]``' first entries).
    p : SegmentParams
        ``continued_trim_margin`` and U's ``shoulder_trim_*`` fields (reference stretch and gates).

    Returns
    -------
    list of (int, int)
        (chain id, nodes given back) for every chain that gave some back.
    """
    keep = {int(c) for c in continued}
    if not keep or idx.shape[1] != 3:
        return []
    # U's test on the continued chains alone: the other ids are hidden from it by a type it skips
    only = [t if i in keep else 0 for i, t in enumerate(types)]
    return trim_to_tube(idx, W, segid, site, only, n_grown, depth,
                        replace(p, shoulder_trim_margin=p.continued_trim_margin))
