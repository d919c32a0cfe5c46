"""The upper arm pressed into the trunk given back to its arm chain (``upper_arm_claim``).

In walk and run the swinging upper arm lies pressed against the trunk: the
arm chain holds the arm's outer side, and a rind of the arm along the seam
(1-3 node spacings deep, beside the chain's attached half) stays in the trunk
(57-150 voxels an arm at 2 cm). The arm there is still a round tube whose
outer side is the body's surface, so its axis can be found from that surface
alone:

* **the arm's radius** ``R``, measured on the chain's free stretch (its nodes
  ranked 0.25-0.5 from the free end: on a cylinder every voxel has distance
  from the axis + body depth = ``R``; their median);
* **the arm's axis** along the chain's attached half, fitted (robust least
  squares) so that the half's *free* surface nodes (body depth 1, no trunk
  neighbour) lie ``R - 0.5`` from it: the cylinder of the arm's own radius
  through its visible surface, not the principal axis of the chain's nodes,
  which lies off-centre towards the outside;
* a trunk node is the arm's when it lies in that tube (``perp < R +
  upper_arm_margin``, along the attached half up to ``upper_arm_reach`` past
  the chain's end) and the body there is not much deeper than the tube
  explains: the body depth less the tube's ``R - perp``, averaged over the
  node and its grid neighbours, at most ``upper_arm_tol`` (the trunk's
  voxels inside the tube lie where the trunk is the deeper solid); what is
  claimed must be connected to the chain through claimed nodes.

The trunk is the largest segment that was not grown (as departure S). Only
a chain that is not one of a fork's two (departure O's legs), is thin (``R``
at most ``upper_arm_max_radius_fraction`` of the body's largest inscribed
radius: arms, not heads), whose attached half lies along the trunk (at least
``upper_arm_min_contact`` of its nodes ranked 0.5-0.9 have a trunk neighbour:
pressed, not a raised arm meeting the shoulder at its end) while its free
stretch does not (at most ``upper_arm_max_free_contact``: an arm pressed
along its whole length, arms_at_sides, has no free stretch to measure) is
treated, and only where the fit is a tube along the chain (the fitted axis
within ``upper_arm_max_tilt_deg`` of the half's principal axis and within
``R`` of its centroid).

A chain below the contact gate is also treated (``upper_arm_hanging``, departure AD) where its arm hangs
beside the trunk rather than pointing into it (the fitted axis, towards the attached end, makes a cosine of at
most ``upper_arm_hanging_max_cos`` with the direction from that end to the trunk's centroid): a swinging arm
whose chain holds the forearm only (run), an A pose's arm chain that stopped short of the shoulder off the
aligned lattice. Its tube is followed ``upper_arm_hanging_reach`` past the chain's end in one pass, and the
claim is kept only when it holds ``upper_arm_hanging_min_length`` spacings of the tube (not a sliver of the
shoulder past a chain that had reached its joint). The raised arms of T, star and reach up point into the
trunk (cosine 0.45-0.99) and are left alone.

After the passes (``upper_arm_refit``) each pressed chain's tube is fitted once more on the chain as grown,
and what the passes claimed outside that tube goes back to the trunk: the first pass fits the axis on the
pressed half's free surface alone, which off the aligned lattice can lie 11 deg off the arm (walk s1 and s3 at
(1, 1, 1) cm: the shoulder joint 3.8 / 2.9 spacings from its axis), and what that first tube took beside the
upper arm on the chest's side wall (30 / 14 trunk voxels) the later, better passes kept. A chain a pass
claimed for as pressed stays an arm in the later passes (``upper_arm_keep_pressed``: its contact and radius
gates are not asked again, its orientation is kept): its own claim takes the trunk contact away, and the free
stretch of the grown chain lies higher up the arm and measures it thicker.

Known weakness: past the chain's end (``upper_arm_reach``) the tube is
extrapolated, and where the trunk's surface there is shallow (the shoulder's
top) it takes a few trunk voxels (run, default subject: 8 of 115 claimed).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.optimize import least_squares

from ._fork import find_forks
from ._params import SegmentParams


def _perp_frame(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    e1 = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(a, e1)


def _arm_tube(X: np.ndarray, depth: np.ndarray, order: np.ndarray, touch: np.ndarray) -> dict | None:
    """Radius and fitted axis of a chain's attached half (``order``: free end first; ``touch``: trunk contact)."""
    m = order.size
    free = order[int(0.25 * m): m // 2]
    up = order[m // 2:]
    if free.size < 10 or up.size < 20:
        return None
    cf = X[free].mean(axis=0)
    af = np.linalg.svd(X[free] - cf, full_matrices=False)[2][0]
    df = X[free] - cf
    R = float(np.median(np.linalg.norm(df - (df @ af)[:, None] * af, axis=1) + depth[free]))
    c = X[up].mean(axis=0)
    a = np.linalg.svd(X[up] - c, full_matrices=False)[2][0]
    q = max(1, m // 10)
    if (X[order[-q:]].mean(axis=0) - X[order[:q]].mean(axis=0)) @ a < 0:
        a = -a
    e1, e2 = _perp_frame(a)
    surf = up[(depth[up] <= 1.0) & ~touch[m // 2:]]
    if surf.size < 12:
        return None

    def axis_of(x):
        d = a + x[2] * e1 + x[3] * e2
        return c + x[0] * e1 + x[1] * e2, d / np.linalg.norm(d)

    def res(x):
        p0, d = axis_of(x)
        v = X[surf] - p0
        return np.linalg.norm(v - (v @ d)[:, None] * d, axis=1) - (R - 0.5)

    x = least_squares(res, np.zeros(4), loss="soft_l1", f_scale=0.5).x
    p0, d = axis_of(x)
    shift = float(np.hypot(x[0], x[1]))
    tilt = float(np.degrees(np.arccos(min(1.0, abs(float(d @ a))))))
    s_chain = (X[order] - p0) @ d
    return {"R": R, "point": p0, "axis": d, "shift": shift, "tilt_deg": tilt,
            "s_lo": float(np.median(s_chain)), "s_end": float(s_chain.max())}


def claim_pressed_upper_arms(idx: np.ndarray, W: sp.csr_matrix, segid: np.ndarray, site: np.ndarray, types,
                             n_grown: int, depth: np.ndarray, p: SegmentParams) -> list:
    """Give the trunk's nodes of each pressed upper arm's tube back to the arm's chain (in place).

    Parameters
    ----------
    idx : (n, 3) int
        Grid index of each node (3-D only; 2-D input is left as it is).
    W : (n, n) sparse
        The grid graph of the nodes.
    segid, site : (n,) int64, (n,) float64
        Segment id and site value per node (-1 / NaN unassigned); modified in place.
    types : sequence of int
        Segment type (1 or 2) per segment id (the two chains of a fork, departure O's legs, are skipped).
    n_grown : int
        Ids below this are grown chains; the trunk is the largest segment of the others (as departure S).
    depth : (n,) float
        Body depth of each node (node spacings, 1 at the surface).
    p : SegmentParams

    Returns
    -------
    list of dict
        Per chain looked at: ``chain``, ``radius`` (``R``, node spacings), ``contact`` (fraction of its
        attached half touching the trunk), ``shift`` / ``tilt_deg`` (the fitted axis against the half's
        principal axis), ``gained`` (trunk nodes it took over all passes; 0 where a gate failed) and ``why``
        ("" or the gate), as measured in the first pass; ``passes`` lists the nodes gained per pass. A chain
        below the contact gate also has ``ahead_cos`` (``upper_arm_hanging``) and, where it was claimed for,
        ``hanging`` True. ``attached_high``: the chain's attached end holds its higher site values (first
        pass); ``refit_given_back`` (``upper_arm_refit``): nodes the refit gave back, already taken off
        ``gained``.
    """
    out: dict = {}
    hung: set = set()
    pressed: dict = {}  # chain -> attached_high, for the chains a pass claimed for as pressed
    segid0, site0 = segid.copy(), site.copy()
    for _ in range(p.upper_arm_passes):
        got = _claim_once(idx, W, segid, site, types, n_grown, depth, p, frozenset(hung), pressed)
        # a hanging (not pressed) chain's tube is extrapolated once, not again from its new end
        hung |= {r["chain"] for r in got if r.get("hanging") and r["gained"]}
        if p.upper_arm_keep_pressed:
            # its own claim takes the trunk contact away that made it pressed: it stays pressed, same orientation
            pressed.update({r["chain"]: r["attached_high"] for r in got
                            if r["gained"] and not r.get("hanging") and r["chain"] not in pressed})
        for r in got:
            if r["chain"] not in out:
                out[r["chain"]] = dict(r, passes=[])
            out[r["chain"]]["passes"].append(r["gained"])
        if not any(r["gained"] for r in got):
            break
    for r in out.values():
        r["gained"] = int(sum(r["passes"]))
    if p.upper_arm_refit and idx.shape[1] == 3:
        for r in out.values():
            if r["gained"] and r["chain"] not in hung:
                r["refit_given_back"] = _refit_give_back(idx, W, segid, site, n_grown, depth, p, r["chain"],
                                                         segid0 == r["chain"], site0, r["attached_high"])
                r["gained"] -= r["refit_given_back"]
    return list(out.values())


def _refit_give_back(idx, W, segid, site, n_grown, depth, p, c, base, site0, attached_high=True) -> int:
    """Refit chain ``c``'s tube on the chain as grown by the passes; give back what they claimed outside it.

    ``base`` (n,) bool: the chain's nodes before the passes; ``site0``: the site values before the passes;
    ``attached_high``: the chain's attached end holds its higher site values, as the first pass found it
    (claimed nodes take the site value of the node they were reached from, so the order stays; the trunk
    contact, which the passes changed, is not asked again). A claimed node stays with the chain when it passes
    the claim's tests against the refitted tube (within the tube's radius plus ``upper_arm_margin``, along
    the axis from the median of the chain's nodes before the passes up to ``upper_arm_reach`` past the grown
    chain's end, depth excess at most ``upper_arm_tol``) and is connected to the chain as it was before the
    passes through such nodes. Returns the number of nodes given back (0 where the refit is not a tube)."""
    nseg = int(segid.max()) + 1
    sizes = np.bincount(segid[segid >= 0], minlength=nseg)
    trunk = n_grown + int(np.argmax(sizes[n_grown:]))
    claimed = (segid == c) & ~base
    if not claimed.any():
        return 0
    X = idx.astype(np.float64)
    tnodes = segid == trunk
    nodes = np.flatnonzero(segid == c)
    order = nodes[np.argsort(site[nodes], kind="stable")]
    if not attached_high:
        order = order[::-1]
    touch = np.asarray(W[order] @ tnodes.astype(np.float64)).ravel() > 0
    t = _arm_tube(X, depth, order, touch)
    if t is None or t["tilt_deg"] > p.upper_arm_max_tilt_deg or t["shift"] > t["R"]:
        return 0
    pool = np.flatnonzero(tnodes | claimed)
    Wp = W[pool][:, pool].tocsr()
    deg = np.asarray(Wp.sum(axis=1)).ravel() + 1.0
    v = X[pool] - t["point"]
    s = v @ t["axis"]
    perp = np.linalg.norm(v - s[:, None] * t["axis"], axis=1)
    ex = depth[pool] - (t["R"] - perp)
    ex = (Wp @ ex + ex) / deg
    # along the chain from the median of its nodes before the passes (the grown chain's median lies past the
    # nodes the first pass took beside the old attached half)
    b = np.flatnonzero(base & (segid == c))
    s_lo = float(np.median((X[b] - t["point"]) @ t["axis"])) if b.size else t["s_lo"]
    ok = ((s >= s_lo) & (s <= t["s_end"] + p.upper_arm_reach) & (perp < t["R"] + p.upper_arm_margin)
          & (ex <= p.upper_arm_tol))
    keep = np.zeros(segid.size, bool)
    keep[pool[ok]] = True
    keep &= claimed
    reach = base & (segid == c)
    front = np.flatnonzero(reach)
    while front.size:
        nb = np.unique(W[front].tocoo().col)
        nb = nb[keep[nb] & ~reach[nb]]
        reach[nb] = True
        front = nb
    back = np.flatnonzero(claimed & ~reach)
    segid[back] = trunk
    site[back] = site0[back]
    return int(back.size)


def _claim_once(idx, W, segid, site, types, n_grown, depth, p, skip=frozenset(), pressed=None):
    """One pass of :func:`claim_pressed_upper_arms` (the tube refitted on the chains as they are now).

    ``pressed``: chain -> attached_high for chains an earlier pass claimed for as pressed
    (``upper_arm_keep_pressed``): their contact gates are not asked again and their orientation is kept."""
    pressed = pressed or {}
    if idx.shape[1] != 3 or not np.any(segid >= n_grown):
        return []
    nseg = int(segid.max()) + 1
    sizes = np.bincount(segid[segid >= 0], minlength=nseg)
    trunk = n_grown + int(np.argmax(sizes[n_grown:]))
    X = idx.astype(np.float64)
    tnodes = segid == trunk
    body_r = float(depth.max())
    ti = np.flatnonzero(tnodes)
    Wt = W[ti][:, ti].tocsr()
    deg_t = np.asarray(Wt.sum(axis=1)).ravel() + 1.0
    legs = {c for f in find_forks(X, depth, segid, site, types, n_grown, p)[1] for c in f[:2]}
    out = []
    for c in range(nseg):
        if c == trunk or c in legs:
            continue
        nodes = np.flatnonzero(segid == c)
        if nodes.size < 40:
            continue
        order = nodes[np.argsort(site[nodes], kind="stable")]
        touch = np.asarray(W[order] @ tnodes.astype(np.float64)).ravel() > 0
        q = max(1, order.size // 10)
        if c in pressed:
            if pressed[c] != bool(site[order[-1]] >= site[order[0]]):
                order, touch = order[::-1], touch[::-1]
        elif touch[:q].sum() > touch[-q:].sum():
            order, touch = order[::-1], touch[::-1]
        m = order.size
        attached_high = bool(site[order[-1]] >= site[order[0]])
        contact = float(touch[m // 2: int(0.9 * m)].mean()) if int(0.9 * m) > m // 2 else 0.0
        free_contact = float(touch[int(0.25 * m): m // 2].mean()) if m // 2 > int(0.25 * m) else 1.0
        rec = {"chain": int(c), "radius": 0.0, "contact": round(contact, 2), "free_contact": round(free_contact, 2),
               "shift": 0.0, "tilt_deg": 0.0, "gained": 0, "why": "", "attached_high": attached_high}
        out.append(rec)
        ahead = p.upper_arm_reach  # how far past the chain's end the tube is followed (node spacings)
        hanging = False
        if c in skip:
            rec["why"] = "hanging, claimed"
            continue
        if contact < p.upper_arm_min_contact and c not in pressed:
            # a Type 2 chain has no free end to follow a tube from
            if not p.upper_arm_hanging or c >= len(types) or types[c] != 1:
                rec["why"] = "not pressed"
                continue
            hanging = True
        if free_contact > p.upper_arm_max_free_contact and c not in pressed:
            rec["why"] = "no free stretch"
            continue
        t = _arm_tube(X, depth, order, touch)
        if t is None:
            rec["why"] = "too few nodes"
            continue
        rec.update(radius=round(t["R"], 2), shift=round(t["shift"], 2), tilt_deg=round(t["tilt_deg"], 1))
        if hanging:
            # not pressed along the chain: its tube is followed past the chain's end only where the arm hangs
            # beside the trunk (the trunk's centre not ahead of the chain's attached end along its axis), not
            # where it points into the trunk (T, star, reach up: past the end lies the shoulder)
            e = X[order[-max(1, m // 10):]].mean(axis=0)
            v = X[ti].mean(axis=0) - e
            cos = float(t["axis"] @ v / max(float(np.linalg.norm(v)), 1e-9))
            rec["ahead_cos"] = round(cos, 2)
            if cos > p.upper_arm_hanging_max_cos:
                rec["why"] = "not pressed"
                continue
            rec["hanging"] = True
            ahead = p.upper_arm_hanging_reach
        if t["R"] > p.upper_arm_max_radius_fraction * body_r and c not in pressed:
            rec["why"] = "thick"
            continue
        if t["tilt_deg"] > p.upper_arm_max_tilt_deg or t["shift"] > t["R"]:
            rec["why"] = "no tube"
            continue
        v = X[ti] - t["point"]
        s = v @ t["axis"]
        perp = np.linalg.norm(v - s[:, None] * t["axis"], axis=1)
        ex = depth[ti] - (t["R"] - perp)
        ex = (Wt @ ex + ex) / deg_t
        # a hanging chain's tube only past its end layer (along the chain it does not touch the trunk)
        s_lo = t["s_end"] - 1.0 if hanging else t["s_lo"]
        ok = ((s >= s_lo) & (s <= t["s_end"] + ahead) & (perp < t["R"] + p.upper_arm_margin)
              & (ex <= p.upper_arm_tol))
        ok = ok & (segid[ti] == trunk)  # not taken by an earlier chain
        cand = np.zeros(segid.size, bool)
        cand[ti[ok]] = True
        # connected to the chain through claimed nodes; each takes the site value of the node it is reached from
        site_ti = site[ti].copy() if hanging else None
        reach = segid == c
        front = order
        gained = []
        while front.size:
            sub = W[front].tocoo()
            nb, src = sub.col, front[sub.row]
            keep = cand[nb] & ~reach[nb]
            nb, src = nb[keep], src[keep]
            nb, first = np.unique(nb, return_index=True)
            site[nb] = site[src[first]]
            reach[nb] = True
            gained.append(nb)
            front = nb
        g = np.concatenate(gained) if gained else np.zeros(0, np.int64)
        if hanging and g.size < p.upper_arm_hanging_min_length * np.pi * t["R"] ** 2:
            # less than that length of the arm's tube: a sliver of the shoulder past an arm chain that had
            # reached its joint, not the rest of an arm; given back (the site values it took restored)
            site[ti] = site_ti
            rec["why"] = f"hanging, sliver of {g.size}"
            continue
        segid[g] = c
        tnodes[g] = False
        rec["gained"] = int(g.size)
    return out
