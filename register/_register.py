"""Probabilistic registration of segmented chains to a body graph (paper Section 3, Eq. 1).

A candidate assigns to each part of the model a chain (a segment, or segments
merged end to end) and an orientation (which chain end is proximal), or marks
the part missing. Its probability is Eq. 1,

    P = prod_i P[b_i = s_j] * P[node connections],

with the factors

- part terms ``P[b_i = s_j] = exp(-(z_len**2 + z_thick**2) / 2)``, the
  log-normal priors of the model evaluated at the candidate's own stature
  (fitted to the assigned chain lengths, so the priors are scale-free);
- attachment terms: the end-graph probability that the part's proximal end
  joins its junction (the best connection to a part already at that junction);
- contact terms: an end connection the candidate does not use as a joint is a
  contact (pseudo joint), ``max(1 - p, floor)``, cheap when a Type 2
  (breakable) segment is involved;
- merge terms: the probability of each connection used to merge segments;
- missing-part and left-over-segment penalties (``RegisterParams``).

Enumeration is depth-first over the parts in the model's order (root first):
the root tries every chain in both orientations; every other part only the
chains whose proximal end connects (p >= ``min_connection_probability``) to
an end already at its junction, plus "missing". Chains that share a segment
exclude each other. Mirrored pairs are enumerated once (the left/right
naming is decided afterwards from geometry, see ``_sides``).
"""

from __future__ import annotations

import heapq
import math
import time

import numpy as np

from capture import EigenbodyError
from segment import ChainEnd, Segmentation

from ._chains import Chain, build_chains, connection_table
from ._hidden import recover_hidden_arms
from ._joints import estimate_joints, folded_limb_joints, skeleton_of
from ._joints import joint_scale as joint_scale_of
from ._labels import _spacing, fill_labels, proximal_fill
from ._model import BodyModel, default_body_model
from ._params import RegisterParams
from ._raised import recover_raised_arms
from ._records import Candidate, Registration
from ._refine import refine_junction_labels
from ._sides import decide_sides
from ._split import cut_free_ends, repair_curves, split_t_junctions

__all__ = ["register"]

#: Runners-up whose left/right names are also decided geometrically (the rest keep the
#: enumeration's canonical naming; the report says which).
_RENAME_TOP = 5


def _check_input(segmentation) -> None:
    if not isinstance(segmentation, Segmentation):
        raise EigenbodyError(
            f"register: segmentation must be a segment.Segmentation, found {type(segmentation).__name__}"
        )
    n = len(segmentation.segments)
    for i, s in enumerate(segmentation.segments):
        if s.segment_id != i:
            raise EigenbodyError(f"register: segmentation.segments[{i}].segment_id is {s.segment_id}, "
                                 f"expected {i}")
        c = np.asarray(s.curve_world)
        if c.ndim != 2 or c.shape[1] != 3 or len(c) < 1:
            raise EigenbodyError(f"register: segment {i}: curve_world must be (s, 3), found shape "
                                 f"{c.shape}")
        if len(np.asarray(s.nodes)) == 0:
            raise EigenbodyError(f"register: segment {i} has no nodes")
    for c in segmentation.end_graph.connections:
        for e in (c.a, c.b):
            if not (0 <= e.segment_id < n and e.end in (0, 1)):
                raise EigenbodyError(f"register: end graph names {e}, but there are {n} segments")
        if not (0.0 <= c.probability <= 1.0):
            raise EigenbodyError(f"register: connection {c.a}-{c.b} has probability {c.probability}, "
                                 "expected [0, 1]")
    core = getattr(segmentation, "core", None)
    if core is not None:
        if core.n_nodes != segmentation.n_nodes:
            raise EigenbodyError(f"register: segmentation.core has {core.n_nodes} nodes, the segmentation "
                                 f"{segmentation.n_nodes}; expected the same nodes")
        _check_input(core)


def _eid(e: ChainEnd) -> int:
    return 2 * e.segment_id + e.end


