"""Fork chains: two limb chains side by side (the legs) continued past the crotch into their own solid.

The leg chains stop where the eigen-junction is, at the crotch; a body's legs
go on up beside the pelvis to the hip joints (the thigh's solid is deeper
there than the pelvis's). A chain is continued through the free nodes that
its own tube explains: within the tube (radius and axis from the chain's
attached half) and no deeper in the body than the tube's depth allows. Only
*fork* chains are continued: at the neck and the shoulders the trunk is no
deeper than the limb's tube either, and continuing the head and arms the
same way takes the trunk's neck and shoulder top (docs/segment.md, H).
"""

from __future__ import annotations

import itertools

import numpy as np
import scipy.sparse as sp

from ._chains import grown_type1_chains
from ._params import SegmentParams


def _tube(X: np.ndarray, depth: np.ndarray, order: np.ndarray, axis_fraction: float, end_fraction: float) -> dict:
    """The 3-D tube of a chain's attached part.

    ``order``: the chain's nodes sorted by site value (free end first). The
    axis is the first principal axis of the last ``axis_fraction`` of them,
    pointing towards the attached end; the radius ``R`` the median of
    (distance from the axis + body depth) over them (on a cylinder each voxel
    has depth ``R - perp``); ``excess`` the body depth over that tube depth.
    """
    m = order.size
    win = order[int((1 - axis_fraction) * m):]
    end = order[int((1 - end_fraction) * m):]
    first = order[: max(1, int(end_fraction * m))]
    c = X[win].mean(axis=0)
    a = np.linalg.svd(X[win] - c, full_matrices=False)[2][0]
    if (X[end].mean(axis=0) - X[first].mean(axis=0)) @ a < 0:
        a = -a

    def along_perp(v):
        d = X[v] - c
        s = d @ a
        return s, np.linalg.norm(d - s[:, None] * a, axis=1)

    sw, pw = along_perp(win)
    radius = float(np.median(pw + depth[win]))
    _, pe = along_perp(end)
    return {
        "order": order, "win": win, "end": end, "centre": c, "axis": a, "radius": radius,
        "end_point": X[end].mean(axis=0), "s_end": float(((X[order] - c) @ a).max()),
        "end_excess": depth[end] - np.maximum(radius - pe, 0.0), "along_perp": along_perp,
    }


def find_forks(X, depth, segid, site, types, n_grown, p: SegmentParams) -> tuple[dict, list]:
    """Pairs of grown Type 1 chains that form a fork (two limbs of one thickness side by side).

    A pair is a fork when the chains' tube radii differ by at most
    ``fork_max_radius_ratio`` (legs 1.00-1.07; a head's tube is thicker than
    an arm's, 1.18-1.43), their attached end points lie within
    ``fork_max_gap`` x the radii summed (legs 1.1-1.7; the two arms are a
    shoulder width apart, 3-5) and their axes point the same way (cosine >=
    ``fork_min_cos``). Each chain is in one fork at most (nearest first).

    Returns
    -------
    tubes : dict
        Chain id -> its tube (``_tube``), for every grown Type 1 chain of 20+ nodes.
    forks : list of (int, int, float, float, float)
        (chain a, chain b, gap in radii, radius ratio, axis cosine).
    """
    tubes = {}
    for c, order in grown_type1_chains(segid, site, types, n_grown, 20):
        tubes[c] = _tube(X, depth, order, p.fork_axis_fraction, p.merge_end_fraction)
    pairs = []
    for i, j in itertools.combinations(sorted(tubes), 2):
        ti, tj = tubes[i], tubes[j]
        ri, rj = ti["radius"], tj["radius"]
        if min(ri, rj) <= 0:
            continue
        gap = float(np.linalg.norm(ti["end_point"] - tj["end_point"]) / (ri + rj))
        pairs.append((gap, i, j, max(ri, rj) / min(ri, rj), float(ti["axis"] @ tj["axis"])))
    forks, used = [], set()
    for gap, i, j, ratio, cos in sorted(pairs):
        if i in used or j in used:
            continue
        if ratio <= p.fork_max_radius_ratio and gap <= p.fork_max_gap and cos >= p.fork_min_cos:
            forks.append((i, j, round(gap, 2), round(ratio, 2), round(cos, 2)))
            used |= {i, j}
    return tubes, forks


