"""A limb's free end lying against another part (a hand touching a thigh): a Type 2 chain re-typed (departure V).

A hanging arm whose hand touches the thigh (run, random_subject(3)) is grown
from its middle as a Type 2 chain: in the eigenmap the hand's contact with the
thigh closes a loop, so both ends look attached. In the body the two ends
differ: past the shoulder end, along the chain's axis, the trunk goes on; past
the hand's tip the cells are empty, because the hand touches the thigh with its
side. So each end of a thin Type 2 chain is continued as departure M does
(through free nodes as thin as its tube); when past exactly one end's tip the
body is empty (``hand_ahead_max_fraction``) and past the other it goes on, the
chain becomes Type 1 with that end free, its continuation kept.
"""

from __future__ import annotations

import numpy as np

from ._chains import end_axis

__all__: list[str] = []


def _occupancy_lookup(idx: np.ndarray):
    """(occupancy grid with a margin, offset) of the nodes' grid indices."""
    lo = idx.min(axis=0)
    occ = np.zeros(tuple(idx.max(axis=0) - lo + 1), bool)
    occ[tuple((idx - lo).T)] = True
    return occ, lo


def ahead_fraction(occ, lo, X, order, frac: float, r: float, length: float) -> float:
    """Occupied share of the cylinder of radius ``r`` and length ``length`` (node spacings) past a chain's tip.

    Parameters
    ----------
    occ, lo : occupancy grid and its offset (:func:`_occupancy_lookup`).
    X : (n, 3) float64
        Grid indices of all nodes.
    order : (m,) int
        The chain's nodes ordered towards the end measured.
    frac : float
        End zone (the last ``frac`` of ``order``); the axis from the last ``2 frac``.
    r, length : float
        Cylinder radius and length, node spacings.
    """
    _, _, a, o0 = end_axis(X, order, frac)
    s0 = float(((X[order] - o0) @ a).max())
    e1 = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(a, e1)
    # sample points half a node spacing apart (at least the axis's own point)
    g1 = np.arange(-np.floor(2 * r) / 2, np.floor(2 * r) / 2 + 1e-9, 0.5)
    u, v = np.meshgrid(g1, g1)
    disc = u ** 2 + v ** 2 <= r ** 2 + 1e-9
    u, v = u[disc], v[disc]
    s = np.arange(1.0, max(length, 1.0) + 1e-9, 0.5)
    P = (o0 + (s0 + s)[:, None, None] * a + u[None, :, None] * e1 + v[None, :, None] * e2).reshape(-1, 3)
    g = np.rint(P).astype(np.int64) - lo
    inside = np.all((g >= 0) & (g < np.array(occ.shape)), axis=1)
    hit = np.zeros(g.shape[0], bool)
    hit[inside] = occ[tuple(g[inside].T)]
    return float(hit.mean())


def free_hand_ends(idx, segid, site, types, n_grown: int, depth, p, extend) -> list:
    """Re-type each thin grown Type 2 chain with one free end lying against another part as Type 1.

    For every grown Type 2 chain, both ends are continued as departure M does
    (``extend(chain id)``, which returns ``(nodes added)``; skipped when M already
    continues Type 2 chains). Then per end: its radius ``r`` (the
    ``extend_radius_percentile`` of its end zone's body depth, the end zone the
    ``merge_end_fraction`` of the chain's nodes at that end) and the occupied
    share of the cylinder of radius ``hand_ahead_radius * r`` and length
    ``hand_ahead_length * r`` past its tip along its axis. The chain is re-typed
    when both ends are thin (``r <= extend_max_radius_fraction`` x the body's
    largest inscribed radius), the thinner end's cylinder is at most
    ``hand_ahead_max_open`` occupied (a hand touching with its side: empty past
    its tip) and the other's at least ``hand_ahead_min_closed`` (the trunk goes
    on past a shoulder). Its site values are turned to grow from the free end
    (Type 1 convention). Otherwise the chain and its continuations are restored.
    Modifies ``segid``, ``site`` and ``types`` in place.

    Returns
    -------
    list of dict
        One per Type 2 chain measured: ``chain``, ``radii`` and ``ahead`` (per
        end: low site values first), ``added`` (continuation nodes), ``free``
        (the free end, 0 or 1, or None when not re-typed).
    """
    if not any(types[c] == 2 for c in range(n_grown)):
        return []
    occ, lo = _occupancy_lookup(idx)
    X = idx.astype(np.float64)
    dmax = float(depth.max())
    frac = p.merge_end_fraction
    out = []
    for c in range(n_grown):
        if types[c] != 2 or np.count_nonzero(segid == c) < 20:
            continue
        saved = (segid.copy(), site.copy())
        added = 0 if p.extend_type2_chains else int(extend(c))
        nodes = np.flatnonzero(segid == c)
        order = nodes[np.argsort(site[nodes], kind="stable")]
        radii, ahead = [], []
        for o in (order[::-1], order):  # end 0 (low site values), end 1
            end = o[int((1 - frac) * o.size):]
            r = float(np.percentile(depth[end], p.extend_radius_percentile))
            radii.append(r)
            ahead.append(ahead_fraction(occ, lo, X, o, frac, p.hand_ahead_radius * r, p.hand_ahead_length * r))
        f = int(np.argmin(radii))
        ok = (max(radii) <= p.extend_max_radius_fraction * dmax and radii[f] < radii[1 - f]
              and ahead[f] <= p.hand_ahead_max_open and ahead[1 - f] >= p.hand_ahead_min_closed)
        rec = {"chain": c, "radii": [round(x, 2) for x in radii], "ahead": [round(x, 3) for x in ahead],
               "added": added, "free": f if ok else None}
        out.append(rec)
        if not ok:
            segid[:], site[:] = saved
            continue
        types[c] = 1
        if f == 1:  # site values grow from the free end
            site[nodes] = site[nodes].max() - site[nodes]
        else:
            site[nodes] = site[nodes] - site[nodes].min()
    return out
