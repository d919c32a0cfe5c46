"""Hand-built segmentations with known geometry (no segment stage needed).

``make_seg(chains, ...)`` voxelizes a union of polyline capsules, gives every
voxel to its nearest chain (voxels about equally near two chains are left
unassigned, like segmentation's junction voxels), and builds the Segment
records and an end graph whose probabilities fall with the 3-D distance
between chain ends.
"""

from __future__ import annotations

import numpy as np
import pytest

from segment import ChainEnd, EndConnection, EndGraph, Segment, Segmentation


def _seg_dist(p, a, b):
    ab = b - a
    t = np.clip(((p - a) @ ab) / max(ab @ ab, 1e-12), 0, 1)
    q = a + np.outer(t, ab)
    return np.linalg.norm(p - q, axis=1), t


def _poly_dist(p, poly):
    """distance to polyline and arc-length position of the nearest point."""
    cum = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(poly, axis=0), axis=1))])
    best = np.full(len(p), np.inf)
    s = np.zeros(len(p))
    for i in range(len(poly) - 1):
        d, t = _seg_dist(p, poly[i], poly[i + 1])
        m = d < best
        best[m] = d[m]
        s[m] = cum[i] + t[m] * (cum[i + 1] - cum[i])
    return best, s, cum


def _resample(poly, s0, s1, n=30):
    cum = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(poly, axis=0), axis=1))])
    u = np.linspace(s0, s1, n)
    return np.stack([np.interp(u, cum, poly[:, k]) for k in range(3)], axis=1), u


def build_segmentation(chains, voxel_m=0.03, link_m=0.3, scale_m=0.2, seg_types=None,
                       extra_links=(), drop=(), split=None):
    """chains: list of (polyline (k, 3), radius_m). Returns (Segmentation, truth chain per node).

    ``split``: {chain index: arc fraction}: cut that chain into two segments.
    ``drop``: chain indices whose segment is removed (its voxels stay, unassigned).
    ``extra_links``: ((seg a, end a, seg b, end b, p), ...) added connections.
    """
    polys = [np.asarray(c[0], float) for c in chains]
    radii = [float(c[1]) for c in chains]
    allp = np.concatenate(polys)
    lo = allp.min(axis=0) - max(radii) - voxel_m
    hi = allp.max(axis=0) + max(radii) + voxel_m
    axes = [np.arange(lo[k], hi[k], voxel_m) for k in range(3)]
    g = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    idx = np.stack(np.meshgrid(*[np.arange(len(a)) for a in axes], indexing="ij"), axis=-1).reshape(-1, 3)
    D = np.empty((len(polys), len(g)))
    S = np.empty((len(polys), len(g)))
    for i, (poly, r) in enumerate(zip(polys, radii, strict=True)):
        d, s, _ = _poly_dist(g, poly)
        D[i] = d - r
        S[i] = s
    inside = D.min(axis=0) <= 0
    g, idx, D, S = g[inside], idx[inside], D[:, inside], S[:, inside]
    order = np.argsort(D, axis=0)
    near = order[0]
    second = np.take_along_axis(D, order[1:2], axis=0)[0] if len(polys) > 1 else np.inf
    first = D.min(axis=0)
    owner = np.where(second - first > 1.5 * voxel_m, near, -1)
    truth = near.copy()
    # pieces: (chain, s0, s1)
    pieces = []
    for i in range(len(polys)):
        m = owner == i
        if not m.any() or i in drop:
            continue
        s0, s1 = S[i, m].min(), S[i, m].max()
        if split and i in split:
            cut = s0 + split[i] * (s1 - s0)
            pieces += [(i, s0, cut - voxel_m), (i, cut + voxel_m, s1)]
        else:
            pieces.append((i, s0, s1))
    seg_id = np.full(len(g), -1, np.int64)
    site = np.full(len(g), np.nan)
    segments = []
    for k, (i, s0, s1) in enumerate(pieces):
        m = (owner == i) & (S[i] >= s0) & (S[i] <= s1)
        nodes = np.flatnonzero(m)
        curve, u = _resample(polys[i], s0, s1)
        seg_id[nodes] = k
        site[nodes] = S[i, nodes]
        d, _, _ = _poly_dist(g[nodes], curve)
        th = float(np.median(d))
        segments.append(dict(nodes=nodes, site_t=S[i, nodes], curve=curve, u=u, th=th))
    ends = [(k, e, s["curve"][0 if e == 0 else -1]) for k, s in enumerate(segments) for e in (0, 1)]
    conns = []
    for a in range(len(ends)):
        for b in range(a + 1, len(ends)):
            ka, ea, pa = ends[a]
            kb, eb, pb = ends[b]
            if ka == kb:
                continue
            d = float(np.linalg.norm(pa - pb))
            if d < link_m:
                conns.append(EndConnection(ChainEnd(ka, ea), ChainEnd(kb, eb),
                                           float(np.exp(-(d / scale_m) ** 2)), d, d))
    for ka, ea, kb, eb, p in extra_links:
        conns.append(EndConnection(ChainEnd(ka, ea), ChainEnd(kb, eb), p, 0.0, 0.0))
    connected = {(c.a.segment_id, c.a.end) for c in conns} | {(c.b.segment_id, c.b.end) for c in conns}
    segs = []
    for k, s in enumerate(segments):
        t = 2 if ((k, 0) in connected and (k, 1) in connected) else 1
        if seg_types and k in seg_types:
            t = seg_types[k]
        c = s["curve"]
        segs.append(Segment(
            segment_id=k, seg_type=t, nodes=s["nodes"], site_t=s["site_t"], curve_world=c,
            curve_t=s["u"], length_m=float(np.sum(np.linalg.norm(np.diff(c, axis=0), axis=1))),
            thickness_m=np.full(len(c), s["th"]), mean_thickness_m=s["th"],
            ends_world=np.stack([c[0], c[-1]]), ends_eig=np.zeros((2, 6)),
        ))
    eg = EndGraph(tuple(conns), tuple(s.seg_type == 2 for s in segs))
    seg = Segmentation(
        ok=True, message="hand-built", node_index=idx.astype(np.int64), points_world=g,
        embedding=np.zeros((len(g), 6)), eigenvalues=np.ones(6), segment_id=seg_id, site_t=site,
        segments=tuple(segs), end_graph=eg,
    )
    return seg, truth, pieces