def continue_forks(idx: np.ndarray, W: sp.csr_matrix, segid: np.ndarray, site: np.ndarray, types: list,
                   n_grown: int, depth: np.ndarray, p: SegmentParams) -> list:
    """Continue fork chains (``find_forks``: the legs) past their attached end into their own tube.

    A free or trunk node (the trunk: the largest segment that was not grown) joins a fork chain when, along the chain's axis, it lies past
    ``2 R`` before the chain's end, inside its tube (radius ``R``, closed
    ``fork_cap_length`` x R past the end by a hemisphere), nearer this chain's
    axis than the other chain's (in radii), and the body there is at most
    ``fork_max_excess`` node spacings deeper than the tube (deeper: another
    solid, the pelvis); the nodes taken are those connected to the chain
    through such nodes. A chain whose own end zone is already deeper than its
    tube (the ``fork_end_percentile`` 75th percentile of the excess above
    ``fork_end_excess_scale`` x ``fork_max_end_excess``, 0.65 node spacings:
    it has reached the pelvis) is not continued. Site values continue the chain's
    at its own rate along the axis. Modifies ``segid`` and ``site`` in place.

    Returns
    -------
    list of (int, int, int)
        (chain id, its fork partner, nodes added) per chain continued.
    """
    X = idx.astype(np.float64)
    tubes, forks = find_forks(X, depth, segid, site, types, n_grown, p)
    out = []
    # the nodes a chain may take: free ones and the trunk's (the largest segment that was not grown)
    trunk = -1
    if n_grown < len(types):
        sizes = np.bincount(segid[segid >= 0], minlength=len(types))
        trunk = n_grown + int(np.argmax(sizes[n_grown:]))
    open_ = (segid < 0) | (segid == trunk)
    free0 = np.flatnonzero(open_)
    for i, j, *_ in forks:
        gains = {}
        for me, other in ((i, j), (j, i)):
            t, u = tubes[me], tubes[other]
            if np.percentile(t["end_excess"], p.fork_end_percentile) > p.fork_end_excess_scale * p.fork_max_end_excess:
                continue
            cand = free0[open_[free0]]
            R = t["radius"]
            s, perp = t["along_perp"](cand)
            beyond = np.maximum(s - (t["s_end"] + p.fork_cap_length * R), 0.0)
            tube_depth = R - np.sqrt(perp ** 2 + beyond ** 2)
            _, perp_u = u["along_perp"](cand)
            ok = ((s >= t["s_end"] - 2 * R) & (tube_depth > 0) & (depth[cand] - tube_depth <= p.fork_max_excess)
                  & (perp / R < perp_u / u["radius"]))
            inc = np.zeros(segid.size, bool)
            inc[cand[ok]] = True
            seen = np.zeros(segid.size, bool)
            front, got = t["order"], []
            while front.size:
                nb = np.unique(W[front].indices)
                nb = nb[inc[nb] & ~seen[nb]]
                seen[nb] = True
                if nb.size == 0:
                    break
                got.append(nb)
                front = nb
            if got:
                gains[me] = np.concatenate(got)
        for me, add in gains.items():
            add = add[open_[add]]  # not taken by the partner (it cannot be: nearer its axis), kept safe
            t = tubes[me]
            o0, a0, order = t["centre"], t["axis"], t["order"]
            sw = (X[t["win"]] - o0) @ a0
            slope = float(np.polyfit(sw, site[t["win"]], 1)[0]) if np.ptp(sw) > 0 else 0.0
            if not slope > 0:
                slope = float(np.ptp(site[order]) / max(np.ptp((X[order] - o0) @ a0), 1e-9))
            segid[add] = me
            open_[add] = False
            site[add] = site[order].max() + slope * np.maximum((X[add] - o0) @ a0 - t["s_end"], 0.0) + 1e-9
            out.append((int(me), int(j if me == i else i), int(add.size)))
    return out
