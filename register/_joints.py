"""Skeleton curves per part and joints read off them (rules in the body model)."""

from __future__ import annotations

import numpy as np

from segment import Segmentation

from ._chains import Chain, oriented_curve
from ._model import BodyModel, JointSpec
from ._params import RegisterParams
from ._records import Candidate
from ._shoulder import trunk_point

__all__ = ["skeleton_of", "estimate_joints", "joint_scale", "level_length", "point_at_fraction",
           "bend_point"]


def skeleton_of(seg: Segmentation, model: BodyModel, cand: Candidate, chains: list[Chain]):
    """Skeleton curve (proximal -> distal, (s, 3) float64 metres) and node indices per part.

    The root's curve runs from its proximal junction (human: pelvis) to its
    distal junction (neck).
    """
    skel: dict[str, np.ndarray] = {}
    nodes: dict[str, np.ndarray] = {}
    for name, t in cand.terms["parts"].items():
        c = chains[t["chain"]]
        skel[name] = np.ascontiguousarray(oriented_curve(c.curve_world, t["orientation"] == 1),
                                          dtype=np.float64)
        nodes[name] = np.concatenate([np.asarray(seg.segments[s].nodes, np.int64)
                                      for s in c.segment_ids])
    return skel, nodes


def _cumlen(curve: np.ndarray) -> np.ndarray:
    d = np.linalg.norm(np.diff(curve, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(d)])


def points_at_fractions(curve: np.ndarray, fractions) -> np.ndarray:
    """(m, 3) points at arc-length ``fractions`` (m,) of ``curve`` (s, 3)."""
    f = np.clip(np.atleast_1d(np.asarray(fractions, np.float64)), 0.0, 1.0)
    s = _cumlen(curve)
    if s[-1] <= 0:
        return np.repeat(curve[:1], len(f), axis=0)
    t = f * s[-1]
    return np.stack([np.interp(t, s, curve[:, k]) for k in range(3)], axis=1)


def point_at_fraction(curve: np.ndarray, fraction: float) -> np.ndarray:
    """(3,) point at arc-length ``fraction`` of ``curve`` (s, 3)."""
    return points_at_fractions(curve, [fraction])[0]


def end_tangent(curve: np.ndarray, which: str, span_fraction: float = 0.15) -> np.ndarray:
    """Unit vector pointing out of the curve at its ``"proximal"`` (start) or ``"distal"`` end."""
    if which == "proximal":
        a, b = point_at_fraction(curve, span_fraction), curve[0]
    else:
        a, b = point_at_fraction(curve, 1.0 - span_fraction), curve[-1]
    v = b - a
    n = np.linalg.norm(v)
    return v / n if n > 0 else np.zeros(3)


def bend_point(curve: np.ndarray, window: tuple[float, float],
               chord_end: float = 1.0) -> tuple[np.ndarray, float, float]:
    """The point of ``curve`` within arc fractions ``window`` farthest from its chord.

    The chord runs from the curve's start to the point at arc fraction ``chord_end``.

    Returns (point (3,), its distance to the chord in metres, its arc fraction).
    """
    s = _cumlen(curve)
    total = s[-1]
    if total <= 0 or len(curve) < 3:
        return curve[0].copy(), 0.0, 0.0
    # resample finely so that the answer does not depend on the sampling of the curve
    u = np.linspace(window[0], window[1], 101) * total
    pts = np.stack([np.interp(u, s, curve[:, k]) for k in range(3)], axis=1)
    a, b = curve[0], point_at_fraction(curve, chord_end)
    ab = b - a
    L = np.linalg.norm(ab)
    if L <= 0:
        d = np.linalg.norm(pts - a, axis=1)
    else:
        e = ab / L
        rel = pts - a
        d = np.linalg.norm(rel - np.outer(rel @ e, e), axis=1)
    i = int(np.argmax(d))
    return pts[i], float(d[i]), float(u[i] / total)


def _arc_position(curve: np.ndarray, point: np.ndarray) -> float:
    """Arc length of the curve sample nearest ``point``."""
    s = _cumlen(curve)
    return float(s[int(np.argmin(np.linalg.norm(curve - point, axis=1)))])


