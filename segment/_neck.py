"""A head chain that ran on past its neck into the shoulders is cut back where the body widens (``neck_cut``).

A head's chain runs from the crown down the neck; on a lattice aligned with
the body it stops at the shoulders' top. Off it (walk, subjects 2 and 3, body
shifted 1 cm) it runs 2-3 bins of 5 % on past the neck into the shoulders:
head 0.94 (22 trunk voxels), 0.88 (54). Departure Z does not see it (its
widening is relative to the chain's free half, the head itself, and holds for
too few bins) nor does S (it re-decides only what lies past the chain's end).

The body shows the neck: along the chain (Z's equal-count bins and slab
sections, ``cross_section_profile``), the body's section falls from the head's
to the neck's, at most ``neck_max_ratio`` of the head's largest section on the
chain's free half (heads 0.3-0.5; an arm's upper arm is as thick as its
forearm or thicker, a pressed arm's slab holds the trunk, a thigh is the
thickest part of a leg; the two chains of a fork, the legs, are never cut). Past the narrowest bin of the attached half, the
first bin whose section exceeds ``neck_widen`` x the neck's, of which the
chain holds ``neck_min_cover`` to ``neck_max_cover``, and after which every
bin to the chain's end is as wide (``neck_min_bins`` bins at least), is the
shoulders: the chain gives that bin and the rest of its attached end to the trunk (the largest segment
that was not grown). It runs on the finished chains before S (which then
re-decides the new end by solids), so ``Segmentation.core`` does not see it.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ._chains import grown_type1_chains
from ._fork import find_forks
from ._params import SegmentParams
from ._run_on import cross_section_profile


def cut_necks(idx: np.ndarray, W: sp.csr_matrix, segid: np.ndarray, site: np.ndarray, types, n_grown: int,
              depth: np.ndarray, p: SegmentParams) -> list:
    """Give the shoulders' part of a head chain that ran on past its neck to the trunk.

    Parameters
    ----------
    idx : (n, 3) int
        Grid index of each node (2-D input is left as it is).
    W : (n, n) sparse
        The grid graph of the nodes.
    segid, site : (n,) int64, (n,) float64
        Segment id and site value per node; modified in place (nodes given to the trunk take a trunk
        neighbour's site value).
    types : sequence of int
        Segment type (1 or 2) per segment id.
    n_grown : int
        Ids below this are grown chains; the trunk is the largest of the others.
    depth : (n,) float64
        Body depth per node (node spacings): for the forks (``find_forks``), which are never cut.
    p : SegmentParams
        ``neck_*`` fields and Z's ``runon_step_fraction``, ``runon_slab_half``.

    Returns
    -------
    list of (int, int, float, int)
        (chain id, bin cut at, widening over the neck, nodes given to the trunk) per chain cut.
    """
    if idx.shape[1] != 3 or n_grown >= len(types):
        return []
    sizes = np.bincount(segid[segid >= 0], minlength=len(types))
    trunk = n_grown + int(np.argmax(sizes[n_grown:]))
    X = idx.astype(np.float64)
    n_bins = max(4, int(round(1 / p.runon_step_fraction)))
    old = segid.copy()
    out = []
    # the legs (a fork's two chains) are not necks: a bent leg's free half holds its foot and shin cut
    # obliquely, wider than its thigh (crouch, kneel s3: 51-73 leg nodes a leg would go)
    forks = {c for f in find_forks(X, depth, segid, site, types, n_grown, p)[1] for c in f[:2]}
    for c, order in grown_type1_chains(segid, site, types, n_grown, 4 * n_bins):
        if c in forks:
            continue
        if not np.any(old[W[order[-max(1, order.size // 10):]].indices] == trunk):
            continue  # its attached end does not meet the trunk
        body, own, _, _ = cross_section_profile(X, W, order, n_bins, p.runon_slab_half)
        ref = own[: n_bins // 2].max()
        if ref <= 0:
            continue
        half = n_bins // 2
        k_neck = half + int(np.argmin(body[half:]))
        neck = body[k_neck]
        if not 0 < neck <= p.neck_max_ratio * ref:
            continue
        cover = own / np.maximum(body, 1e-12)
        wide = body > p.neck_widen * neck
        # entering the shoulders: a wide bin the chain shares with the trunk (a pressed or crossing arm's slab
        # holds the trunk, 0.04-0.11 of it); it stays wide to the chain's end, over neck_min_bins bins at
        # least (a head that stops at the shoulders' top has one such bin, its last)
        enter = wide & (cover >= p.neck_min_cover) & (cover <= p.neck_max_cover)
        k = next((k for k in range(k_neck + 1, n_bins - p.neck_min_bins + 1) if enter[k] and wide[k:].all()), None)
        if k is None:
            continue
        give = order[int(k * order.size / n_bins):]
        segid[give] = trunk
        out.append((int(c), k, round(float(body[k] / neck), 2), int(give.size)))
    # nodes given to the trunk take the site value of a trunk neighbour (breadth-first from the trunk)
    moved = (segid == trunk) & (old != trunk)
    have = (segid == trunk) & ~moved
    while moved.any():
        sub = W[np.flatnonzero(moved)].tocoo()
        rows = np.flatnonzero(moved)[sub.row]
        ok = have[sub.col]
        if not ok.any():
            break
        rows, src = rows[ok], sub.col[ok]
        _, first = np.unique(rows, return_index=True)
        site[rows[first]] = site[src[first]]
        moved[rows[first]] = False
        have[rows[first]] = True
    return out
