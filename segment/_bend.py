"""Departure R: a Type 1 chain stopped at a bend is grown on from its end (``bend_chains``).

Growing stops where the end error rises. At a limb's junction with the trunk that is the point, but a
sharply bent knee (run, ``random_subject(3)``) makes the leg's eigen-curve turn faster than the
principal direction may follow (``theta_max_deg``), so the end error rises at the knee too and the thigh,
whose eigenspace norm is below ``start_norm_fraction`` of the largest, is never a start of its own.
Here each grown Type 1 chain whose growing stopped on the end error is given a fresh start at its
growing end: the free node nearest (in eigenspace) to the chain's end point among the nodes adjacent
to it in the grid graph, with its own start cluster, PCA and linearity test, grown by the same
spline growing (and the same end test) as any chain. The continuation is kept, appended to the chain
with site values continuing the chain's, only when it is itself a strong 1-D structure (spread at most
``bend_max_spread``, at least ``bend_min_fraction`` of the chain's size) and no thicker than the chain's
attached half (median body depth at most ``bend_max_depth_ratio`` times its: the thigh past a knee is, the
trunk past a leg's or an arm's junction is not).
"""

from __future__ import annotations

import numpy as np

from ._params import SegmentParams
from ._spline import (
    GrownChain,
    _chain_spread,
    _grow_one,
    _neighbours,
    _start_directions,
    fit_curve,
    fit_window,
    start_cluster,
)

__all__ = ["continue_bent_chains", "start_cluster_size"]


def continue_bent_chains(Z: np.ndarray, W, chains: list, p: SegmentParams, n0: int, n_ref: int,
                         depth: np.ndarray) -> list:
    """Grow each Type 1 chain on past a bend from its growing end (modifies ``chains`` in place).

    Parameters
    ----------
    Z : (n, d) float64
        Scaled eigenspace coordinates of the round's graph.
    W : (n, n) scipy.sparse csr
        The round's grid graph.
    chains : list of GrownChain
        The round's grown chains; ``nodes`` and ``site_t`` of a continued chain are extended.
    p : SegmentParams
    n0 : int
        Start cluster size (``N0``) the chains were grown with.
    n_ref : int
        Node count that the size thresholds refer to.
    depth : (n,) float64
        Body depth of each node of the round's graph (node spacings: distance to the nearest empty cell).

    Returns
    -------
    list of (chain index, nodes added, start linearity, spread of the continuation, depth ratio)
        One entry per continued chain; the depth ratio is the continuation's median body depth over that of
        the chain's attached half.
    """
    n = Z.shape[0]
    free = np.ones(n, bool)
    for c in chains:
        free[c.nodes] = False
    window = fit_window(p, n0)
    out = []
    for ci, c in enumerate(chains):
        if c.seg_type != 1 or not c.stop_reasons or not c.stop_reasons[0].startswith("end error"):
            continue
        if any(r.startswith("spread above") for r in c.stop_reasons):
            continue  # departure Q certified (or cut) this chain by its free end: its attached end is not a bend
        order = np.argsort(c.site_t, kind="stable")
        win = c.nodes[order[-window:]]
        spl = fit_curve(c.site_t[order[-window:]], Z[win], p.spline_knots, p.smoothing_lam)
        t_end = float(c.site_t.max())
        end = spl(t_end) if spl is not None else Z[win].mean(axis=0)
        tan = spl.tangent(t_end) if spl is not None else Z[win[-1]] - Z[win[0]]
        nb = np.unique(_neighbours(W, win))
        nb = nb[free[nb]]
        if nb.size == 0:
            continue
        x0 = int(nb[np.argmin(np.linalg.norm(Z[nb] - end, axis=1))])
        cluster = start_cluster(Z, free, x0, n0)
        lin, dirs = _start_directions(Z, x0, cluster, p)
        if lin < p.linearity_min or not dirs:
            continue
        u0, members = max(dirs, key=lambda dm: float(dm[0] @ tan))
        rec = GrownChain(seg_type=1, nodes=np.zeros(0, np.int64), site_t=np.zeros(0), start_node=x0)
        avail = free.copy()
        nn, tt = _grow_one(Z, W, x0, u0, members, avail, p, n0, rec)
        nodes = np.r_[x0, nn]
        t = np.r_[0.0, tt]
        nodes, first = np.unique(nodes, return_index=True)
        t = t[first]
        if nodes.size < max(p.bend_min_fraction * c.nodes.size, p.min_segment_fraction * n_ref, n0):
            continue
        spread = _chain_spread(Z, nodes, t, p)
        if spread > p.bend_max_spread:
            continue
        half = c.nodes[order[order.size // 2:]]
        ratio = float(np.median(depth[nodes]) / max(np.median(depth[half]), 1e-12))
        if ratio > p.bend_max_depth_ratio:
            continue  # thicker than a limb's next segment: the trunk past a junction, not a limb past a bend
        # site values continue the chain's: the step from its end to x0, then the continuation's own
        gap = float(np.linalg.norm(Z[x0] - end))
        c.nodes = np.r_[c.nodes, nodes]
        c.site_t = np.r_[c.site_t, t_end + gap + (t - t.min())]
        c.stop_reasons.append(f"continued past a bend by {nodes.size} nodes ({'; '.join(rec.stop_reasons)})")
        free[nodes] = False
        out.append((ci, int(nodes.size), lin, spread, ratio))
    return out


def start_cluster_size(p: SegmentParams, n_ref: int) -> int:
    """``N0`` as :func:`segment._spline.grow_chains` computes it for a body of ``n_ref`` nodes."""
    n0_floor = p.n0 if p.n0_max_fraction <= 0 else min(p.n0, max(3, int(round(p.n0_max_fraction * n_ref))))
    return max(n0_floor, int(round(p.n0_fraction * n_ref)))
