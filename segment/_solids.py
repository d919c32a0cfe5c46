"""Junction re-decision by solids: each voxel near a limb's junction to the solid it lies deepest in (departure S).

Where a limb chain meets the trunk, the eigen-junction (where growing stopped)
is not where a body's truth draws the boundary: synth's ``Body.label_points``
gives a point to the solid it lies deepest in, so the legs reach up beside
the pelvis to the hip joints and the head down the neck to the shoulders'
top. Both solids are modelled near each limb chain's attached end:

* **the limb** as a tube: the principal axis of the chain's attached part and
  its *local* radius ``R``, the median of (distance from the axis + body
  depth) over the chain's last ``junction_window`` x its radius before the
  end (on a cylinder every voxel has ``perp + depth = R``; local, because a
  head chain's attached half holds the head and the neck, 3.8 and 3.1 node
  spacings at 2 cm). The tube is closed at the chain's end by a hemisphere,
  so its depth at a point is ``R - sqrt(perp^2 + max(s, 0)^2)`` (``s`` along
  the axis past the end);
* **the trunk** by what the tube does not explain. ``"depth"`` (the default
  model): the body's depth (its distance transform) is the depth of the
  deepest solid there, so where it exceeds the tube's depth by more than
  ``junction_tol`` node spacings (averaged over the node and its grid
  neighbours: the grid's half-voxel noise) another solid, the trunk, is the
  deeper one; beside a fork chain (a leg) before its end the bound is
  ``junction_side_factor`` x that (the thigh's top widens towards the hip
  beside the chain's slanted end). ``"crease"``: the trunk's surface, extrapolated under the limb
  as a plane through the crease (around the axis, per azimuth sector, the
  first layer past the chain's end where the body widens beyond the tube);
  the trunk's depth is the distance below that plane (at most the body
  depth) and the limb wins where its tube is deeper.

Within ``junction_zone`` limb radii of the chain's attached end, each voxel
of the chain past its end or of the trunk goes to the limb or the trunk by
that test; the limb's share must be connected to the chain through voxels it
wins (a voxel two limbs win goes to the one it lies relatively deeper in),
everything else in the zone is the trunk's. A chain whose own end zone is
already deeper than its tube (the 90th percentile of the excess above
``junction_max_end_excess``: it has grown into the trunk, departure O's gate)
is left as it is.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ._chains import grown_type1_chains
from ._params import SegmentParams


def _limb_tube(X: np.ndarray, depth: np.ndarray, order: np.ndarray, p: SegmentParams) -> dict | None:
    """Axis, end and local radius of a chain's attached end (``order``: its nodes by site, free end first)."""
    m = order.size
    win = order[int((1 - p.fork_axis_fraction) * m):]
    end = order[int((1 - p.merge_end_fraction) * m):]
    first = order[: max(1, int(p.merge_end_fraction * m))]
    c = X[win].mean(axis=0)
    a = np.linalg.svd(X[win] - c, full_matrices=False)[2][0]
    if (X[end].mean(axis=0) - X[first].mean(axis=0)) @ a < 0:
        a = -a
    d = X[order] - c
    s = d @ a
    perp = np.linalg.norm(d - s[:, None] * a, axis=1)
    s_end = float(s.max())
    r_half = float(np.median(perp[m - win.size:] + depth[win]))
    near = (s >= s_end - max(p.junction_window * r_half, 2.0)) & (s <= s_end - 1.0)
    if near.sum() < 5:
        return None
    R = float(np.median(perp[near] + depth[order[near]]))
    back = (s > s_end - 3.0 * R) & (s <= s_end - 2.0 * R)
    widening = float(np.median(perp[back] + depth[order[back]]) / R) if back.sum() >= 5 else 0.0
    e1 = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    return {"centre": c, "axis": a, "e1": e1, "e2": np.cross(a, e1), "s_end": s_end, "order": order,
            "end": end, "R": R, "widening": widening, "end_point": X[end].mean(axis=0)}


def _frame(X: np.ndarray, t: dict, v: np.ndarray):
    """(s past the chain's end, q1, q2 across the axis, perp) of nodes ``v`` in a tube's frame (node spacings)."""
    d = X[v] - t["centre"]
    q1, q2 = d @ t["e1"], d @ t["e2"]
    return d @ t["axis"] - t["s_end"], q1, q2, np.hypot(q1, q2)


