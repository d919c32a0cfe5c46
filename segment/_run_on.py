"""A limb chain that ran on into a thicker part is cut back where the body's cross-section widens (``runon_cut``).

Growing stops a chain where its end error rises. On a lattice aligned with a
mirror-symmetric body the two legs' eigenpairs are symmetric and each leg's
chain stops at the crotch; shifted by a fraction of a voxel, the symmetry is
gone and one leg's eigen-curve runs on smoothly up the side of the pelvis to
the waist (T pose, default subject, body shifted 1 cm: ``6:0.59(2070)``),
with no rise of the end error and without cutting the trunk in two
(departure K does not fire).

The body tells where. The chain is cut into equal-count bins along its site
value (``runon_step_fraction``). Per bin, the plane through the bin's centroid
normal to the chain's local axis (through the neighbouring bins' centroids)
cuts a slab of the body (all nodes within ``runon_slab_half`` node spacings of
the plane); the piece of that slab connected to the bin's nodes is the body's
cross-section there (node count over the slab's thickness: an area in node
spacings squared, the same however the grid lies against the body). The
limb's own profile is the largest cross-section of the chain's own nodes over
its free half.

* A bin *enters* a thicker part when the body's section is more than
  ``runon_area_ratio`` times the limb's and the chain holds between
  ``runon_min_cover`` and ``runon_max_cover`` of it: it has run into a part
  it shares with another (an arm pressed against the trunk holds a few per
  cent of the trunk's section; a section the chain fills alone is its own
  bend cut obliquely, an elbow).
* From there on it *stays* in while the body's section is more than
  ``runon_stay_ratio`` times the limb's (once in, the chain may hold all of
  that part's section).
* The chain is cut at the first entering bin of its attached
  ``runon_max_fraction`` after which at least ``runon_thick_fraction`` of the
  bins stay in, when those bins hold at least ``runon_min_fraction`` of the
  chain (a leg that stopped at the crotch has two to four such bins: the slab
  there holds both thighs).
* The chain keeps its nodes up to ``runon_keep_radii`` limb radii past the
  plane where the body widened (a thigh goes on past the crotch towards the
  hip joint), and within ``runon_tube_radii`` limb radii of the limb's axis, and
  gives back the rest (free, for the remainder), with whatever that divides
  from its free end. The plane lies across the limb's own axis (through the
  centroids of the ``runon_axis_bins`` bins before the widening), not across the
  chain's direction at the widening: that points where the chain ran on, and
  a plane across it keeps one side of the thigh's top higher than the other;
  the skeleton curve's end then bends off the thigh's axis (carves: 15-49 mm
  off the true hip-knee line) and register's hip and junction tube with it.

A chain whose bins hold fewer than ``runon_min_bin_layers`` layers of its own
largest section is left alone (a small or coarse body's short chain: the
profile would be the grid's noise). So is a chain that does not lie along the
body's vertical (+z up, either sign: legs and heads run on, a horizontal arm
running into the shoulders is not cut; ``runon_min_rise``), and a cut whose
given-back nodes border another grown chain rather than free nodes (they
would be left a segment of their own; ``runon_min_free_contact``).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ._chains import grown_type1_chains
from ._params import SegmentParams


def cross_section_profile(X: np.ndarray, W: sp.csr_matrix, order: np.ndarray, n_bins: int,
                          slab_half: float, pieces: list | None = None
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The body's and the chain's own cross-section areas along a chain.

    Parameters
    ----------
    X : (n, 3) float64
        Grid index of every node (node spacings).
    W : (n, n) sparse
        The grid graph of the nodes.
    order : (m,) int
        The chain's nodes in ascending site value (free end first).
    n_bins : int
        Equal-count bins along ``order``.
    slab_half : float
        Half-thickness of the slab normal to the chain's local axis (node spacings).
    pieces : list, optional
        When given, each bin's slab piece (node indices; empty where the axis is undefined) is appended to it.

    Returns
    -------
    body, own : (n_bins,) float64
        Per bin, the area (node spacings squared) of the slab's piece connected to the bin's nodes, and of the
        chain's own nodes in that piece.
    cents, axes : (n_bins, 3) float64
        Per bin, the centroid of its nodes (grid units) and the chain's local unit axis there (towards the
        attached end; zero where undefined).
    """
    m = order.size
    cuts = np.linspace(0, m, n_bins + 1).astype(int)
    cents = np.array([X[order[cuts[i]:cuts[i + 1]]].mean(axis=0) for i in range(n_bins)])
    in_chain = np.zeros(X.shape[0], bool)
    in_chain[order] = True
    body = np.zeros(n_bins)
    own = np.zeros(n_bins)
    axes = np.zeros((n_bins, 3))
    for i in range(n_bins):
        j0, j1 = max(0, i - 1), min(n_bins - 1, i + 1)
        a = cents[j1] - cents[j0]
        na = np.linalg.norm(a)
        if na == 0:
            if pieces is not None:
                pieces.append(np.zeros(0, np.int64))
            continue
        a /= na
        axes[i] = a
        sl = np.flatnonzero(np.abs((X - cents[i]) @ a) <= slab_half)
        b = order[cuts[i]:cuts[i + 1]]
        _, lab = connected_components(W[sl][:, sl], directed=False)
        seeds = np.unique(lab[np.isin(sl, b)])
        piece = sl[np.isin(lab, seeds)]
        body[i] = piece.size / (2 * slab_half)
        own[i] = in_chain[piece].sum() / (2 * slab_half)
        if pieces is not None:
            pieces.append(piece)
    return body, own, cents, axes