class _Scorer:
    """Scores complete candidates; holds the per-run tables (ends as ints ``2 * segment + end``)."""

    def __init__(self, seg: Segmentation, model: BodyModel, params: RegisterParams,
                 chains: list[Chain], conn: dict[frozenset, float]):
        self.seg, self.model, self.params, self.chains = seg, model, params, chains
        self.parts = {p.name: p for p in model.parts}
        self.log_len = [math.log(max(c.length_m, 1e-9)) for c in chains]
        self.log_thick = [math.log(max(c.thickness_m, 1e-9)) for c in chains]
        self.seg_len = [float(s.length_m) for s in seg.segments]
        self.breakable = [bool(b) for b in seg.end_graph.breakable] + [False] * max(
            0, len(seg.segments) - len(seg.end_graph.breakable))
        for i, s in enumerate(seg.segments):
            if s.seg_type == 2:
                self.breakable[i] = True
        self.chain_segs = [frozenset(c.segment_ids) for c in chains]
        self.chain_ends = [(_eid(c.ends[0]), _eid(c.ends[1])) for c in chains]
        self.chain_joins = [[(_eid(x), _eid(y)) for x, y in c.joins] for c in chains]
        self.log_join = [math.log(max(c.join_probability, 1e-300)) for c in chains]
        # connections as (end a, end b, p, log contact factor)
        self.conn = []
        for k, pc in conn.items():
            x, y = sorted(_eid(e) for e in k)
            brk = self.breakable[x // 2] or self.breakable[y // 2]
            f = max(1.0 - pc, params.break_floor if brk else params.contact_floor)
            self.conn.append((x, y, pc, math.log(max(f, 1e-300)), f))
        self.prior = {p.name: (math.log(p.length.median_ratio), p.length.sigma,
                               math.log(p.thickness.median_ratio), p.thickness.sigma)
                      for p in model.parts}
        self.log_missing = math.log(max(params.missing_part_probability, 1e-300))
        # the stature the body's volume implies (independent of the assignment), see
        # volume_stature; its weight in every candidate's stature fit is 1 / sigma**2
        self.log_s_volume, self.w_volume = volume_stature(seg, model, params)
        # world-up term per (part, chain, orientation): the chain's chord from
        # end 0 to end 1, as a cosine with world +z
        self.rise = {p.name: p.rise for p in model.parts if p.rise is not None}
        self.chord_up = []
        self.chord_vec = []
        for c in chains:
            a = seg.segments[c.ends[0].segment_id].ends_world[c.ends[0].end]
            b = seg.segments[c.ends[1].segment_id].ends_world[c.ends[1].end]
            d = np.asarray(b, float) - np.asarray(a, float)
            n = float(np.linalg.norm(d))
            ok = n > 1e-9 and np.isfinite(n)
            self.chord_up.append(float(d[2]) / n if ok else 0.0)
            self.chord_vec.append(d / n if ok else np.zeros(3))
        # volume share of each chain (its nodes over all nodes) and the parts' priors on it
        self.vol = {p.name: (math.log(p.volume.median_ratio), p.volume.sigma) for p in model.parts
                    if p.volume is not None}
        n_nodes = max(int(seg.n_nodes), 1)
        seg_nodes = [len(np.asarray(s.nodes)) for s in seg.segments]
        self.log_share = [math.log(max(sum(seg_nodes[sg] for sg in c.segment_ids), 1) / n_nodes)
                          for c in chains]
        self.align = {p.name: p.align for p in model.parts[1:] if p.align is not None}

    def volume(self, name: str, ck: int) -> float:
        """log of the volume-share prior of chain ``ck`` as part ``name`` (0 without one)."""
        v = self.vol.get(name)
        if v is None or self.params.volume_weight == 0:
            return 0.0
        z = (self.log_share[ck] - v[0]) / v[1]
        return -0.5 * self.params.volume_weight * z * z

    def aligned(self, name: str, ck: int, o: int, rck: int, ro: int) -> float:
        """log of the alignment prior of chain ``ck`` (proximal end ``o``) as part ``name``,
        the root being chain ``rck`` with proximal end ``ro`` (0 without a prior)."""
        a = self.align.get(name)
        if a is None or self.params.align_weight == 0:
            return 0.0
        c = float(self.chord_vec[ck] @ self.chord_vec[rck])
        if (o == 1) != (ro == 1):
            c = -c
        z = (c - a.mean) / a.sigma
        return -0.5 * self.params.align_weight * z * z

    def upright(self, name: str, ck: int, o: int) -> float:
        """log of the world-up prior of chain ``ck`` as part ``name``, proximal end ``o``."""
        r = self.rise.get(name)
        if r is None or self.params.upright_weight == 0:
            return 0.0
        c = self.chord_up[ck] if o == 0 else -self.chord_up[ck]
        z = (c - r.mean) / r.sigma
        return -0.5 * self.params.upright_weight * z * z

    def stature_of(self, assigned: dict[str, tuple[int, int]]) -> float:
        """Stature fitted to the assigned chain lengths and the body's volume.

        The weighted mean of the log stature each chain's length implies
        (``log(length) - log(median_ratio)``, weight ``1 / sigma**2``) and the
        log stature of the volume (weight ``1 / stature_volume_sigma**2``).
        """
        return math.exp(self._log_stature(assigned))

    def _log_stature(self, assigned, volume: bool = True) -> float:
        num = self.w_volume * self.log_s_volume if volume else 0.0
        den = self.w_volume if volume else 0.0
        for name, (ck, _o) in assigned.items():
            lm, ls, _tm, _ts = self.prior[name]
            num += (self.log_len[ck] - lm) / (ls * ls)
            den += 1.0 / (ls * ls)
        return num / den if den > 0 else self.log_s_volume

    def interior_junctions(self, ck: int, o: int) -> list[tuple[str, int]]:
        """The root chain's join ends that stand at a junction for the contact terms
        (``interior_joins_at_junction``): those of interior_attachments."""
        p = self.params
        if not p.interior_joins_at_junction or p.interior_attach_factor <= 0:
            return []
        return interior_attachments([self.seg_len[sg] for sg, _rev in self.chains[ck].pieces],
                                    self.chain_joins[ck], o, self.model.root, p)

    def score(self, assigned: dict[str, tuple[int, int]], attach: dict[str, float],
              detail: bool = False):
        """log P of a complete candidate (and its Candidate record when ``detail``)."""
        p = self.params
        prior = self.prior
        log_s = self._log_stature(assigned)
        stature = math.exp(log_s)
        logp = 0.0
        junction_of: dict[int, object] = {}
        internal: set[tuple[int, int]] = set()
        used: set[int] = set()
        part_terms = {}
        root = assigned.get(self.model.root.name)
        for name, (ck, o) in assigned.items():
            spec = self.parts[name]
            lm, ls, tm, ts = prior[name]
            zl = (self.log_len[ck] - log_s - lm) / ls
            zt = (self.log_thick[ck] - log_s - tm) / ts
            lp = -0.5 * (zl * zl + zt * zt)
            lu = self.upright(name, ck, o)
            lv = self.volume(name, ck)
            la = self.aligned(name, ck, o, *root) if root is not None and name in self.align else 0.0
            logp += lp + lu + lv + la + self.log_join[ck]
            ends = self.chain_ends[ck]
            junction_of[ends[o]] = spec.proximal_junction
            junction_of[ends[1 - o]] = spec.distal_junction
            for x, y in self.chain_joins[ck]:
                internal.add((min(x, y), max(x, y)))
                junction_of.setdefault(x, None)
                junction_of.setdefault(y, None)
            if name == self.model.root.name:
                for j, e in self.interior_junctions(ck, o):
                    junction_of[e] = j
            used |= self.chain_segs[ck]
            if detail:
                c = self.chains[ck]
                part_terms[name] = {
                    "segments": list(c.segment_ids),
                    "proximal_end": [c.ends[o].segment_id, c.ends[o].end],
                    "chain": ck, "orientation": o,
                    "length_m": c.length_m, "thickness_m": c.thickness_m,
                    "z_length": zl, "z_thickness": zt, "p": math.exp(lp),
                    "p_upright": math.exp(lu), "p_volume": math.exp(lv),
                    "volume_share": math.exp(self.log_share[ck]), "p_align": math.exp(la),
                    "turn_deg": c.max_turn_deg,
                }
        for pa in attach.values():
            logp += math.log(max(pa, 1e-300))
        contacts = []
        for x, y, pc, lf, f in self.conn:
            if x not in junction_of or y not in junction_of or (x, y) in internal:
                continue
            jx = junction_of[x]
            if jx is not None and jx == junction_of[y]:
                continue
            logp += lf
            if detail:
                contacts.append({"a": [x // 2, x % 2], "b": [y // 2, y % 2], "p": pc, "factor": f})
        leftover = {}
        scale = p.leftover_length_ratio * stature
        for sid, L in enumerate(self.seg_len):
            if sid not in used:
                logp -= L / scale
                if detail:
                    leftover[sid] = math.exp(-L / scale)
        n_missing = len(self.prior) - len(assigned)
        logp += n_missing * self.log_missing
        if not detail:
            return logp
        terms = {
            "stature_m": stature, "chain_scale_m": math.exp(self._log_stature(assigned, False)),
            "parts": part_terms, "attach": dict(attach), "contacts": contacts,
            "leftover": leftover, "missing": [n for n in self.prior if n not in assigned],
            "merges": {n: self.chains[ck].join_probability for n, (ck, _o) in assigned.items()
                       if self.chains[ck].joins},
            "log10_p": logp / math.log(10),
        }
        assignment = {}
        for name, (ck, o) in assigned.items():
            prox = self.chains[ck].ends[o]
            assignment[name] = (prox.segment_id, -1 if name == self.model.root.name else prox.end)
        return Candidate(assignment=assignment, probability=logp, terms=terms)


def volume_stature(seg: Segmentation, model: BodyModel, params: RegisterParams) -> tuple[float, float]:
    """(log stature implied by the volume of the segmented nodes, its weight ``1 / sigma**2``).

    The body model's priors predict a body's volume at stature ``S``: each part
    a solid cylinder of length ``length.median_ratio * S`` and radius
    ``sqrt(2) * thickness.median_ratio * S`` (a segment's thickness is the
    median distance of its voxels to its curve, ``r / sqrt(2)`` for a solid
    cylinder), so ``V = S**3 * sum_i 2 pi t_i**2 l_i``. The nodes' volume
    (count times voxel volume) then gives ``S = (V / sum)**(1/3) /
    stature_volume_fill``. Unlike the chain lengths this does not depend on
    which chain plays which part, nor shrink when chains stop short of the
    junctions, nor change with the pose. Weight 0 (``stature_volume_sigma =
    0``, or no nodes) leaves the stature to the chain lengths.
    """
    sigma = params.stature_volume_sigma
    ratio = sum(2.0 * math.pi * p.thickness.median_ratio ** 2 * p.length.median_ratio
                for p in model.parts)
    n = int(seg.n_nodes)
    if sigma <= 0 or n == 0 or ratio <= 0:
        return 0.0, 0.0
    volume = n * _spacing(seg) ** 3
    if not (volume > 0 and math.isfinite(volume)):
        return 0.0, 0.0
    log_s = math.log(volume / ratio) / 3.0 - math.log(max(params.stature_volume_fill, 1e-9))
    return log_s, 1.0 / (sigma * sigma)


def interior_attachments(piece_lengths_m, joins, proximal_end: int, spec,
                         params: RegisterParams) -> list[tuple[str, int]]:
    """Attachment points inside the root's chain (``interior_attach_factor``).

    Parameters
    ----------
    piece_lengths_m : sequence of float
        Lengths of the chain's pieces, from chain end 0, metres.
    joins : sequence of (int, int)
        The end ids joined between consecutive pieces.
    proximal_end : int
        The chain end (0 or 1) at the root's proximal junction.
    spec : PartSpec
        The root part.

    Returns
    -------
    list of (junction name, end id)
        Both end ids of each join in the distal half of the chain (by arc
        length) under the distal junction; with ``interior_attach_both_ends``
        those in the proximal half under the proximal junction.
    """
    lens = [float(x) for x in piece_lengths_m]
    total = sum(lens)
    out = []
    for k, (x, y) in enumerate(joins):
        arc0 = sum(lens[: k + 1])
        from_prox = arc0 if proximal_end == 0 else total - arc0
        j = spec.distal_junction if from_prox >= 0.5 * total else (
            spec.proximal_junction if params.interior_attach_both_ends else None)
        if j is not None:
            out += [(j, x), (j, y)]
    return out


def _enumerate(scorer: _Scorer, model: BodyModel, params: RegisterParams):
    """Depth-first branch and bound over the parts in model order (see the module docstring).

    Returns (candidates within ``prune_log10_ratio`` decades of the best, at most
    ``max_candidates`` of them, as detailed Candidate records; search statistics).

    The bound of a partial assignment is the sum of its exact factors so far
    (attachments, merges, world-up terms, the contacts among the ends already
    assigned, missing parts), its prior terms at the volume's stature
    (loosened by ``prune_part_slack``), and for each part still to assign the
    best factor it can still get (its best available option, or missing);
    plus a bound on the left-out segments' cost. A branch is cut when that
    is below the best found minus the margin, or below the last of a full
    list.
    """
    order = model.part_order()
    n_parts = len(order)
    chains = scorer.chains
    mirror_second = {r: l for l, r in model.mirror_pairs()}
    mirror_first = {l: r for l, r in model.mirror_pairs()}
    raw: list[tuple[float, int, dict, dict]] = []  # min-heap of the best candidates
    state = {"truncated": False, "nodes": 0, "pruned": 0, "best": -math.inf, "complete": 0,
             "displaced": 0}
    # for the attachment search: end -> [(other end, p)], and end -> chains having it as an end
    by_end: dict[int, list[tuple[int, float]]] = {}
    for x, y, pc, _lf, _f in scorer.conn:
        if pc >= params.min_connection_probability:
            by_end.setdefault(x, []).append((y, pc))
            by_end.setdefault(y, []).append((x, pc))
    chains_at: dict[int, list[tuple[int, int]]] = {}
    for c in chains:
        for o in (0, 1):
            chains_at.setdefault(scorer.chain_ends[c.key][o], []).append((c.key, o))
    # every connection, for the contact terms: end -> [(other end, log contact factor)]
    conn_at: dict[int, list[tuple[int, float]]] = {}
    for x, y, _pc, lf, _f in scorer.conn:
        conn_at.setdefault(x, []).append((y, lf))
        conn_at.setdefault(y, []).append((x, lf))
    jof: dict[int, object] = {}  # end -> junction (None: a merge end) of the ends assigned so far
    log_missing = scorer.log_missing
    margin = params.prune_log10_ratio * math.log(10)
    slack = params.prune_part_slack
    # log stature for the bound's prior terms: the volume's (known before any candidate
    # is complete) or, without it, that of the best candidate so far
    state["log_s"] = scorer.log_s_volume if scorer.w_volume > 0 else None

    def part_term(name: str, ck: int) -> float:
        if state["log_s"] is None:
            return 0.0
        lm, ls, tm, ts = scorer.prior[name]
        zl = (scorer.log_len[ck] - state["log_s"] - lm) / ls
        zt = (scorer.log_thick[ck] - state["log_s"] - tm) / ts
        return min(0.0, -0.5 * (zl * zl + zt * zt) + slack)

    def contact_cost(ck: int, o: int, spec) -> tuple[float, dict]:
        """log of the contact factors a chain adds: connections between its ends and the
        ends already assigned (final once both ends are assigned; Eq. 1's pseudo joints)."""
        ends = scorer.chain_ends[ck]
        new = {ends[o]: spec.proximal_junction, ends[1 - o]: spec.distal_junction}
        internal = set()
        for x, y in scorer.chain_joins[ck]:
            new.setdefault(x, None)
            new.setdefault(y, None)
            internal.add((min(x, y), max(x, y)))
        if spec.name == order[0]:
            for j, e in scorer.interior_junctions(ck, o):
                new[e] = j
        cost = 0.0
        for e, je in new.items():
            for other, lf in conn_at.get(e, ()):
                if other in new:
                    if other < e or (e, other) in internal:
                        continue  # each pair once; merge joins are not contacts
                    jo = new[other]
                elif other in jof:
                    jo = jof[other]
                else:
                    continue
                if je is not None and je == jo:
                    continue  # two ends at the same junction: a joint, not a contact
                cost += lf
        return cost, new

    # options of a part given the ends at its junction: [(value, chain, orientation, p_attach)],
    # best first; value = the option's factors known before the leaf (no contacts)
    opt_cache: dict[tuple, list] = {}

    def options_of(name: str, at_junction: dict) -> list:
        spec = scorer.parts[name]
        if name == order[0]:
            key = (name,)
        else:
            key = (name, tuple(at_junction.get(spec.proximal_junction, ())))
        got = opt_cache.get(key)
        if got is not None:
            return got
        if name == order[0]:
            found = {(c.key, o): 1.0 for c in chains for o in (0, 1)}
        else:
            found = {}
            for m in key[1]:
                f_m = interior_factor if m in interior else 1.0
                for other, pc in by_end.get(m, ()):
                    pc = pc * f_m
                    for ck, o in chains_at.get(other, ()):
                        if chains[ck].max_turn_deg > params.merge_max_turn_deg:
                            continue  # a limb does not double back on itself
                        if pc > found.get((ck, o), 0.0):
                            found[(ck, o)] = pc
        got = sorted(((math.log(max(pa, 1e-300)) + scorer.log_join[ck] + part_term(name, ck)
                       + scorer.upright(name, ck, o) + scorer.volume(name, ck), ck, o, pa)
                      for (ck, o), pa in found.items()),
                     key=lambda op: (-op[0], op[1], op[2]))
        opt_cache[key] = got
        return got

    masks = [sum(1 << sg for sg in scorer.chain_segs[c.key]) for c in chains]

    # interior attachment (interior_attach_factor): the joins inside the root's chain, each
    # an extra attachment point of the distal junction when it lies in the distal half of
    # the chain (by arc length; interior_attach_both_ends: the proximal half serves the
    # proximal junction)
    interior: set[int] = set()
    interior_factor = params.interior_attach_factor

    def interior_points(ck: int, o: int, spec) -> list[tuple[str, int]]:
        if interior_factor <= 0:
            return []
        return interior_attachments([scorer.seg_len[sg] for sg, _rev in chains[ck].pieces],
                                    scorer.chain_joins[ck], o, spec, params)

    def future(i: int, used: int, at_junction: dict) -> float:
        """Upper bound (log) of the factors parts order[i:] can still contribute."""
        h = 0.0
        rest = order[i:]
        for name in rest:
            spec = scorer.parts[name]
            if spec.proximal_junction not in at_junction:
                continue  # its junction comes with a later part: no bound but <= 1
            if name in mirror_second and mirror_second[name] in rest:
                continue  # bounded with its pair below
            pair = mirror_first.get(name) in rest
            # the best (and, for a pair, the second best on another chain) available option
            top = []
            for v, ck, _o, _pa in options_of(name, at_junction):
                if v <= log_missing:
                    break
                if not used & masks[ck] and (not top or ck != top[0][1]):
                    top.append((v, ck))
                    if len(top) == (2 if pair else 1):
                        break
            vals = [v for v, _ck in top] + [log_missing] * 2
            h += min(vals[0] + vals[1], 0.0) if pair else min(vals[0], 0.0)
        return h

    # leftover bound: a segment no chain uses costs L / (leftover_length_ratio * stature); the
    # parts still to assign can take at most one chain each, so the unused segments cost at
    # least their total minus the largest savings of that many available chains (the
    # stature loosened by a tenth of prune_part_slack in log units, as for the prior terms)
    if state["log_s"] is not None:
        # (capped: a huge slack, as in benchmarks/bench_register.py's brute force, overflowed)
        scale = params.leftover_length_ratio * math.exp(min(state["log_s"] + 0.1 * slack, 700.0))
        seg_cost = [L / scale for L in scorer.seg_len]
        chain_save = [sum(seg_cost[sg] for sg in scorer.chain_segs[c.key]) for c in chains]
        by_saving = [(chain_save[k], masks[k]) for k in
                     sorted(range(len(chains)), key=lambda k: -chain_save[k])]
    else:
        seg_cost = None

    def leftover_bound(i: int, used: int, used_cost: float) -> float:
        """-(a lower bound of the left-out segments' cost); ``used_cost``: that of ``used``."""
        if seg_cost is None:
            return 0.0
        total = state["all_cost"] - used_cost
        need = n_parts - i
        for save, mask in by_saving:
            if need == 0 or total <= 0:
                break
            if not used & mask:
                total -= save
                need -= 1
        return -max(total, 0.0)

    def threshold() -> float:
        """A branch whose bound is below this cannot enter the list: it is far behind the
        best (prune_log10_ratio) or behind the max_candidates-th best found."""
        t = state["best"] - margin
        if len(raw) >= params.max_candidates:
            t = max(t, raw[0][0])
        return t

    state["all_cost"] = sum(seg_cost) if seg_cost is not None else 0.0

    def rec(i: int, assigned: dict, attach: dict, used: int, used_cost: float, at_junction: dict,
            bound: float):
        state["nodes"] += 1
        if state["nodes"] > params.max_search_nodes:
            state["truncated"] = True
            return
        t = threshold()
        if i > 0 and bound + future(i, used, at_junction) + leftover_bound(i, used, used_cost) < t:
            state["pruned"] += 1
            return
        if i == n_parts:
            if assigned:
                lp = scorer.score(assigned, attach)
                state["complete"] += 1
                if lp < t:
                    return  # far behind the best, or not among the best max_candidates
                item = (lp, state["complete"], dict(assigned), dict(attach))
                if len(raw) >= params.max_candidates:
                    heapq.heapreplace(raw, item)
                    state["displaced"] += 1
                else:
                    heapq.heappush(raw, item)
                if lp > state["best"]:
                    state["best"] = lp
                    if scorer.w_volume <= 0:
                        state["log_s"] = math.log(scorer.stature_of(assigned))
            return
        name = order[i]
        spec = scorer.parts[name]
        options = options_of(name, at_junction)
        if name in mirror_second:
            partner = mirror_second[name]
            if partner not in assigned:
                options = []  # canonical: the first of a pair is assigned before the second
            else:
                options = [op for op in options if op[1] > assigned[partner][0]]
        # options come most probable first, so that the best is found early and the bound bites
        for value, ck, o, pa in options:
            if state["truncated"]:
                return
            if used & masks[ck]:
                continue
            contact, new_ends = contact_cost(ck, o, spec)
            if i > 0 and name in scorer.align:  # exact once the root is assigned (it is first)
                contact += scorer.aligned(name, ck, o, *assigned[order[0]])
            assigned[name] = (ck, o)
            if i > 0:
                attach[name] = pa
            added = []
            for j, e in ((spec.proximal_junction, scorer.chain_ends[ck][o]),
                         (spec.distal_junction, scorer.chain_ends[ck][1 - o])):
                if j is not None:
                    at_junction.setdefault(j, []).append(e)
                    added.append(j)
            if i == 0:
                for j, e in interior_points(ck, o, spec):
                    at_junction.setdefault(j, []).append(e)
                    interior.add(e)
                    added.append(j)
            jof.update(new_ends)
            rec(i + 1, assigned, attach, used | masks[ck],
                used_cost + (chain_save[ck] if seg_cost is not None else 0.0), at_junction,
                bound + value + contact)
            for e in new_ends:
                del jof[e]
            for j in reversed(added):
                interior.discard(at_junction[j].pop())
                if not at_junction[j]:
                    del at_junction[j]
            del assigned[name]
            attach.pop(name, None)
        if i > 0 and not state["truncated"]:  # the part is missing
            rec(i + 1, assigned, attach, used, used_cost, at_junction, bound + log_missing)

    rec(0, {}, {}, 0, 0.0, {}, 0.0)
    best = max((r[0] for r in raw), default=-math.inf)
    kept = [r for r in raw if r[0] >= best - margin]
    state["dropped"] = len(raw) - len(kept) + state["displaced"]
    out = [scorer.score(a, t, detail=True) for _lp, _n, a, t in kept]
    return out, state


def _normalise(cands: list[Candidate]) -> list[Candidate]:
    if not cands:
        return []
    logs = np.array([c.probability for c in cands])
    m = logs.max()
    w = np.exp(logs - m)
    w /= w.sum()
    order = np.argsort(-logs, kind="stable")
    return [Candidate(cands[i].assignment, float(w[i]), cands[i].terms) for i in order]


def _fail(seg: Segmentation, model: BodyModel, message: str, info: dict) -> Registration:
    return Registration(ok=False, message=message, labels=np.zeros(seg.n_nodes, np.uint8), best=None,
                        candidates=(), skeleton_world={}, joints_world={}, left_right_confident=False,
                        stature_m=float("nan"), missing_parts=model.part_names, info=info)


def register(segmentation: Segmentation, model: BodyModel | None = None,
             params: RegisterParams | None = None) -> Registration:
    """Register the chains of a segmentation to the parts of a body model.

    Parameters
    ----------
    segmentation : segment.Segmentation
        Segments with skeleton curves, lengths, thicknesses and the end graph.
    model : BodyModel, optional
        Defaults to :func:`register.default_body_model` (the six-part human).
    params : RegisterParams, optional

    Returns
    -------
    Registration
        The best candidate (Eq. 1), the runners-up, per-node part labels
        (``uint8``, 0 = unassigned), a skeleton per part (proximal to distal,
        world metres), joints (world metres), the estimated stature and the
        left/right confidence. ``ok`` is False (with the reason) when there is
        nothing to register; a registration with missing parts is ``ok`` and
        lists them in ``missing_parts`` and ``message``.

    Notes
    -----
    A segmentation whose junctions were re-decided (``segmentation.core`` is
    not None: segment's ``fork_chains``, ``junction_solids``) is registered
    on ``segmentation.core``, the chains as grown: their curves, lengths and
    thicknesses are what the body model's priors were measured on, and the
    junction labels re-decide the voxels at each joint themselves.
    ``info["segmentation_core"]`` is then True.

    Before the search, skeleton curves that leave their voxels are repaired
    and chains are cut at T-junctions (``register._split``); segment ids in
    the candidates then refer to ``info["split_segmentation"]`` (the input's
    ids otherwise), and ``info["split_from"][k]`` is the input segment piece
    ``k`` came from. ``info`` also holds the timing (``seconds``), the search
    size (``n_chains``, ``n_candidates``, ``search_nodes``,
    ``pruned_branches``), the label fill, the body axes and ``loop_backs``
    (parts whose Type 2 chain was broken at its distal end).
    """
    t0 = time.perf_counter()
    model = default_body_model() if model is None else model
    params = RegisterParams() if params is None else params
    if not isinstance(model, BodyModel):
        raise EigenbodyError(f"register: model must be a register.BodyModel, found {type(model).__name__}")
    if not isinstance(params, RegisterParams):
        raise EigenbodyError(f"register: params must be a register.RegisterParams, found "
                             f"{type(params).__name__}")
    _check_input(segmentation)
    seg = segmentation
    info: dict = {"model": model.name}
    if seg.core is not None:
        # the chains as grown: the junction re-decision (segment's O and S) is left to the junction labels
        # below, which re-decide the same voxels with the joints (docs/register.md, "Chains as grown")
        seg = seg.core
        info["segmentation_core"] = True
    if not seg.ok:
        return _fail(seg, model, f"segmentation failed, nothing to register: {seg.message}", info)
    if not seg.segments:
        return _fail(seg, model, "segmentation has no segments, nothing to register", info)

    seg, repair_notes = repair_curves(seg)
    seg, split_origin, split_notes = split_t_junctions(seg, params)
    seg, cut_origin, cut_notes = cut_free_ends(seg, params)
    split_origin = [split_origin[o] for o in cut_origin]
    split_notes = split_notes + cut_notes
    if repair_notes:
        info["repaired_segmentation"] = seg
    info["split_from"] = split_origin
    if split_notes:
        info["split_segmentation"] = seg
    conn, n_geo = connection_table(seg, params.geometric_link_probability,
                                   params.geometric_link_scale, params.min_connection_probability)
    info["geometric_links"] = n_geo
    chains = build_chains(seg, conn, params.merge_min_probability, params.merge_max_thickness_ratio,
                          params.max_merge_pieces)
    scorer = _Scorer(seg, model, params, chains, conn)
    raw, state = _enumerate(scorer, model, params)
    t_enum = time.perf_counter()
    cands = _normalise(raw)
    info.update(n_segments=len(seg.segments), n_chains=len(chains),
                n_merged_chains=len(chains) - len(seg.segments), n_candidates=len(cands),
                search_nodes=state["nodes"], pruned_branches=state["pruned"],
                dropped_improbable=state["dropped"],
                truncated=state["truncated"])
    if not cands:
        return _fail(seg, model, "no candidate registration: no chain could play the root part", info)
    best = cands[0]
    stature = float(best.terms["stature_m"])

    # geometry of the best candidate, before the left/right naming
    skel, part_nodes = skeleton_of(seg, model, best, chains)
    labels_idx, fill_info = fill_labels(seg, model, best, part_nodes, stature, params,
                                        split_origin)
    pts = np.asarray(seg.points_world, np.float64)
    part_points = {name: pts[labels_idx == i + 1] for i, name in enumerate(model.part_names)}
    sides = decide_sides(model, skel, part_points, stature, params)
    # apply the left/right decision to the best candidate (and rename in everything derived)
    rename = sides["rename"]
    best = _rename(best, rename)
    skel = {rename.get(k, k): v for k, v in skel.items()}
    ids = model.label_ids
    labels = np.zeros(seg.n_nodes, np.uint8)
    for name, idx in ((n, i) for i, n in enumerate(model.part_names)):
        labels[labels_idx == idx + 1] = ids[rename.get(name, name)]
    cands = [best] + [_rename_geometric(c, model, seg, chains, stature, params) if i < _RENAME_TOP else c
                      for i, c in enumerate(cands[1:])]
    # the joint rules are limb-length rules (a shoulder 0.33 "stature" back from the wrist), set
    # on synth's default proportions against the stature the chain lengths imply; they keep
    # that scale (the chain-only fit), which follows a subject's limbs where its proportions
    # differ (a child's limbs are shorter for its height), while stature_m is the better
    # estimate of the height (volume and chains)
    joint_scale = joint_scale_of(model, skel, {k: v["length_m"] for k, v in best.terms["parts"].items()},
                                 params)
    if not np.isfinite(joint_scale):
        joint_scale = float(best.terms.get("chain_scale_m", stature))
    joints = estimate_joints(model, skel, joint_scale, params, left_axis=sides["left"],
                             body_stature_m=stature)
    labels, refine_info = refine_junction_labels(pts, labels, model, skel, joints, stature, params,
                                                 seg.node_index, _spacing(seg))
    labels_unfilled = labels
    labels, fill_info["proximal_fill"] = proximal_fill(seg, labels, model, best.terms["parts"], skel,
                                                       stature, params)
    filled_pts = {n: pts[(labels == ids[n]) & (labels_unfilled != labels)]
                  for n in fill_info["proximal_fill"]}
    skel, joints, fill_info["proximal_fill_joints"] = folded_limb_joints(
        model, skel, joints, filled_pts, fill_info["proximal_fill"], seg.n_nodes, stature, params,
        left_axis=sides["left"])
    missing = tuple(best.terms["missing"])
    labels, skel, joints, hidden_info = recover_hidden_arms(pts, labels, model, skel, joints, missing,
                                                            sides["left"], stature, params)
    fill_info["hidden_arms"] = hidden_info
    labels, raised_info = recover_raised_arms(
        pts, labels, model, skel, joints,
        tuple(k for k in missing if not hidden_info.get(k, {}).get("recovered")), sides["left"],
        stature, params)
    fill_info["raised_arms"] = raised_info
    merged = {k: v for k, v in best.terms["parts"].items() if len(v["segments"]) > 1}
    leftover = sorted(best.terms["leftover"])
    msg = [f"registered {len(best.assignment)}/{len(model.parts)} parts of {model.name!r} from "
           f"{len(seg.segments)} segments; P = {best.probability:.3g} (best of {len(cands)}"
           f"{', search truncated at max_search_nodes: the best found may not be the most probable' if state['truncated'] else ''})"]
    if repair_notes:
        msg.append("bad skeleton curves in the segmentation: " + "; ".join(repair_notes))
    if split_notes:
        msg.append("chains cut at T-junctions (segment ids below refer to "
                   "info['split_segmentation']): " + "; ".join(split_notes))
    if missing:
        msg.append(f"missing parts: {', '.join(missing)} (low-probability registration)")
    if merged:
        msg.append("merged split chains: " + "; ".join(
            f"{k} = segments {v['segments']}" for k, v in merged.items()))
    if leftover:
        how = {}
        for sid, h in fill_info.get("leftover", {}).items():  # fill names parts before renaming
            name = h[len("absorbed into "):] if h.startswith("absorbed into ") else None
            how[sid] = f"absorbed into {rename.get(name, name)}" if name else h
        fill_info["leftover"] = how
        msg.append("segments left out (no part): " + ", ".join(
            f"{sid} ({seg.segments[sid].length_m:.2f} m, {how.get(sid, 'unlabelled')})"
            for sid in leftover))
    contact_ends = {tuple(c[k]) for c in best.terms["contacts"] for k in ("a", "b")}
    loops = []
    for name, t in best.terms["parts"].items():
        c = chains[t["chain"]]
        d = c.ends[1 - t["orientation"]]
        if name != model.root.name and (d.segment_id, d.end) in contact_ends \
                and c.breakable[1 - t["orientation"]]:
            loops.append(name)
    if best.terms["contacts"]:
        msg.append(f"{len(best.terms['contacts'])} end connection(s) treated as contacts (pseudo "
                   "joints)" + (f"; loop-back (Type 2) chains broken at their distal end: "
                                f"{', '.join(loops)}" if loops else ""))
    if fill_info["proximal_fill"]:
        msg.append("folded limbs (chain far shorter than its prior): root voxels near the chain's "
                   "proximal end relabelled: " + ", ".join(
                       f"{k} {v}" for k, v in fill_info["proximal_fill"].items())
                   + ("; hip and knee from the fill: " + ", ".join(fill_info["proximal_fill_joints"])
                      if fill_info["proximal_fill_joints"] else ""))
    recovered = [k for k, v in hidden_info.items() if v["recovered"]]
    if recovered:
        where = ("shoulder, elbow and wrist at the model's proportions" if params.hidden_arm_joints
                 else "labels only, its joints missing")
        msg.append("arm recovered from the trunk's side: model prior, not a chain: " + ", ".join(
            f"{k} ({hidden_info[k]['nodes']} trunk nodes relabelled; {where})" for k in recovered))
    raised = [k for k, v in raised_info.items() if v["recovered"]]
    if raised:
        msg.append("arm recovered from the head's side (raised onto the head): model prior, not a "
                   "chain: " + ", ".join(f"{k} ({raised_info[k]['nodes']} head nodes relabelled; "
                                         "labels only, its joints missing)" for k in raised))
    msg.append(sides["message"])
    info.update(
        seconds=time.perf_counter() - t0, seconds_enumerate=t_enum - t0, fill=fill_info,
        axes={k: sides[k].tolist() for k in ("up", "forward", "left") if sides[k] is not None},
        joint_scale_m=joint_scale, stature_volume_m=(math.exp(scorer.log_s_volume)
                                                     if scorer.w_volume > 0 else float("nan")),
        renamed_sides=dict(rename), loop_backs=loops, junction_refine=refine_info,
    )
    return Registration(
        ok=True, message="; ".join(msg), labels=labels, best=best, candidates=tuple(cands),
        skeleton_world=skel, joints_world=joints, left_right_confident=bool(sides["confident"]),
        stature_m=stature, missing_parts=missing, info=info,
    )


def _rename(c: Candidate, rename: dict[str, str]) -> Candidate:
    if not rename:
        return c
    terms = dict(c.terms)
    terms["parts"] = {rename.get(k, k): v for k, v in c.terms["parts"].items()}
    terms["attach"] = {rename.get(k, k): v for k, v in c.terms["attach"].items()}
    terms["missing"] = [rename.get(k, k) for k in c.terms["missing"]]
    return Candidate({rename.get(k, k): v for k, v in c.assignment.items()}, c.probability, terms)


def _rename_geometric(c: Candidate, model, seg, chains, stature, params) -> Candidate:
    """Runners-up get their left/right names from the same geometric rule (no labels needed)."""
    skel, nodes = skeleton_of(seg, model, c, chains)
    pts = np.asarray(seg.points_world, np.float64)
    sides = decide_sides(model, skel, {k: pts[v] for k, v in nodes.items()}, stature, params)
    return _rename(c, sides["rename"])
