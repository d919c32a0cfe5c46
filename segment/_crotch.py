"""A leg chain cut back at the crotch is given its nodes back (``crotch_keep``, departure AB).

Departure Z (``runon_cut``, ``segment/_run_on.py``) cuts a grown Type 1 chain
where the body's cross-section widens past it for the rest of the chain: off a
lattice aligned with the body, a leg's eigen-curve runs on past the crotch up
the pelvis. A leg that stops near the hip joint shows the same widening: past
the crotch the slab normal to the leg holds both thighs, 3.4-5.3 x one
thigh's section with the chain holding 0.3-0.5 of it. On the narrow-hipped
subject 2 (T, A, reach up) and subject 3 that stretch is 25-30 % of the chain
and Z cuts legs that hold no trunk voxel: 86-199 nodes a leg, 79-100 % leg,
given to the trunk, where neither O nor S takes them back (off the lattice the
body's depth there exceeds the thigh's tube by 0.75-1.5 node spacings, as
much as the pelvis's).

What tells the two apart is the *other leg*. At the crotch, the slab's piece
holds the partner chain too (0.33-0.49 of each wide bin's section, to the
chain's end); a chain that ran on into the pelvis leaves its partner behind:
it has wide bins in which no other grown chain lies (T pose, default subject,
shifted 1 cm: four of its last bins). Both legs may run on side by side (the
same T pose: the shorter chain's wide bins all hold the longer one), so a
chain whose wide bins are all shared is given back its nodes only when every
chain it shares them with is not itself running on alone.

Off by default (``crotch_keep``): the two development lattices are mirror-
symmetric (the legs are cut alike); on held-out lattices both legs can climb
the pelvis side by side, each in the other's slab, and the rule undoes those
real run-ons (walk at (1.7, 0.4, 1.1) cm, reach_up s2 at 1.44 cm).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ._params import SegmentParams
from ._run_on import cross_section_profile


def _shared_bins(X: np.ndarray, W: sp.csr_matrix, segid: np.ndarray, chain: int, order: np.ndarray,
                 n_grown: int, k_cut: int, p: SegmentParams) -> tuple[bool, set]:
    """Whether the wide bins of a chain from ``k_cut`` on hold another grown chain, and which chains.

    The bins, planes and slab pieces are those of ``cross_section_profile`` (departure Z); a bin is wide when
    its piece exceeds ``runon_stay_ratio`` x the chain's own largest section over its free half, and shared
    when other grown chains' nodes are at least ``crotch_min_share`` of the piece. The first value is True
    when at least ``crotch_shared_bins`` of the wide bins are shared; the chains are those in the shared bins.
    """
    n_bins = max(4, int(round(1 / p.runon_step_fraction)))
    pieces: list = []
    # Z's sections (areas; a common scale, so the ratios below are those of node counts)
    body, own, _, _ = cross_section_profile(X, W, order, n_bins, p.runon_slab_half, pieces)
    share = np.zeros(n_bins)
    partners: list = [set() for _ in range(n_bins)]
    for i, piece in enumerate(pieces):
        sg = segid[piece]
        other = (sg >= 0) & (sg < n_grown) & (sg != chain)
        share[i] = other.mean() if piece.size else 0.0
        partners[i] = set(np.unique(sg[other]).tolist())
    ref = own[: n_bins // 2].max()
    wide = np.flatnonzero(body[k_cut:] > p.runon_stay_ratio * ref) + k_cut
    if wide.size == 0:
        return False, set()
    shared = share[wide] >= p.crotch_min_share
    return bool(shared.mean() >= p.crotch_shared_bins), set().union(*(partners[i] for i in wide[shared]))


def keep_crotch_cuts(idx: np.ndarray, W: sp.csr_matrix, segid_before: np.ndarray, site_before: np.ndarray,
                     segid: np.ndarray, site: np.ndarray, cuts: list, n_grown: int, p: SegmentParams) -> list:
    """Undo the run-on cuts (departure Z) of chains that stopped at the crotch beside their partner.

    Parameters
    ----------
    idx : (n, 3) int
        Grid index of each node.
    W : (n, n) sparse
        The grid graph of the nodes.
    segid_before, site_before : (n,) int64, (n,) float64
        Segment id and site value per node before Z's cuts.
    segid, site : (n,) int64, (n,) float64
        The same after Z's cuts; modified in place (a chain kept gets its given-back nodes again).
    cuts : list of (int, int, int)
        Z's ``info["runon_cut"]``: (chain id, bin cut at, nodes given back).
    n_grown : int
        Ids below this are grown chains.
    p : SegmentParams
        ``crotch_min_share`` and Z's ``runon_*`` fields.

    Returns
    -------
    list of (int, int)
        (chain id, nodes given back to it) per chain whose cut was undone.
    """
    if not cuts or idx.shape[1] != 3:
        return []
    X = idx.astype(np.float64)
    verdict = {}
    for c, k_cut, _ in cuts:
        nodes = np.flatnonzero(segid_before == c)
        order = nodes[np.argsort(site_before[nodes], kind="stable")]
        verdict[c] = _shared_bins(X, W, segid_before, c, order, n_grown, k_cut, p)
    out = []
    for c, _, _ in cuts:
        shared, partners = verdict[c]
        # a crotch is mutual: each partner was cut there too, and is not running on alone into the pelvis (a
        # chain that ran on beside this one: T pose, default subject, shifted 1 cm); an oblique slab that only
        # catches the other thigh (run s2: the partner is not wide anywhere) is no crotch
        if not shared or not partners or any(q not in verdict or not verdict[q][0] for q in partners):
            continue
        back = (segid_before == c) & (segid == -1)
        segid[back] = c
        site[back] = site_before[back]
        out.append((int(c), int(back.sum())))
    return out
