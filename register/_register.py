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

import math
import time

import numpy as np

from capture import EigenbodyError
from segment import ChainEnd, Segmentation

from ._chains import Chain, build_chains, connection_table
from ._joints import estimate_joints, skeleton_of
from ._labels import _spacing, fill_labels
from ._model import BodyModel, default_body_model
from ._params import RegisterParams
from ._records import Candidate, Registration
from ._refine import refine_junction_labels
from ._sides import decide_sides
from ._split import repair_curves, split_t_junctions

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
        # world-up term per (part, chain, orientation): the chain's chord from
        # end 0 to end 1, as a cosine with world +z
        self.rise = {p.name: p.rise for p in model.parts if p.rise is not None}
        self.chord_up = []
        for c in chains:
            a = seg.segments[c.ends[0].segment_id].ends_world[c.ends[0].end]
            b = seg.segments[c.ends[1].segment_id].ends_world[c.ends[1].end]
            d = np.asarray(b, float) - np.asarray(a, float)
            n = float(np.linalg.norm(d))
            self.chord_up.append(float(d[2]) / n if n > 1e-9 and np.isfinite(n) else 0.0)

    def upright(self, name: str, ck: int, o: int) -> float:
        """log of the world-up prior of chain ``ck`` as part ``name``, proximal end ``o``."""
        r = self.rise.get(name)
        if r is None or self.params.upright_weight == 0:
            return 0.0
        c = self.chord_up[ck] if o == 0 else -self.chord_up[ck]
        z = (c - r.mean) / r.sigma
        return -0.5 * self.params.upright_weight * z * z

    def stature_of(self, assigned: dict[str, tuple[int, int]]) -> float:
        """Stature fitted to the assigned chain lengths (weighted mean of log ratios)."""
        num = den = 0.0
        for name, (ck, _o) in assigned.items():
            lm, ls, _tm, _ts = self.prior[name]
            num += (self.log_len[ck] - lm) / (ls * ls)
            den += 1.0 / (ls * ls)
        return math.exp(num / den)

    def score(self, assigned: dict[str, tuple[int, int]], attach: dict[str, float],
              detail: bool = False):
        """log P of a complete candidate (and its Candidate record when ``detail``)."""
        p = self.params
        prior = self.prior
        num = den = 0.0
        for name, (ck, _o) in assigned.items():
            lm, ls, _tm, _ts = prior[name]
            w = 1.0 / (ls * ls)
            num += w * (self.log_len[ck] - lm)
            den += w
        log_s = num / den
        stature = math.exp(log_s)
        logp = 0.0
        junction_of: dict[int, object] = {}
        internal: set[tuple[int, int]] = set()
        used: set[int] = set()
        part_terms = {}
        for name, (ck, o) in assigned.items():
            spec = self.parts[name]
            lm, ls, tm, ts = prior[name]
            zl = (self.log_len[ck] - log_s - lm) / ls
            zt = (self.log_thick[ck] - log_s - tm) / ts
            lp = -0.5 * (zl * zl + zt * zt)
            lu = self.upright(name, ck, o)
            logp += lp + lu + self.log_join[ck]
            ends = self.chain_ends[ck]
            junction_of[ends[o]] = spec.proximal_junction
            junction_of[ends[1 - o]] = spec.distal_junction
            for x, y in self.chain_joins[ck]:
                internal.add((min(x, y), max(x, y)))
                junction_of.setdefault(x, None)
                junction_of.setdefault(y, None)
            used |= self.chain_segs[ck]
            if detail:
                c = self.chains[ck]
                part_terms[name] = {
                    "segments": list(c.segment_ids),
                    "proximal_end": [c.ends[o].segment_id, c.ends[o].end],
                    "chain": ck, "orientation": o,
                    "length_m": c.length_m, "thickness_m": c.thickness_m,
                    "z_length": zl, "z_thickness": zt, "p": math.exp(lp),
                    "p_upright": math.exp(lu),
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
            "stature_m": stature, "parts": part_terms, "attach": dict(attach), "contacts": contacts,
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


def _enumerate(scorer: _Scorer, model: BodyModel, params: RegisterParams):
    order = model.part_order()
    chains = scorer.chains
    mirror_second = {r: l for l, r in model.mirror_pairs()}
    raw: list[tuple[float, dict, dict]] = []
    state = {"truncated": False, "nodes": 0, "pruned": 0, "best": -math.inf}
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
    log_missing = scorer.log_missing
    margin = params.prune_log10_ratio * math.log(10)
    slack = params.prune_part_slack
    state["log_s"] = None  # log stature of the best candidate so far

    def part_term(name: str, ck: int) -> float:
        if state["log_s"] is None:
            return 0.0
        lm, ls, tm, ts = scorer.prior[name]
        zl = (scorer.log_len[ck] - state["log_s"] - lm) / ls
        zt = (scorer.log_thick[ck] - state["log_s"] - tm) / ts
        return min(0.0, -0.5 * (zl * zl + zt * zt) + slack)

    def rec(i: int, assigned: dict, attach: dict, used: set, at_junction: dict, bound: float):
        state["nodes"] += 1
        if len(raw) >= params.max_candidates:
            state["truncated"] = True
            return
        if bound < state["best"] - margin:
            state["pruned"] += 1
            return
        if i == len(order):
            if assigned:
                lp = scorer.score(assigned, attach)
                raw.append((lp, dict(assigned), dict(attach)))
                if lp > state["best"]:
                    state["best"] = lp
                    state["log_s"] = math.log(scorer.stature_of(assigned))
            return
        name = order[i]
        spec = scorer.parts[name]
        if i == 0:
            options = [(c.key, o, 1.0) for c in chains for o in (0, 1)]
        else:
            found: dict[tuple[int, int], float] = {}
            for m in at_junction.get(spec.proximal_junction, ()):
                for other, pc in by_end.get(m, ()):
                    for ck, o in chains_at.get(other, ()):
                        if used.isdisjoint(scorer.chain_segs[ck]) and pc > found.get((ck, o), 0.0):
                            found[(ck, o)] = pc
            options = [(ck, o, pc) for (ck, o), pc in found.items()]
        if name in mirror_second:
            partner = mirror_second[name]
            if partner not in assigned:
                options = []  # canonical: the first of a pair is assigned before the second
            else:
                options = [op for op in options if op[0] > assigned[partner][0]]
        # most probable first, so that the bound bites early
        options.sort(key=lambda op: (-op[2] * chains[op[0]].join_probability, op[0], op[1]))
        for ck, o, pa in options:
            assigned[name] = (ck, o)
            if i > 0:
                attach[name] = pa
            ends = scorer.chain_ends[ck]
            added = []
            for j, e in ((spec.proximal_junction, ends[o]), (spec.distal_junction, ends[1 - o])):
                if j is not None:
                    at_junction.setdefault(j, []).append(e)
                    added.append(j)
            step = (math.log(max(pa, 1e-300)) + scorer.log_join[ck] + part_term(name, ck)
                    + scorer.upright(name, ck, o))
            rec(i + 1, assigned, attach, used | scorer.chain_segs[ck], at_junction, bound + step)
            for j in added:
                at_junction[j].pop()
            del assigned[name]
            attach.pop(name, None)
        if i > 0:  # the part is missing
            rec(i + 1, assigned, attach, used, at_junction, bound + log_missing)

    rec(0, {}, {}, set(), {}, 0.0)
    best = max((r[0] for r in raw), default=-math.inf)
    kept = [r for r in raw if r[0] >= best - margin]
    state["dropped"] = len(raw) - len(kept)
    out = [scorer.score(a, t, detail=True) for _lp, a, t in kept]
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
    if not seg.ok:
        return _fail(seg, model, f"segmentation failed, nothing to register: {seg.message}", info)
    if not seg.segments:
        return _fail(seg, model, "segmentation has no segments, nothing to register", info)

    seg, repair_notes = repair_curves(seg)
    seg, split_origin, split_notes = split_t_junctions(seg, params)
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
    joints = estimate_joints(model, skel, stature, params)
    labels, refine_info = refine_junction_labels(pts, labels, model, skel, joints, stature, params,
                                                 seg.node_index, _spacing(seg))
    missing = tuple(best.terms["missing"])
    merged = {k: v for k, v in best.terms["parts"].items() if len(v["segments"]) > 1}
    leftover = sorted(best.terms["leftover"])
    msg = [f"registered {len(best.assignment)}/{len(model.parts)} parts of {model.name!r} from "
           f"{len(seg.segments)} segments; P = {best.probability:.3g} (best of {len(cands)}"
           f"{', search truncated' if state['truncated'] else ''})"]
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
        msg.append(f"segments left out: {leftover} ({fill_info['absorbed_segments']} absorbed into "
                   "neighbouring parts)")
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
    msg.append(sides["message"])
    info.update(
        seconds=time.perf_counter() - t0, seconds_enumerate=t_enum - t0, fill=fill_info,
        axes={k: sides[k].tolist() for k in ("up", "forward", "left") if sides[k] is not None},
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