def sub_curve(curve: np.ndarray, upto_m: float) -> np.ndarray:
    """The curve from its start to arc length ``upto_m``."""
    s = _cumlen(curve)
    upto = float(np.clip(upto_m, 0.0, s[-1]))
    keep = s < upto
    end = np.array([np.interp(upto, s, curve[:, k]) for k in range(3)])
    out = np.concatenate([curve[keep], end[None]], axis=0)
    return out if len(out) >= 2 else np.stack([curve[0], end])


def from_point(curve: np.ndarray, point: np.ndarray) -> np.ndarray:
    """The curve (s, 3) from the point of it nearest ``point`` (3,) on to its end.

    The nearest point is found on the polyline's segments, not only its samples.
    """
    a, b = curve[:-1], curve[1:]
    ab = b - a
    den = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-18)
    t = np.clip(np.einsum("ij,ij->i", point - a, ab) / den, 0.0, 1.0)
    q = a + t[:, None] * ab
    i = int(np.argmin(np.linalg.norm(q - point, axis=1)))
    out = np.concatenate([q[i][None], curve[i + 1:]], axis=0)
    return out if len(out) >= 2 else curve[-2:].copy()


def _proximal_joint_of(spec: JointSpec, others: dict | None):
    """The found joint of kind along/proximal on the same part (set by estimate_joints)."""
    if not others:
        return None
    return others.get(f"__proximal__{spec.part}")


def joint_position(spec: JointSpec, curve: np.ndarray, stature_m: float,
                   params: RegisterParams, others: dict | None = None) -> tuple[np.ndarray, str]:
    """One joint from its rule; returns (position (3,), how it was found).

    ``others``: joints of the same part already found (for ``chord_joint``).
    """
    if spec.kind in ("proximal", "distal"):
        end = curve[0] if spec.kind == "proximal" else curve[-1]
        p = end + spec.extend_ratio * stature_m * end_tangent(curve, spec.kind)
        return p, spec.kind
    if spec.kind == "from_distal":
        total = _cumlen(curve)[-1]
        d = spec.extend_ratio * stature_m
        return point_at_fraction(curve, (total - d) / total if total > 0 else 0.0), "from_distal"
    if spec.kind == "fraction":
        return point_at_fraction(curve, spec.fraction), "fraction"
    if spec.kind == "along":
        anchor = (others or {}).get(spec.chord_joint)
        if anchor is None:
            return curve[0].copy(), "proximal (no anchor)"
        at = _arc_position(curve, anchor) - spec.extend_ratio * stature_m
        if at >= 0:
            return point_at_fraction(curve, at / _cumlen(curve)[-1]), "along"
        # past the chain's end, straight on along its proximal third (a chain's last
        # few centimetres curve into the junction)
        return curve[0] + (-at) * end_tangent(curve, "proximal", 0.35), "along, past the end"
    c = curve
    chord_end = spec.chord_end
    if spec.chord_joint is not None and others and spec.chord_joint in others:
        c = sub_curve(curve, _arc_position(curve, others[spec.chord_joint]))
        chord_end = 1.0
    start = _proximal_joint_of(spec, others)
    c_fallback = c
    if start is not None and params.bend_from_proximal_joint and _arc_position(c, start) > 0.0:
        # the chain runs on past the proximal joint (a leg chain continued past the crotch
        # to the hip): the bend and the straight fallback are read off the curve from
        # the proximal joint on, so that where segmentation stops the chain does not move
        # the window, the chord or the fallback fraction
        c = from_point(c, start)
        c_fallback = c
    elif start is not None and _arc_position(c, start) <= 0.0 and np.linalg.norm(start - c[0]) > 1e-9:
        # a straight limb falls back to a fraction of the way from the proximal joint
        # (which may lie past the chain's end) to the chord joint
        c_fallback = np.concatenate([start[None], c], axis=0)
    p, dist, frac = bend_point(c, spec.window, chord_end)
    inner = spec.window[0] + 0.02 < frac < spec.window[1] - 0.02
    if dist < params.straight_limb_ratio * stature_m or not inner:
        return point_at_fraction(c_fallback, spec.fraction), "straight: prior fraction"
    return p, "bend"