def cut_run_on_chains(idx: np.ndarray, W: sp.csr_matrix, segid: np.ndarray, site: np.ndarray, types,
                      n_grown: int, p: SegmentParams, seen: list | None = None) -> list:
    """Give back the part of each grown Type 1 chain that ran on into a thicker part of the body.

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
    p : SegmentParams
        ``runon_*`` fields.
    seen : list, optional
        When given, (chain id, bin cut at, rise, free) is appended for every chain found running on, cut or not
        (rise: the z component of the limb's unit axis from its free end to the widening, +z up; free: the share
        of free nodes among the given-back nodes' neighbours outside the chain, NaN where not reached).

    Returns
    -------
    list of (int, int, int)
        (chain id, bin cut at, nodes given back) for every chain cut.
    """
    if idx.shape[1] != 3:
        return []
    X = idx.astype(np.float64)
    n_bins = max(4, int(round(1 / p.runon_step_fraction)))
    min_bins = max(1, int(np.ceil(p.runon_min_fraction * n_bins - 1e-9)))
    first = int(np.ceil((1 - p.runon_max_fraction) * n_bins - 1e-9))
    out = []
    for c, order in grown_type1_chains(segid, site, types, n_grown, 4 * n_bins):
        body, own, cents, axes = cross_section_profile(X, W, order, n_bins, p.runon_slab_half)
        ref = own[: n_bins // 2].max()
        # a bin shorter than one layer of the limb (a coarse or small body's short chain: sit s3's carve, 90
        # nodes a leg) gives no profile, only the grid's noise
        if ref <= 0 or order.size / n_bins < p.runon_min_bin_layers * ref:
            continue
        cover = own / np.maximum(body, 1e-12)
        # in a thicker part: a wide section that the chain shares with another part (a section the chain fills
        # alone is its own bend cut obliquely: run s1's elbow, 3.7 x its forearm's)
        enter = (body > p.runon_area_ratio * ref) & (cover >= p.runon_min_cover) & (cover <= p.runon_max_cover)
        # once in, the chain may hold the whole thicker part (cover 1): it stays in while the section is wide
        stay = body > p.runon_stay_ratio * ref
        k_cut = None
        for k in range(max(first, 1), n_bins - min_bins + 1):
            if enter[k] and stay[k:].mean() >= p.runon_thick_fraction:
                k_cut = k
                break
        if k_cut is None:
            continue
        # only a limb along the body's long axis (+z is up, docs/conventions.md; either way: a leg that ran on up
        # into the pelvis, a head that ran on down into a trunk bowed forward, bow s1 -0.43). A horizontal arm
        # running into the shoulders (held-out t_pose s7, -0.01) is left alone
        v = cents[k_cut - 1] - cents[0]
        rise = float(v[2] / max(np.linalg.norm(v), 1e-12))
        if abs(rise) < p.runon_min_rise:
            if seen is not None:
                seen.append((int(c), int(k_cut), rise, float("nan")))
            continue
        m = order.size
        # the limb goes on past where the body widens (the crotch) towards the hip joint: keep what lies within
        # runon_keep_radii limb radii past the plane where it widened, that plane taken across the limb's own
        # axis (through the centroids of the runon_axis_bins bins before the widening), and within runon_tube_radii limb
        # radii of that axis. The chain's own direction at the widening points where it ran on (into the pelvis,
        # or along a trunk bent forward): a plane across it keeps one side of the thigh's top and the skeleton
        # curve's end bends off the thigh's axis (hip 15-49 mm off the thigh's line); the tube keeps a bent
        # trunk (bow) given back
        p0 = 0.5 * (cents[k_cut] + cents[k_cut - 1])
        radius = float(np.sqrt(own[k_cut - 1] / np.pi))
        u = cents[k_cut - 1] - cents[max(0, k_cut - 1 - p.runon_axis_bins)]
        u /= max(np.linalg.norm(u), 1e-12)
        b0 = int(k_cut * m / n_bins)
        past = order[b0:]
        r = X[past] - cents[k_cut - 1]
        along = r @ u
        perp = np.linalg.norm(r - np.outer(along, u), axis=1)
        tube = p.runon_tube_radii
        if p.runon_tube_tilt > 0 and u[2] > 0:
            # a limb running up at a slant (a spread leg) meets the trunk obliquely: its top beside the pelvis
            # lies farther off its axis (held-out a_pose s7, axis z +0.68 / +0.59)
            tube = tube * min(float(u[2]) ** -p.runon_tube_tilt, p.runon_tube_tilt_max)
        kp = (along <= float((p0 - cents[k_cut - 1]) @ u) + p.runon_keep_radii * radius) \
            & (perp <= tube * radius)
        keep = np.concatenate([order[:b0], past[kp]])
        # what the cut divides from the limb goes too: the limb is the piece holding most of the chain's nodes
        # before the cut (not the piece of the chain's first node, which may be a stray node: a_pose s1 and
        # hand_on_head s1 at the standard suite's grid phase 0.065 lost 96-97 % of a leg chain that way)
        nc, lab = connected_components(W[keep][:, keep], directed=False)
        if nc > 1:
            keep = keep[lab == np.bincount(lab[:b0], minlength=nc).argmax()]
        give = np.setdiff1d(order, keep)
        # the given-back nodes go to the remainder (the trunk): they must border free nodes. Where they border
        # mostly another grown chain (one that ran on through the trunk itself: the standard suite's reach_up s2
        # at grid phase 0.065, 153 of 160 neighbours), they become a segment of their own that register joins to
        # the cut leg, and the other chain is taken for the trunk
        nb = np.unique(W[give].indices) if give.size else np.zeros(0, np.int64)
        nb = nb[segid[nb] != c]
        free = float(np.mean(segid[nb] == -1)) if nb.size else 1.0
        if seen is not None:
            seen.append((int(c), int(k_cut), rise, free))
        if free < p.runon_min_free_contact:
            continue
        segid[give] = -1
        site[give] = np.nan
        if give.size == 0:
            continue
        out.append((int(c), int(k_cut), int(give.size)))
    return out