def human_chains(pose="T", stature=1.75):
    """Polylines (proximal -> distal) of a stick human facing +y (left = -x), z up."""
    k = stature / 1.75
    P = np.array([0, 0, 0.95])
    N = np.array([0, 0, 1.45])
    trunk = (np.array([P, N]) * k, 0.13 * k)
    head = (np.array([[0, 0, 1.50], [0, 0, 1.66]]) * k, 0.10 * k)
    out = [trunk, head]
    for sgn in (-1, 1):  # -1: left (-x)
        sh = np.array([0.19 * sgn, 0, 1.40])
        if pose == "T":
            el, wr, tip = sh + [0.28 * sgn, 0, 0], sh + [0.54 * sgn, 0, 0], sh + [0.70 * sgn, 0, 0]
        elif pose == "A":
            d = np.array([0.6 * sgn, 0, -0.8])
            el, wr, tip = sh + 0.28 * d, sh + 0.54 * d, sh + 0.70 * d
        elif pose == "hips":  # hand back on the hip: elbow out, hand at the waist side
            el = np.array([0.42 * sgn, -0.05, 1.20])
            wr = np.array([0.20 * sgn, 0.0, 1.02])
            tip = np.array([0.17 * sgn, 0.0, 1.00])
        out.append((np.array([sh, el, wr, tip]) * k, 0.045 * k))
    for sgn in (-1, 1):
        hip = np.array([0.10 * sgn, 0, 0.90])
        knee = np.array([0.11 * sgn, 0.02, 0.50])
        ank = np.array([0.11 * sgn, 0, 0.09])
        toe = np.array([0.11 * sgn, 0.17, 0.05])
        out.append((np.array([hip, knee, ank, toe]) * k, 0.065 * k))
    return out


@pytest.fixture
def make_seg():
    return build_segmentation


@pytest.fixture
def human():
    return human_chains


