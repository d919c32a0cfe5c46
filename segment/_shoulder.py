"""A limb chain's attached end trimmed to its own tube (departure U, ``shoulder_trim``).

Growing stops a chain where its eigen-curve's end error rises: at a junction,
one or two layers into the other part. Where those layers lie outside the
limb's tube (a raised arm whose chain ran on over the top of the shoulder:
reach_up, random_subject(2)), the chain's own axis and radius tell them: the
axis and the largest distance from it are measured on the chain a few radii
behind its end zone, and the nodes nearer the end than that stretch and
farther from the axis than that radius plus a margin are given back (made
free, for the remainder), with any node the give-back cuts off from the chain.
Where the chain runs on inside its tube (the subject-2 arms along the
clavicle in the T and A poses) nothing is given back: the shape does not
mark that boundary."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ._chains import grown_type1_chains
from ._params import SegmentParams


def trim_to_tube(idx: np.ndarray, W: sp.csr_matrix, segid: np.ndarray, site: np.ndarray, types,
                 n_grown: int, depth: np.ndarray, p: SegmentParams) -> list:
    """Give back the nodes of each thin grown Type 1 chain's attached end that lie outside its tube.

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
    p : SegmentParams
        ``shoulder_trim_*`` fields.

    Returns
    -------
    list of (int, int)
        (chain id, nodes given back) for every chain that gave some back.
    """
    if idx.shape[1] != 3:
        return []
    X = idx.astype(np.float64)
    dmax = float(depth.max())
    out = []
    for c, order in grown_type1_chains(segid, site, types, n_grown, 20):
        m = order.size
        end = order[int((1 - p.merge_end_fraction) * m):]
        r = float(np.percentile(depth[end], p.extend_radius_percentile))
        if r > p.shoulder_trim_max_radius_fraction * dmax:
            continue
        back = order[int((1 - 2 * p.merge_end_fraction) * m): int((1 - p.merge_end_fraction) * m)]
        e = X[end].mean(axis=0)
        dist = np.linalg.norm(X[order] - e, axis=1)
        # the reference stretch lies behind the end zone (towards the free end), not on the end's cap
        behind = (X[order] - e) @ (e - X[back].mean(axis=0)) < 0
        ref = behind & (dist >= p.shoulder_trim_ref_near * r) & (dist <= p.shoulder_trim_ref_far * r)
        if ref.sum() < 10:
            continue
        cr = X[order[ref]].mean(axis=0)
        a = np.linalg.svd(X[order[ref]] - cr, full_matrices=False)[2][0]
        if (e - cr) @ a < 0:
            a = -a
        d = X[order] - cr
        s = d @ a
        perp = np.linalg.norm(d - s[:, None] * a, axis=1)
        R = float(perp[ref].max())
        if R > p.shoulder_trim_max_tube_ratio * r:
            continue
        zone = (dist < p.shoulder_trim_ref_near * r) & (s > s[ref].max())
        out_tube = zone & (perp > R + p.shoulder_trim_margin)
        if not out_tube.any():
            continue
        keep = order[~out_tube]
        # what the give-back cuts off from the chain goes too
        nc, lab = connected_components(W[keep][:, keep])
        if nc > 1:
            main = np.bincount(lab).argmax()
            keep = keep[lab == main]
        give = np.setdiff1d(order, keep)
        segid[give] = -1
        site[give] = np.nan
        out.append((int(c), int(give.size)))
    return out
