"""A readable report of a registration: every candidate with its probability and terms."""

from __future__ import annotations

import numpy as np

from ._records import Candidate, Registration

__all__ = ["format_report"]


def _short(c: Candidate) -> str:
    parts = []
    for name, t in c.terms.get("parts", {}).items():
        segs = "+".join(str(s) for s in t["segments"])
        parts.append(f"{name}=s{segs}")
    return " ".join(parts)


def _factors(c: Candidate) -> str:
    t = c.terms
    out = []
    pp = t.get("parts", {})
    if pp:
        out.append("parts " + " ".join(f"{k}:{v['p']:.2g}" for k, v in pp.items()))
    if t.get("attach"):
        out.append("attach " + " ".join(f"{k}:{v:.2g}" for k, v in t["attach"].items()))
    if t.get("merges"):
        out.append("merge " + " ".join(f"{k}:{v:.2g}" for k, v in t["merges"].items()))
    if t.get("contacts"):
        out.append("contacts " + " ".join(
            f"s{x['a'][0]}.{x['a'][1]}-s{x['b'][0]}.{x['b'][1]}:{x['factor']:.2g}" for x in t["contacts"]))
    if t.get("leftover"):
        out.append("left out " + " ".join(f"s{k}:{v:.2g}" for k, v in t["leftover"].items()))
    if t.get("missing"):
        out.append("missing " + ",".join(t["missing"]))
    return "; ".join(out)


def format_report(registration: Registration, max_candidates: int | None = None) -> str:
    """Plain-text report: the result, the best candidate's terms in full, then every candidate.

    Parameters
    ----------
    registration : Registration
    max_candidates : int, optional
        List at most this many candidates (all when None); the report says
        how many were left out.
    """
    r = registration
    lines = [f"registration: {'ok' if r.ok else 'FAILED'}", f"  {r.message}"]
    if not r.ok or r.best is None:
        return "\n".join(lines) + "\n"
    info = r.info
    parts = [f"volume {info['stature_volume_m']:.3f} m" if np.isfinite(info.get("stature_volume_m", np.nan))
             else None,
             f"chain lengths {r.best.terms['chain_scale_m']:.3f} m" if "chain_scale_m" in r.best.terms
             else None]
    parts = [p for p in parts if p]
    lines.append(f"  stature estimate: {r.stature_m:.3f} m" + (f" ({', '.join(parts)})" if parts else "")
                 + f"; left/right confident: {r.left_right_confident}")
    if "seconds" in info:
        lines.append(f"  {info.get('n_segments')} segments, {info.get('n_chains')} chains "
                     f"({info.get('n_merged_chains')} merged), {info.get('n_candidates')} candidates, "
                     f"{1000 * info['seconds']:.1f} ms")
    if "search_nodes" in info:
        lines.append(f"  search: {info['search_nodes']} nodes visited, {info.get('pruned_branches', 0)} "
                     f"branches cut by the bound, {info.get('dropped_improbable', 0)} candidates not "
                     "listed (far behind, or beyond the list's length)"
                     + ("; TRUNCATED at max_search_nodes: the best is the best found"
                        if info.get("truncated") else "; complete"))
    b = r.best
    lines.append("")
    lines.append(f"best candidate: P = {b.probability:.4g} (unnormalised log10 P = "
                 f"{b.terms.get('log10_p', float('nan')):.2f})")
    lines.append(f"  {'part':<16} {'segments':<10} {'length m':>9} {'z':>6} {'thick m':>8} {'z':>6} "
                 f"{'P[b=s]':>8} {'attach':>7} {'upright':>7} {'share':>6} {'volume':>7} {'align':>7}")
    for name, t in b.terms.get("parts", {}).items():
        segs = "+".join(str(s) for s in t["segments"])
        att = b.terms.get("attach", {}).get(name)
        lines.append(f"  {name:<16} {segs:<10} {t['length_m']:9.3f} {t['z_length']:6.2f} "
                     f"{t['thickness_m']:8.4f} {t['z_thickness']:6.2f} {t['p']:8.3g} "
                     f"{'-' if att is None else f'{att:.3g}':>7} {t.get('p_upright', 1.0):7.3g} "
                     f"{t.get('volume_share', float('nan')):6.3f} {t.get('p_volume', 1.0):7.3g} "
                     f"{t.get('p_align', 1.0):7.3g}")
    for k in ("merges", "contacts", "leftover", "missing"):
        v = b.terms.get(k)
        if v:
            lines.append(f"  {k}: {v}")
    if r.joints_world:
        lines.append("")
        lines.append("joints (world, m):")
        for name, p in r.joints_world.items():
            p = np.asarray(p)
            lines.append(f"  {name:<16} {p[0]:8.3f} {p[1]:8.3f} {p[2]:8.3f}")
    lines.append("")
    cands = r.candidates if max_candidates is None else r.candidates[:max_candidates]
    lines.append(f"all candidates ({len(r.candidates)}), best first:")
    for i, c in enumerate(cands):
        lines.append(f"  #{i:<4} P={c.probability:9.3g} log10P={c.terms.get('log10_p', 0):7.2f}  "
                     f"{_short(c)}")
        lines.append(f"         {_factors(c)}")
    if len(cands) < len(r.candidates):
        lines.append(f"  ... {len(r.candidates) - len(cands)} more not listed")
    return "\n".join(lines) + "\n"
