"""A chain's attached end continued along the next limb segment's own tube past a bend (departure Y,
``bent_tube``).

A leg chain grown from the foot that stops at a bent knee (run, ``random_subject(1)``: the shank, 579 of
1405 leg voxels, knee ~75 deg; crouch, hand_on_knee) leaves the thigh in the trunk: R's fresh start in
eigenspace stops after one window (the thigh's eigen-curve runs beside the hand's), and M follows only the
chain's own axis (the thigh leaves it at 60-90 deg) and only thin chains. Here, in 3-D, each grown chain's
attached end that M did not continue looks at the free nodes within ``bent_tube_ball`` end radii of its end
zone: their principal axis (pointing away from the chain) is the next segment's, their body depth
(90th percentile) its radius ``rt``. Where that radius is a limb's next segment (at most
``bent_tube_max_radius_ratio`` x the chain's end radius; the trunk past a junction, or a head past the
neck, is thicker), M's layer-by-layer continuation (``segment._segment._extend_layers``: thin at
``extend_thin_factor`` x ``rt``, within ``bent_tube_factor`` x ``rt`` of that axis, M's stops) follows
that tube and is appended to the chain when it reaches ``bent_tube_min_length`` x ``rt``.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import scipy.sparse as sp

from ._chains import chain_ends
from ._params import SegmentParams

__all__ = ["continue_bent_tubes"]


def continue_bent_tubes(idx: np.ndarray, W: sp.csr_matrix, segid: np.ndarray, site: np.ndarray, types,
                        n_grown: int, depth: np.ndarray, skip, p: SegmentParams, extend_layers,
                        thin_mask) -> list:
    """Continue grown chains past a bend along the next segment's tube (modifies ``segid``, ``site``).

    Parameters
    ----------
    idx : (n, 3) int
        Grid index of each node (3-D only; 2-D input is left as it is).
    W : (n, n) sparse
        The grid graph of the nodes.
    segid, site : (n,) int64, (n,) float64
        Segment id and site value per node (-1 / NaN free).
    types : sequence of int
        Segment type (1 or 2) per segment id.
    n_grown : int
        Ids below this are grown chains; their attached ends are tried (a Type 1 chain's high site values,
        both ends of a Type 2 chain).
    depth : (n,) float
        Body depth of each node (node spacings, 1 at the surface).
    skip : iterable of int
        Chains not to try (those departure M continued).
    p : SegmentParams
        ``bent_tube_*`` fields (the length floor ``bent_tube_min_length``), and M's ``extend_*`` stops.
    extend_layers, thin_mask : callables
        ``segment._segment._extend_layers`` and ``local_thin_mask`` (passed in: this module is imported by
        ``segment._segment``).

    Returns
    -------
    list of (int, int, float, float)
        (chain id, nodes added, length in the new segment's radii, its radius over the chain's end radius) for
        every continued end.
    """
    if idx.shape[1] != 3:
        return []
    X = idx.astype(np.float64)
    dmax = float(depth.max())
    skip = {int(c) for c in skip}
    pk = replace(p, extend_tube_factor=p.bent_tube_factor)
    thin_cache: dict = {}
    out = []
    for c, order, sgn in chain_ends(segid, site, types, n_grown, type2=True):
        if c in skip:
            continue
        end = order[int((1 - p.merge_end_fraction) * order.size):]
        r = float(np.percentile(depth[end], p.extend_radius_percentile))
        e = X[end].mean(axis=0)
        free = np.flatnonzero(segid < 0)
        ball = free[np.linalg.norm(X[free] - e, axis=1) <= p.bent_tube_ball * r]
        if ball.size < 20:
            continue  # a free end
        rt = float(np.percentile(depth[ball], p.extend_radius_percentile))
        if rt > p.bent_tube_max_radius_ratio * r:
            continue  # the trunk past a junction, not a limb's next segment
        cb = X[ball].mean(axis=0)
        a = np.linalg.svd(X[ball] - cb, full_matrices=False)[2][0]
        if (cb - e) @ a < 0:
            a = -a
        R = min(p.extend_thin_factor * rt, p.extend_max_thin_fraction * dmax)
        key = round(R, 2)
        if key not in thin_cache:
            thin_cache[key] = thin_mask(idx, R, depth)
        s0 = float(((X[end] - cb) @ a).max())
        taken, length, _ = extend_layers(X, W, segid, order, end, ball, a, cb, s0, rt, thin_cache[key], pk)
        if not taken or length < p.bent_tube_min_length * rt:
            continue
        add = np.concatenate(taken)
        if p.bent_tube_max_gain > 0 and add.size > p.bent_tube_max_gain * order.size:
            continue  # far more than the chain itself: a thin chain run on into the trunk, not a next segment
        # site values continue the chain's at its own mean rate (site per grid unit along its length)
        span = float(np.linalg.norm(X[order[-1]] - X[order[0]]))
        rate = float(np.ptp(site[order])) / max(span, 1e-9)
        step = rate * (np.maximum((X[add] - cb) @ a - s0, 0.0) + 1.0)
        segid[add] = c
        site[add] = site[order[-1]] + sgn * step
        out.append((c, int(add.size), round(length / max(rt, 1e-9), 1), round(rt / max(r, 1e-9), 2)))
    return out