def axis_line(curve: np.ndarray, window: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Line fitted to ``curve`` between arc fractions ``window``.

    Returns (a point on it (3,), unit direction (3,) pointing from the curve's
    start towards its end), world metres.
    """
    pts = points_at_fractions(curve, np.linspace(window[0], window[1], 12))
    centre = pts.mean(axis=0)
    d = np.linalg.svd(pts - centre, full_matrices=False)[2][0]
    if d @ (pts[-1] - pts[0]) < 0:
        d = -d
    return centre, d


def level_point(spec: JointSpec, curve: np.ndarray, root_end: np.ndarray, into_root: np.ndarray,
                stature_m: float) -> np.ndarray | None:
    """The joint of a ``level_ratio`` rule, or ``None`` where the axis is too flat for it.

    ``root_end`` (3,): the root's end at the part's proximal junction;
    ``into_root`` (3,): unit vector from it along the root's chord.
    """
    centre, d = axis_line(curve, spec.axis_window)
    cos = float(d @ into_root)
    if spec.level_ratio is not None and abs(cos) >= spec.level_min_cos:
        level = float((root_end - centre) @ into_root) + spec.level_ratio * stature_m
        return centre + (level / cos) * d
    if spec.lateral_ratio is None or abs(cos) >= spec.level_min_cos:
        return None
    # the point of the axis line at distance lateral_ratio * stature from the root's chord
    # line, on the part's side: |c + t e| = D in the plane across the chord
    c = centre - root_end
    c = c - (c @ into_root) * into_root
    e = d - cos * into_root
    a, b = float(e @ e), float(c @ e)
    disc = b * b - a * (float(c @ c) - (spec.lateral_ratio * stature_m) ** 2)
    if a <= 0 or disc < 0:
        return None
    return centre + ((-b + np.sqrt(disc)) / a) * d


def level_length(curve: np.ndarray, root_end: np.ndarray, into_root: np.ndarray,
                 min_cos: float) -> float | None:
    """Arc length of a limb's curve from its distal end up to the level of the root's end.

    ``curve`` (s, 3), proximal -> distal, world metres; ``root_end`` (3,): the
    root's end at the limb's proximal junction; ``into_root`` (3,): unit vector
    from it along the root's chord. The level is the height of ``root_end``
    along ``into_root``. A curve that passes the level (a leg chain continued
    past the crotch) is cut there; one that stops below it is prolonged
    straight on along its proximal fifth. ``None`` where the curve does not
    rise towards the level (its proximal fifth within ``arccos(min_cos)`` of
    perpendicular to the chord: a thigh raised forward, sitting).
    """
    s = _cumlen(curve)
    if len(curve) < 3 or s[-1] <= 0:
        return None
    h = (curve - root_end) @ into_root
    above = np.nonzero(h > 0.0)[0]
    d = end_tangent(curve, "proximal", 0.2)
    cos = float(d @ into_root)
    if cos < min_cos:
        return None
    if len(above) == 0:
        return float(s[-1] + (-h[0]) / cos)
    i = int(above.max())
    if i + 1 >= len(curve):
        return None
    f = h[i] / max(h[i] - h[i + 1], 1e-12)
    return float(s[-1] - (s[i] + f * (s[i + 1] - s[i])))


def joint_scale(model: BodyModel, skel: dict[str, np.ndarray], part_lengths_m: dict[str, float],
                params: RegisterParams) -> float:
    """The scale (metres) the joint rules' ratios multiply: a stature fitted to limb lengths.

    The weighted mean, over the registered parts, of ``log(length /
    length.median_ratio)`` (weight ``1 / sigma**2``), i.e. the stature the
    chain lengths imply (``terms["chain_scale_m"]``). With
    ``RegisterParams.joint_scale_level_gain`` > 0, a part whose proximal joint
    has a ``level_ratio`` rule (the legs) counts by its :func:`level_length`
    (from its distal end to the level of the root's end at its junction,
    prior median ``median_ratio * gain``) instead of its chain's length, so
    that where segmentation stops the leg chain (at the crotch, or past it to
    the hip with segment's ``fork_chains``) does not move every joint (where the
    level length is undefined or differs from the chain's length by more than
    half, the chain's length is used).

    ``part_lengths_m``: chain length per registered part name (metres).
    """
    gain = params.joint_scale_level_gain
    leveled = {j.part for j in model.joints if j.level_ratio is not None and j.part != model.root.name}
    root = skel.get(model.root.name)
    num = den = 0.0
    for name, length in part_lengths_m.items():
        spec = model.part(name)
        log_med = np.log(spec.length.median_ratio)
        L = float(length)
        curve = skel.get(name)
        if gain > 0 and name in leveled and root is not None and len(root) >= 2 and curve is not None:
            at_start = spec.proximal_junction == model.root.proximal_junction
            end, other = (root[0], root[-1]) if at_start else (root[-1], root[0])
            n = float(np.linalg.norm(other - end))
            ll = level_length(curve, end, (other - end) / n, params.joint_scale_level_min_cos) \
                if n > 0 else None
            if ll is not None and abs(np.log(ll / L)) < np.log(1.0 + params.joint_scale_level_max_change):
                L, log_med = ll, log_med + np.log(gain)
        if L <= 0:
            continue
        w = 1.0 / spec.length.sigma ** 2
        num += w * (np.log(L) - log_med)
        den += w
    return float(np.exp(num / den)) if den > 0 else float("nan")


def estimate_joints(model: BodyModel, skel: dict[str, np.ndarray], stature_m: float,
                    params: RegisterParams, left_axis: np.ndarray | None = None,
                    body_stature_m: float | None = None) -> dict[str, np.ndarray]:
    """Joints (name -> (3,) float64 world metres) for every joint whose part was found.

    Bend joints are computed last, so that their ``chord_joint`` is known.
    ``stature_m``: the scale of the limb rules (the joint scale);
    ``left_axis`` (3,): the subject's left (unit, world), None where unknown;
    ``body_stature_m``: the registration's stature, the scale of the
    ``trunk_lateral_ratio`` rules when ``params.trunk_joint_stature`` (default:
    ``stature_m``).
    """
    out: dict[str, np.ndarray] = {}
    rank = {"bend": 2, "along": 1, "mean": 3}
    specs = sorted(model.joints, key=lambda j: rank.get(j.kind, 0))
    root = skel.get(model.root.name)
    for spec in specs:
        if spec.kind == "mean":
            have = [out[x] for x in spec.of if x in out]
            if have:
                out[spec.name] = np.mean(have, axis=0)
                continue
            spec = JointSpec(spec.name, spec.part, "proximal", extend_ratio=spec.extend_ratio)
        curve = skel.get(spec.part)
        if curve is None or len(curve) < 2:
            continue
        p = joint_position(spec, curve, stature_m, params, out)[0]
        if root is not None and spec.part != model.root.name:
            j = model.part(spec.part).proximal_junction
            at_start = j == model.root.proximal_junction
            target = root[0] if at_start else root[-1]
            q = on_axis = None
            if (spec.level_ratio is not None or spec.lateral_ratio is not None) and len(root) >= 2:
                chord = (root[-1] - root[0]) if at_start else (root[0] - root[-1])
                n = np.linalg.norm(chord)
                if n > 0:
                    q = level_point(spec, curve, target, chord / n, stature_m)
                    if q is not None and spec.level_on_axis and spec.level_ratio is not None:
                        centre, d = axis_line(curve, spec.axis_window)
                        if abs(float(d @ chord)) / n >= spec.level_min_cos:
                            on_axis = (centre, d, chord / n)
            if spec.toward_junction:
                p = p + spec.toward_junction * (target - p)
            if q is not None:
                p = spec.level_weight * q + (1.0 - spec.level_weight) * p
                if on_axis is not None:
                    # a level rule blends heights: the joint stays on the part's axis line,
                    # at the blended level (the limb-length point is off the axis: pulled
                    # towards the junction)
                    centre, d, into = on_axis
                    p = centre + (float((p - centre) @ into) / float(d @ into)) * d
        if spec.trunk_lateral_ratio is not None and params.trunk_joints and root is not None:
            scale = body_stature_m if params.trunk_joint_stature and body_stature_m else stature_m
            t = trunk_point(spec, model, curve, root, out, left_axis, scale,
                            params.trunk_joint_probe_fraction)
            if t is not None:
                p = spec.trunk_weight * t + (1.0 - spec.trunk_weight) * p
        out[spec.name] = p
        if spec.kind in ("along", "proximal") and spec.part != model.root.name:
            out[f"__proximal__{spec.part}"] = p
    return {j.name: out[j.name] for j in model.joints if j.name in out}


def folded_limb_joints(model: BodyModel, skel: dict[str, np.ndarray], joints: dict[str, np.ndarray],
                       filled_points: dict[str, np.ndarray], filled_nodes: dict[str, int],
                       n_nodes: int, stature_m: float, params: RegisterParams,
                       left_axis: np.ndarray | None = None):
    """Joints and skeleton of limbs that the folded-limb label fill extended.

    ``RegisterParams.proximal_fill_joints``. A part in ``filled_points`` is a
    limb whose chain is its distal piece (the lower shin with the foot) and
    whose proximal piece (the thigh, with the top of the shin) the
    ``proximal_fill`` took back from the root's voxels (at least
    ``params.proximal_fill_joints_min_share * n_nodes`` of them, ``filled_nodes``). With the model's rules
    (the proximal joint's ``extend_ratio`` L, human legs 0.46, and the bend
    joint's ``fraction`` f, 0.47) at the registration's stature (the chain
    length fit is too small here: its legs are short): the middle joint (the
    knee) lies ``(1 - f) * L * stature`` of arc from the distal joint (the
    ankle) up the chain, on along its proximal tangent (the last 0.1 stature)
    past its end; the proximal joint (the hip) ``f * L * stature`` from the
    knee towards the mean of the filled points farther than half that from
    the knee (all filled points where none are), then moved across the body
    (along ``left_axis``) to ``params.proximal_fill_joints_lateral_ratio *
    stature`` from the root chain's proximal end, on the knee's side (where
    ``left_axis`` is known and the ratio > 0). Where fewer than
    ``params.proximal_fill_joints_min_reach`` of the filled points are that
    far (a fill that only rings the knee: sitting, the thigh stays in the
    root's segment), the hip is the root curve's point a thigh from the knee,
    along the curve from its end nearest the knee, with the same lateral step
    from that point (``params.proximal_fill_joints_root_thigh``; see
    ``_root_thigh_hip``); where that gives none, or the field is off, the
    part is left alone. The skeleton curve gets the
    straight thigh (hip -> knee) in front of the chain's curve from the knee
    down; ``mean`` joints (the pelvis) are recomputed.

    Parameters
    ----------
    skel : dict part name -> (s, 3) float64
        Skeleton curves, proximal to distal, world metres.
    joints : dict joint name -> (3,) float64
        The joints from ``estimate_joints``, world metres.
    filled_points : dict part name -> (m, 3) float64
        World points (metres) of the nodes the fill relabelled, per part
        (where two parts' fills overlap, the later part's).
    filled_nodes : dict part name -> int
        The nodes the fill gave each part, overlaps included
        (``proximal_fill``'s info).
    n_nodes : int
        The segmentation's node count (``proximal_fill_joints_min_share``
        is a share of it).
    stature_m : float
        The registration's stature, metres.
    left_axis : (3,) float64 or None
        The subject's left (unit, world), None where unknown.

    Returns
    -------
    skel, joints : dict
        Copies, changed for the parts extended.
    info : dict part name -> dict
        Per part extended: ``hip`` / ``knee`` joint names, ``thigh_m``, ``shin_m``,
        ``hip_from`` (``"fill"`` or ``"root_curve"``), ``chain_to_ankle_m`` (the chain's
        arc from its proximal end to the ankle).
    """
    skel, joints = dict(skel), dict(joints)
    info: dict[str, dict] = {}
    if not params.proximal_fill_joints or not np.isfinite(stature_m) or stature_m <= 0:
        return skel, joints, info
    for part, pts in filled_points.items():
        pts = np.asarray(pts, np.float64)
        if filled_nodes.get(part, 0) < params.proximal_fill_joints_min_share * n_nodes:
            continue
        curve = skel.get(part)
        specs = [j for j in model.joints if j.part == part]
        prox = [j for j in specs if j.kind == "along" and j.extend_ratio is not None]
        bend = [j for j in specs if j.kind == "bend"]
        dist = [j for j in specs if j.kind == "from_distal"]
        if curve is None or len(curve) < 2 or len(pts) < 3 or len(prox) != 1 or len(bend) != 1 \
                or len(dist) != 1 or dist[0].name not in joints:
            continue
        f, total = float(bend[0].fraction), float(prox[0].extend_ratio) * stature_m
        thigh, shin = f * total, (1.0 - f) * total
        s = _cumlen(curve)
        s_ankle = s[int(np.argmin(np.linalg.norm(curve - joints[dist[0].name], axis=1)))]
        if s_ankle >= shin:
            knee = points_at_fractions(curve, (s_ankle - shin) / s[-1])[0]
            below = curve[s >= s_ankle - shin]
        else:
            j = min(int(np.searchsorted(s, 0.1 * stature_m)), len(curve) - 1)
            tangent = curve[0] - curve[j]
            if np.linalg.norm(tangent) <= 0:
                continue
            knee = curve[0] + (shin - s_ankle) * tangent / np.linalg.norm(tangent)
            below = curve
        far = pts[np.linalg.norm(pts - knee, axis=1) > 0.5 * thigh]
        root = skel.get(model.root.name)
        pelvis_ref = root[0] if root is not None and len(root) >= 1 else None
        how = "fill"
        if len(far) < params.proximal_fill_joints_min_reach * len(pts):
            # the fill only rings the knee; sitting, the thigh is the root curve's first stretch
            hip = _root_thigh_hip(root, knee, thigh) if params.proximal_fill_joints_root_thigh else None
            if hip is None:
                continue
            pelvis_ref, how = hip, "root_curve"
        else:
            out = (far if len(far) else pts).mean(axis=0) - knee
            if np.linalg.norm(out) <= 0:
                continue
            hip = knee + thigh * out / np.linalg.norm(out)
        if params.proximal_fill_joints_lateral_ratio > 0 and left_axis is not None \
                and pelvis_ref is not None:
            # the hip's offset across the body: the ratio, to the knee's side of the root's end
            # (or of the root curve's point at a thigh from the knee)
            left = np.asarray(left_axis, np.float64)
            side = 1.0 if float((knee - pelvis_ref) @ left) >= 0 else -1.0
            hip = hip + (side * params.proximal_fill_joints_lateral_ratio * stature_m
                         - float((hip - pelvis_ref) @ left)) * left
        n = max(2, int(np.ceil(thigh / max(float(np.median(np.diff(s))), 1e-6))))
        t = np.linspace(0.0, 1.0, n + 1)[:, None]
        skel[part] = np.ascontiguousarray(np.vstack([hip + t * (knee - hip), below]))
        joints[prox[0].name] = hip
        joints[bend[0].name] = knee
        info[part] = {"hip": prox[0].name, "knee": bend[0].name, "thigh_m": thigh, "shin_m": shin,
                      "hip_from": how, "chain_to_ankle_m": float(s_ankle)}
    if info:
        for spec in model.joints:
            if spec.kind == "mean":
                have = [joints[x] for x in spec.of if x in joints]
                if have:
                    joints[spec.name] = np.mean(have, axis=0)
    return skel, joints, info


def _root_thigh_hip(root: np.ndarray | None, knee: np.ndarray, thigh_m: float) -> np.ndarray | None:
    """The hip of a sitting leg on the root's skeleton curve, or None.

    Where one end of ``root`` (s, 3, world metres) lies within ``thigh_m`` of
    ``knee`` (3,), the curve from that end is taken for the thigh (the root's
    segment holds it): the hip is the first point along it, from that end,
    ``thigh_m`` (straight line) from the knee, interpolated; None where no
    end is that near or the curve never gets that far from the knee.
    """
    if root is None or len(root) < 2:
        return None
    d_ends = (float(np.linalg.norm(root[0] - knee)), float(np.linalg.norm(root[-1] - knee)))
    if min(d_ends) > thigh_m:
        return None
    curve = root if d_ends[0] <= d_ends[1] else root[::-1]
    d = np.linalg.norm(curve - knee, axis=1)
    beyond = np.flatnonzero(d >= thigh_m)
    if not len(beyond) or beyond[0] == 0:
        return None
    i = int(beyond[0])
    w = (thigh_m - d[i - 1]) / max(d[i] - d[i - 1], 1e-12)
    return curve[i - 1] + w * (curve[i] - curve[i - 1])
