"""Chains: the units the registration assigns to parts (one segment, or merged segments).

Segmentation can cut one body part in two (a limb cut at the elbow). A chain
is an ordered run of segments joined end to end through high-probability end
connections with compatible thickness; every single segment is also a chain.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from segment import ChainEnd, Segmentation

__all__ = ["Chain", "build_chains", "connection_table", "oriented_curve"]


@dataclass(frozen=True, eq=False)
class Chain:
    """One candidate chain.

    Attributes
    ----------
    key : int
        Index in the chain list (single segments first, in segment order).
    pieces : tuple of (segment_id, reversed)
        Segments from chain end 0 to chain end 1; ``reversed`` = walked from
        its end 1 to its end 0.
    ends : (ChainEnd, ChainEnd)
        The segment ends at chain end 0 and chain end 1.
    joins : tuple of (ChainEnd, ChainEnd)
        The connections used to merge consecutive pieces.
    join_probability : float
        Product of the probabilities of ``joins`` (1 for a single segment).
    length_m, thickness_m : float
        Arc length (pieces plus the gaps between them) and the length-weighted
        mean thickness.
    curve_world : (s, 3) float64
        Skeleton from chain end 0 to chain end 1.
    breakable : (bool, bool)
        Whether the piece at each chain end is a Type 2 (breakable) segment.
    max_turn_deg : float
        The largest turn of the curve at a join, degrees: the angle between
        the direction in which one piece arrives at the joined end and the
        one in which the next leaves its end (0 for a single segment; 180 a
        U-turn, two limbs side by side joined at their tips).
    """

    key: int
    pieces: tuple[tuple[int, bool], ...]
    ends: tuple[ChainEnd, ChainEnd]
    joins: tuple[tuple[ChainEnd, ChainEnd], ...]
    join_probability: float
    length_m: float
    thickness_m: float
    curve_world: np.ndarray
    breakable: tuple[bool, bool]
    max_turn_deg: float = 0.0

    @property
    def segment_ids(self) -> tuple[int, ...]:
        return tuple(s for s, _ in self.pieces)


def connection_table(seg: Segmentation, geometric_probability: float = 0.0,
                     geometric_scale: float = 1.0, min_probability: float = 0.0):
    """Connection probabilities between chain ends.

    Returns ``({frozenset({ChainEnd, ChainEnd}): probability}, n_geometric)``:
    the end graph's connections (the max if repeated), raised where needed
    to a weak 3-D proximity link ``geometric_probability * exp(-d**2 / (2 s**2))`` with
    ``s = geometric_scale * (thickness_a + thickness_b)`` when it reaches
    ``min_probability``.
    """
    out: dict[frozenset, float] = {}
    for c in seg.end_graph.connections:
        if c.a == c.b:
            continue
        k = frozenset((c.a, c.b))
        out[k] = max(out.get(k, 0.0), float(c.probability))
    n_geo = 0
    if geometric_probability > 0 and len(seg.segments) > 1:
        ends = [(ChainEnd(s.segment_id, e), np.asarray(s.ends_world[e], np.float64),
                 float(s.mean_thickness_m)) for s in seg.segments for e in (0, 1)]
        for i in range(len(ends)):
            for j in range(i + 1, len(ends)):
                a, pa, ta = ends[i]
                b, pb, tb = ends[j]
                if a.segment_id == b.segment_id:
                    continue
                k = frozenset((a, b))
                sig = geometric_scale * max(ta + tb, 1e-9)
                d = float(np.linalg.norm(pa - pb))
                p = geometric_probability * float(np.exp(-0.5 * (d / sig) ** 2))
                if p >= min_probability and p > out.get(k, 0.0):
                    out[k] = p
                    n_geo += 1
    return out, n_geo


def oriented_curve(curve: np.ndarray, reverse: bool) -> np.ndarray:
    return curve[::-1] if reverse else curve


def _arc(curve: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(curve, axis=0), axis=1))) if len(curve) > 1 else 0.0


def _make(key: int, seg: Segmentation, pieces, joins, conn) -> Chain:
    curves = []
    total_len = 0.0
    thick_w = 0.0
    for sid, rev in pieces:
        s = seg.segments[sid]
        c = oriented_curve(np.asarray(s.curve_world, np.float64).reshape(-1, 3), rev)
        if curves:
            total_len += float(np.linalg.norm(c[0] - curves[-1][-1]))
        curves.append(c)
        total_len += float(s.length_m)
        thick_w += float(s.length_m) * float(s.mean_thickness_m)
    sum_len = sum(float(seg.segments[sid].length_m) for sid, _ in pieces)
    thickness = thick_w / sum_len if sum_len > 0 else float(seg.segments[pieces[0][0]].mean_thickness_m)
    first, last = pieces[0], pieces[-1]
    end0 = ChainEnd(first[0], 1 if first[1] else 0)
    end1 = ChainEnd(last[0], 0 if last[1] else 1)
    brk = seg.end_graph.breakable
    p = 1.0
    turn = 0.0
    for a, b in joins:
        p *= conn.get(frozenset((a, b)), 0.0)
        da = end_direction(seg.segments[a.segment_id].curve_world, a.end)
        db = -end_direction(seg.segments[b.segment_id].curve_world, b.end)  # leaving b
        if da.any() and db.any():
            turn = max(turn, float(np.degrees(np.arccos(np.clip(da @ db, -1.0, 1.0)))))
    return Chain(
        key=key,
        pieces=tuple(pieces),
        ends=(end0, end1),
        joins=tuple(joins),
        join_probability=p,
        length_m=total_len,
        thickness_m=thickness,
        curve_world=np.concatenate(curves, axis=0),
        breakable=(bool(brk[first[0]]) if first[0] < len(brk) else seg.segments[first[0]].seg_type == 2,
                   bool(brk[last[0]]) if last[0] < len(brk) else seg.segments[last[0]].seg_type == 2),
        max_turn_deg=turn,
    )


def end_direction(curve: np.ndarray, end: int, span_fraction: float = 0.25) -> np.ndarray:
    """Unit direction (3,) in which a curve arrives at its ``end`` (0 or 1): from the point
    ``span_fraction`` of its arc length in from that end to the end. Zero if degenerate."""
    c = np.asarray(curve, np.float64).reshape(-1, 3)
    if end == 0:
        c = c[::-1]
    if len(c) < 2:
        return np.zeros(3)
    L = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(c, axis=0), axis=1))])
    at = L[-1] * (1.0 - span_fraction)
    p = np.array([np.interp(at, L, c[:, k]) for k in range(3)])
    v = c[-1] - p
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else np.zeros(3)


def build_chains(seg: Segmentation, conn: dict[frozenset, float], merge_min_probability: float,
                 merge_max_thickness_ratio: float, max_pieces: int) -> list[Chain]:
    """Every single segment, then every merge of up to ``max_pieces`` segments.

    Two segments are merged through ends ``a`` and ``b`` when the connection
    ``a``-``b`` has probability >= ``merge_min_probability`` and their mean
    thicknesses differ by at most ``merge_max_thickness_ratio``. Merged chains
    are listed once (not once per direction). Each chain records the largest
    turn of its curve at a join (``Chain.max_turn_deg``).
    """
    n = len(seg.segments)
    chains = [_make(i, seg, [(i, False)], [], conn) for i in range(n)]
    if max_pieces < 2:
        return chains
    thick = np.array([max(float(s.mean_thickness_m), 1e-9) for s in seg.segments])
    # merge edges: end -> list of ends of other segments
    nbr: dict[ChainEnd, list[ChainEnd]] = {}
    for k, p in conn.items():
        if p < merge_min_probability:
            continue
        a, b = tuple(k)
        if a.segment_id == b.segment_id:
            continue
        r = thick[a.segment_id] / thick[b.segment_id]
        if max(r, 1 / r) > merge_max_thickness_ratio:
            continue
        nbr.setdefault(a, []).append(b)
        nbr.setdefault(b, []).append(a)
    seen: set[tuple] = set()

    def grow(pieces, joins):
        if len(pieces) >= 2:
            fwd = tuple(pieces)
            bwd = tuple((s, not r) for s, r in reversed(pieces))
            canon = min(fwd, bwd)
            if canon not in seen:
                seen.add(canon)
                if canon == fwd:
                    chains.append(_make(len(chains), seg, list(fwd), list(joins), conn))
                else:
                    rj = [(b, a) for a, b in reversed(joins)]
                    chains.append(_make(len(chains), seg, list(bwd), rj, conn))
        if len(pieces) >= max_pieces:
            return
        sid, rev = pieces[-1]
        tail = ChainEnd(sid, 0 if rev else 1)
        used = {s for s, _ in pieces}
        for b in nbr.get(tail, ()):
            if b.segment_id in used:
                continue
            grow(pieces + [(b.segment_id, b.end == 1)], joins + [(tail, b)])

    for i in range(n):
        for rev in (False, True):
            grow([(i, rev)], [])
    return chains