def truth_segmentation(body, voxel_m, gap_voxels=1, link_m=0.12, sigma_m=0.06, split=None,
                       merge_into_trunk=None):
    """A segmentation built from synth's per-voxel part truth (an oracle for the segment stage).

    Each truth part is one segment; voxels within ``gap_voxels`` of another
    part are left unassigned (segmentation leaves junction voxels that way).
    Site values are geodesic distances (through the part's voxels) from the
    part's node nearest its proximal truth joint (trunk: pelvis, head: neck,
    limbs: shoulder / hip), the curve the centroids of 16 bins of site value. Ends closer than
    ``link_m`` are joined with probability ``exp(-(d / sigma_m)**2 / 2)``.
    ``split``: {part id: fraction}: cut that part's segment in two.
    ``merge_into_trunk``: a part id grown into the trunk chain (as segmentation
    sometimes does): one chain from the neck down through that limb.

    Returns (Segmentation, grid origin, occupancy, truth labels per node).
    """
    from scipy import ndimage
    from scipy.sparse.csgraph import dijkstra

    from register._labels import node_graph
    from synth import voxelize_body

    origin, occ, lab = voxelize_body(body, voxel_m)
    idx = np.argwhere(occ).astype(np.int64)
    pts = origin + voxel_m * idx
    tl = lab[tuple(idx.T)].astype(np.int64)
    n = len(idx)
    st = np.ones((3,) * 3, bool)
    if merge_into_trunk:
        lab = np.where(lab == merge_into_trunk, 1, lab)
    owner = lab[tuple(idx.T)].astype(np.int64)
    own_lab = owner.copy()
    for p in range(1, 7):
        other = ndimage.binary_dilation((lab > 0) & (lab != p), st, iterations=gap_voxels)
        owner[(own_lab == p) & other[tuple(idx.T)]] = -1
    g = node_graph(idx, voxel_m)
    segs = []
    seg_id = np.full(n, -1, np.int64)
    site = np.full(n, np.nan)
    pieces = []
    for p in range(1, 7):
        nodes = np.flatnonzero(owner == p)
        if len(nodes) < 5:
            continue
        sub = g[nodes][:, nodes]
        # source: the part's node nearest its proximal joint (trunk: pelvis, head: neck, ...)
        prox = {1: "neck" if merge_into_trunk else "pelvis", 2: "neck", 3: "left_shoulder",
                4: "right_shoulder", 5: "left_hip", 6: "right_hip"}[p]
        src = np.array([int(np.argmin(np.linalg.norm(pts[nodes] - body.joints_world[prox], axis=1)))])
        d = dijkstra(sub, directed=False, indices=src, min_only=True)
        ok = np.isfinite(d)
        nodes, d = nodes[ok], d[ok]
        cuts = [(0.0, 1.0)]
        if split and p in split:
            f = split[p]
            cuts = [(0.0, f - 0.04), (f + 0.04, 1.0)]
        for lo_f, hi_f in cuts:
            m = (d >= lo_f * d.max()) & (d <= hi_f * d.max())
            nn, dd = nodes[m], d[m]
            bins = np.linspace(dd.min(), dd.max() + 1e-9, 17)
            which = np.digitize(dd, bins) - 1
            curve, ct = [], []
            for b in range(16):
                mm = which == b
                if mm.any():
                    curve.append(pts[nn[mm]].mean(axis=0))
                    ct.append(dd[mm].mean())
            curve = np.array(curve)
            if len(curve) < 2:
                continue
            dist, _, _ = _poly_dist(pts[nn], curve)
            th = float(np.median(dist))
            k = len(segs)
            seg_id[nn] = k
            site[nn] = dd
            pieces.append(p)
            segs.append(Segment(
                segment_id=k, seg_type=1, nodes=nn, site_t=dd, curve_world=curve,
                curve_t=np.array(ct), length_m=float(np.sum(np.linalg.norm(np.diff(curve, axis=0), axis=1))),
                thickness_m=np.full(len(curve), th), mean_thickness_m=th,
                ends_world=np.stack([curve[0], curve[-1]]), ends_eig=np.zeros((2, 6)),
            ))
    ends = [(k, e, s.ends_world[e]) for k, s in enumerate(segs) for e in (0, 1)]
    conns = []
    for a in range(len(ends)):
        for b in range(a + 1, len(ends)):
            ka, ea, pa = ends[a]
            kb, eb, pb = ends[b]
            dd = float(np.linalg.norm(pa - pb))
            if ka != kb and dd < link_m:
                conns.append(EndConnection(ChainEnd(ka, ea), ChainEnd(kb, eb),
                                           float(np.exp(-0.5 * (dd / sigma_m) ** 2)), dd, dd))
    connected = {(c.a.segment_id, c.a.end) for c in conns} | {(c.b.segment_id, c.b.end) for c in conns}
    segs = [Segment(**{**s.__dict__, "seg_type": 2 if ((k, 0) in connected and (k, 1) in connected) else 1})
            for k, s in enumerate(segs)]
    seg = Segmentation(
        ok=True, message="oracle from synth truth", node_index=idx, points_world=pts,
        embedding=np.zeros((n, 6)), eigenvalues=np.ones(6), segment_id=seg_id, site_t=site,
        segments=tuple(segs), end_graph=EndGraph(tuple(conns), tuple(s.seg_type == 2 for s in segs)),
    )
    return seg, origin, occ, tl, pieces


@pytest.fixture
def oracle_seg():
    return truth_segmentation


def quadruped_chains(scale=1.0):
    """Polylines (proximal -> distal) of a capsule quadruped: body along +y (forward), z up.

    Chain order: body, head, front_left, front_right, hind_left, hind_right, tail
    (left = -x when facing +y).
    """
    k = scale
    hips = np.array([0.0, -0.40, 0.62])
    shoulders = np.array([0.0, 0.40, 0.64])
    body = (np.array([hips, shoulders]) * k, 0.17 * k)
    head = (np.array([[0, 0.55, 0.80], [0, 0.70, 0.92], [0, 0.86, 0.90]]) * k, 0.08 * k)
    out = [body, head]
    for y, z in ((0.42, 0.55), (-0.42, 0.53)):
        for sgn in (-1, 1):
            top = np.array([0.13 * sgn, y, z])
            knee = np.array([0.14 * sgn, y + 0.03, 0.28])
            foot = np.array([0.14 * sgn, y + 0.06, 0.04])
            out.append((np.array([top, knee, foot]) * k, 0.055 * k))
    tail = (np.array([[0, -0.62, 0.66], [0, -0.82, 0.56], [0, -0.98, 0.40]]) * k, 0.03 * k)
    out.append(tail)
    return out


@pytest.fixture
def quadruped():
    return quadruped_chains