def crease_plane(s: np.ndarray, q1: np.ndarray, q2: np.ndarray, perp: np.ndarray, radius: float,
                 sectors: int = 12, widen: float = 1.5, reach: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """The crease where a tube meets a wider solid, and the plane through it.

    Parameters
    ----------
    s, q1, q2, perp : (m,) float
        Nodes around the tube's end in its frame: along the axis (0 at the
        chain's end, positive into the other solid), across it, and the
        distance from the axis (node spacings).
    radius : float
        The tube's radius (node spacings).
    sectors : int
        Azimuth sectors around the axis.
    widen : float
        A layer (``round(s)``) of a sector has widened when some node of it
        lies farther than ``radius + widen`` from the axis.
    reach : float
        Sectors that do not widen within ``reach * radius`` layers are left out
        of the fit (the tube's surface goes on there).

    Returns
    -------
    coef : (3,) float
        ``alpha, beta, gamma``: the crease plane ``s = alpha + (beta q1 + gamma
        q2) / radius`` (a constant ``alpha`` = the lowest crease when fewer
        than 3 sectors widen).
    crease : (sectors,) float
        Per sector, half a layer before its first widened layer (from one
        layer inside the chain's end), or ``ceil(reach * radius)``.
    """
    k = int(sectors)
    sector = np.floor((np.arctan2(q2, q1) + np.pi) / (2 * np.pi) * k).astype(int) % k
    layer = np.rint(s).astype(int)
    lmax = int(np.ceil(reach * radius))
    ext = np.full((k, lmax + 2), -np.inf)
    ok = (layer >= -1) & (layer <= lmax)
    np.maximum.at(ext, (sector[ok], layer[ok] + 1), perp[ok])
    crease = np.full(k, float(lmax))
    for j in range(k):
        wide = np.flatnonzero(ext[j] > radius + widen)
        if wide.size:
            crease[j] = wide[0] - 1.5
    th = (np.arange(k) + 0.5) / k * 2 * np.pi - np.pi
    A = np.stack([np.ones(k), np.cos(th), np.sin(th)], axis=1)
    use = crease < lmax
    if use.sum() >= 3:
        coef = np.linalg.lstsq(A[use], crease[use], rcond=None)[0]
    else:
        coef = np.array([float(crease.min()), 0.0, 0.0])
    return coef, crease


def redecide_junctions(idx: np.ndarray, W: sp.csr_matrix, segid: np.ndarray, site: np.ndarray, types,
                       n_grown: int, depth: np.ndarray, p: SegmentParams, gate_segid: np.ndarray | None = None
                       ) -> list:
    """Give each voxel near a limb chain's attached end to the solid (limb tube or trunk) it lies deepest in.

    Parameters
    ----------
    idx : (n, 3) int
        Grid index of each node (3-D only; 2-D input is left as it is).
    W : (n, n) sparse
        The grid graph of the nodes.
    segid, site : (n,) int64, (n,) float64
        Segment id and site value per node (-1 / NaN unassigned); modified in place.
    types : sequence of int
        Segment type (1 or 2) per segment id.
    n_grown : int
        Ids below this are grown chains; the trunk is the largest segment of the others (the remainder).
    depth : (n,) float
        Body depth of each node (node spacings, 1 at the surface).
    p : SegmentParams
    gate_segid : (n,) int64, optional
        The segment ids before departure O continued the fork chains: where given, the end gate
        (``junction_max_end_excess``) reads each chain's end there (its nodes in ascending site value).

    Returns
    -------
    list of dict
        Per limb chain re-decided: ``chain``, ``radius`` (its local tube radius, node spacings),
        ``gained`` (trunk nodes it took) and ``given`` (its nodes past its end given to the trunk).
    """
    if idx.shape[1] != 3 or n_grown >= len(types):
        return []
    sizes = np.bincount(segid[segid >= 0], minlength=len(types))
    trunk = n_grown + int(np.argmax(sizes[n_grown:]))
    X = idx.astype(np.float64)
    n = segid.size
    tnodes = segid == trunk
    claims = []
    only = None
    if p.junction_limbs != "all":
        from ._fork import find_forks

        only = {c for f in find_forks(X, depth, segid, site, types, n_grown, p)[1] for c in f[:2]}
    for c, order in grown_type1_chains(segid, site, types, n_grown, 20):
        if only is not None and c not in only and p.junction_limbs == "forks":
            continue
        if not np.any(tnodes[W[order[-max(1, order.size // 10):]].indices]):
            continue  # its attached end does not meet the trunk
        t = _limb_tube(X, depth, order, p)
        if t is None:
            continue
        R = t["R"]
        if t["widening"] < p.junction_min_widening:
            continue  # not a neck: the limb tapers towards its free end
        tg = t
        if gate_segid is not None:
            g = np.flatnonzero(gate_segid == c)
            if 20 <= g.size < order.size:
                tg = _limb_tube(X, depth, g[np.argsort(site[g], kind="stable")], p) or t
        pe = _frame(X, tg, tg["end"])[3]
        if np.percentile(depth[tg["end"]] - (tg["R"] - pe), 90) > p.junction_max_end_excess:
            continue  # its end already lies in the trunk's solid

        cand = np.flatnonzero(tnodes | (segid == c))
        cand = cand[np.linalg.norm(X[cand] - t["end_point"], axis=1) <= p.junction_zone * R]
        s, q1, q2, perp = _frame(X, t, cand)
        if only is not None and c not in only:
            # "necks": a chain that is not a fork's only where the body widens all round its end
            reach = p.junction_neck_reach
            _, crease = crease_plane(s, q1, q2, perp, R, p.junction_sectors, p.junction_widen, reach)
            if np.mean(crease < np.ceil(reach * R)) < p.junction_neck_min_fraction:
                continue
        L = R - np.sqrt(perp ** 2 + np.maximum(s, 0.0) ** 2)
        if p.junction_trunk_model == "crease":
            coef, _ = crease_plane(s, q1, q2, perp, R, p.junction_sectors, p.junction_widen, p.junction_reach)
            below = (s - coef[0] - (coef[1] * q1 + coef[2] * q2) / R) / np.sqrt(1 + (coef[1] ** 2 + coef[2] ** 2) / R ** 2)
            T = np.where(below > 0, np.minimum(below, depth[cand]), -np.inf)
            limb = (L > -0.5) & (L >= T)
        else:
            ex = depth[cand] - L
            Wc = W[cand][:, cand]
            ex = (Wc @ ex + ex) / (np.asarray(Wc.sum(axis=1)).ravel() + 1.0)
            # beside the chain before its end (s < 0) the thigh's top widens towards the hip: a looser bound
            side = p.junction_side_factor if only is not None and c in only else 1.0  # fork chains (legs) only
            tol = np.where(s < 0, side * p.junction_tol, p.junction_tol)
            limb = (L > -0.5) & (ex <= np.maximum(tol, p.junction_tol))
        limb |= (segid[cand] == c) & (s < 0)  # the chain before its end is kept
        claims.append((c, t, cand, limb, L / R, s))
    if not claims:
        return []
    best = np.full(n, -np.inf)
    owner = np.full(n, -1)
    for c, _, cand, limb, rel, _ in claims:
        take = limb & (rel > best[cand])
        best[cand[take]] = rel[take]
        owner[cand[take]] = c
    old = segid.copy()
    out = []
    for c, t, cand, _, _, s in claims:
        mine = owner == c
        reach = old == c
        reach[cand[(old[cand] == c) & (s >= 0)]] = False  # the chain past its end must be reached again
        front = np.flatnonzero(reach)
        while front.size:
            nb = np.unique(W[front].indices)
            nb = nb[mine[nb] & ~reach[nb]]
            reach[nb] = True
            front = nb
        gained = cand[reach[cand] & (old[cand] != c)]
        given = cand[~reach[cand] & (old[cand] == c)]
        segid[given] = trunk
        segid[gained] = c
        if gained.size:
            order = t["order"]
            keep = order[segid[order] == c]
            s_o = _frame(X, t, order)[0]
            rate = float(np.ptp(site[order]) / max(float(np.ptp(s_o)), 1e-9))
            s_top = float(_frame(X, t, keep)[0].max())
            site[gained] = float(site[keep].max()) + 1e-9 + rate * np.maximum(_frame(X, t, gained)[0] - s_top, 0.0)
        out.append({"chain": int(c), "radius": round(t["R"], 2), "gained": int(gained.size),
                    "given": int(given.size)})
    # nodes given to the trunk take the site value of a trunk neighbour (breadth-first from the trunk)
    moved = (segid == trunk) & (old != trunk)
    have = (segid == trunk) & ~moved
    while moved.any():
        rows = np.flatnonzero(moved)
        sub = W[rows].tocoo()
        nb = rows[sub.row]
        src = sub.col
        ok = have[src]
        if not ok.any():
            break
        nb, src = nb[ok], src[ok]
        _, first = np.unique(nb, return_index=True)
        site[nb[first]] = site[src[first]]
        moved[nb[first]] = False
        have[nb[first]] = True
    return out
