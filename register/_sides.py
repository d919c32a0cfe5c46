"""Telling left from right (the paper does not; the graph is symmetric).

The body's axes come from the data: *up* from the model's up cues (human: the
pelvis junction to the neck junction; quadruped: the legs, feet to body),
*forward* from its forward cues (human: the way the feet stick out from the
shins, then the way the knees bend; quadruped: hips to shoulders). The
subject's left is ``up x forward`` (with +z up and the subject facing +y, the
left hand is at -x). Each mirrored pair is then named so that its "left" limb
is the one whose proximal quarter lies further along the left axis.

The call is *confident* when a forward cue is strong enough
(``side_min_offset_ratio``), the cues agree, and the limbs of every pair found
lie at least ``side_min_separation_ratio * stature`` apart along the left axis.
"""

from __future__ import annotations

import numpy as np

from ._joints import bend_point, joint_position, point_at_fraction, points_at_fractions, sub_curve
from ._model import AxisCue, BodyModel
from ._params import RegisterParams

__all__ = ["decide_sides", "body_axes"]


def _unit(v):
    n = np.linalg.norm(v)
    return v / n if n > 0 else None


def _junction_points(model: BodyModel, skel: dict) -> dict[str, np.ndarray]:
    acc: dict[str, list] = {}
    for p in model.parts:
        c = skel.get(p.name)
        if c is None:
            continue
        acc.setdefault(p.proximal_junction, []).append(c[0])
        if p.distal_junction is not None:
            acc.setdefault(p.distal_junction, []).append(c[-1])
    # the root's own ends define its junctions best (children stop short of them)
    root = skel.get(model.root.name)
    out = {k: np.mean(v, axis=0) for k, v in acc.items()}
    if root is not None:
        out[model.root.proximal_junction] = root[0]
        out[model.root.distal_junction] = root[-1]
    return out


def _up(model: BodyModel, skel: dict, junctions: dict):
    total = np.zeros(3)
    used = []
    for cue in model.up_cues:
        v = None
        if cue.kind == "junctions":
            a, b = cue.parts
            if a in junctions and b in junctions:
                v = _unit(junctions[b] - junctions[a])
        elif cue.kind == "limbs":
            vs = [skel[p][0] - skel[p][-1] for p in cue.parts if p in skel]
            if vs:
                v = _unit(np.sum(vs, axis=0))
        if v is not None:
            total += cue.weight * v
            used.append(cue.kind)
    return _unit(total), used


def _feet_cue(cue: AxisCue, model: BodyModel, skel, points, up, stature, params):
    """Toes point forward: the foot (the limb's nodes beyond its distal joint) sticks out of
    the line of the shin towards the front. Returns [(part, offset (3,))], offset
    perpendicular to the shin and to up, metres."""
    out = []
    for name in cue.parts:
        c = skel.get(name)
        if c is None or name not in points or len(points[name]) == 0:
            continue
        specs = {j.kind: j for j in model.joints if j.part == name}
        ank_spec = specs.get("from_distal")
        if ank_spec is None:
            continue
        ankle = joint_position(ank_spec, c, stature, params)[0]
        knee = point_at_fraction(c, 0.5)
        shin = _unit(ankle - knee)
        if shin is None:
            continue
        pts = points[name]
        # nodes past the ankle: nearer the curve's distal end than the ankle along the shin
        beyond = pts[(pts - ankle) @ shin > -0.01 * stature]
        if len(beyond) < 3:
            continue
        off = beyond.mean(axis=0) - ankle
        off -= (off @ shin) * shin
        off -= (off @ up) * up
        if np.linalg.norm(off) >= params.side_min_offset_ratio * stature:
            out.append((name, off))
    return out


def _arc_to(curve, point):
    d = np.linalg.norm(np.diff(curve, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(d)])
    return s[int(np.argmin(np.linalg.norm(curve - point, axis=1)))]


def _bend_cue(cue: AxisCue, model: BodyModel, skel, up, stature, params):
    out = []
    for name in cue.parts:
        c = skel.get(name)
        if c is None:
            continue
        specs = [j for j in model.joints if j.part == name and j.kind == "bend"]
        window, chord_end = (specs[0].window, specs[0].chord_end) if specs else ((0.2, 0.8), 1.0)
        ends = [j for j in model.joints if specs and j.name == specs[0].chord_joint]
        if ends:
            stop = joint_position(ends[0], c, stature, params)[0]
            c = sub_curve(c, float(_arc_to(c, stop)))
            chord_end = 1.0
        p, dist, frac = bend_point(c, window, chord_end)
        inner = window[0] + 0.02 < frac < window[1] - 0.02
        if dist < params.side_min_bend_ratio * stature or not inner:
            continue  # straight, or the largest deviation sits at the window's edge: no bend
        a, b = c[0], point_at_fraction(c, chord_end)
        e = _unit(b - a)
        if e is None:
            continue
        rel = p - a
        off = rel - (rel @ e) * e
        off -= (off @ up) * up
        if np.linalg.norm(off) >= params.side_min_offset_ratio * stature:
            out.append((name, cue.sign * off))
    return out


def body_axes(model: BodyModel, skel: dict, points: dict, stature: float, params: RegisterParams):
    """(up, forward, left, forward_notes, agreement): unit (3,) vectors or None."""
    junctions = _junction_points(model, skel)
    up, _used = _up(model, skel, junctions)
    if up is None:
        return None, None, None, ["no up axis (up cues found no parts)"], 0.0
    total = np.zeros(3)
    wsum = 0.0
    notes = []
    cues = [c for c in model.forward_cues if not c.fallback]
    cues += [c for c in model.forward_cues if c.fallback]
    for cue in cues:  # every cue votes with its offset (metres) times its weight
        if cue.fallback and wsum > 0:
            continue  # a fallback cue votes only when no other found anything
        found = []
        if cue.kind == "junctions":
            a, b = cue.parts
            if a in junctions and b in junctions:
                v = junctions[b] - junctions[a]
                v = v - (v @ up) * up
                if np.linalg.norm(v) >= params.side_min_offset_ratio * stature:
                    found.append((f"{a}->{b}", v))
        elif cue.kind == "feet":
            found = _feet_cue(cue, model, skel, points, up, stature, params)
        elif cue.kind == "bend":
            found = _bend_cue(cue, model, skel, up, stature, params)
        elif cue.kind == "offset":
            root = points.get(model.root.name)
            for name in cue.parts:
                if name in points and len(points[name]) and root is not None and len(root):
                    v = points[name].mean(axis=0) - root.mean(axis=0)
                    v = v - (v @ up) * up
                    if np.linalg.norm(v) >= params.side_min_offset_ratio * stature:
                        found.append((name, cue.sign * v))
        else:  # "limbs" as a forward cue: the limbs' mean direction, proximal to distal
            for name in cue.parts:
                if name in skel:
                    v = skel[name][-1] - skel[name][0]
                    v = v - (v @ up) * up
                    if np.linalg.norm(v) >= params.side_min_offset_ratio * stature:
                        found.append((name, cue.sign * v))
        for name, off in found:
            total += cue.weight * off
            wsum += cue.weight * float(np.linalg.norm(off))
            notes.append((f"{cue.kind} of {name}" if cue.kind != "junctions" else name)
                         + (" (fallback)" if cue.fallback else ""))
    fwd = _unit(total - (total @ up) * up) if wsum > 0 else None
    agreement = float(np.linalg.norm(total - (total @ up) * up) / wsum) if wsum > 0 else 0.0
    left = _unit(np.cross(up, fwd)) if fwd is not None else None
    return up, fwd, left, notes, agreement


def _side_point(curve: np.ndarray) -> np.ndarray:
    """Mean of the proximal quarter of a limb (robust to crossed forearms or shins)."""
    return points_at_fractions(curve, np.linspace(0.0, 0.25, 6)).mean(axis=0)


def decide_sides(model: BodyModel, skel: dict, points: dict, stature: float,
                 params: RegisterParams) -> dict:
    """Decide the left/right naming of every mirrored pair.

    Parameters
    ----------
    skel : dict part -> (s, 3) float64
        Skeleton curves (proximal -> distal) under the enumeration's naming.
    points : dict part -> (m, 3) float64
        The world points of each part (for the feet cue).

    Returns
    -------
    dict with ``rename`` (old part name -> new, only for parts that change),
    ``confident`` (bool), ``message`` (str), ``up``, ``forward``, ``left``
    ((3,) arrays or None).
    """
    pairs = model.mirror_pairs()
    res = {"rename": {}, "confident": False, "up": None, "forward": None, "left": None}
    if not pairs:
        res.update(confident=True, message="no mirrored parts in the model")
        return res
    up, fwd, left, notes, agreement = body_axes(model, skel, points, stature, params)
    res.update(up=up, forward=fwd, left=left)
    if left is None:
        why = notes[0] if up is None else "no forward cue in the data (feet, knee bends)"
        res["message"] = f"left/right NOT confident: {why}; left/right names are arbitrary"
        return res
    rename: dict[str, str] = {}
    seps = []
    # a fallback cue (no direct evidence of the front) names the pairs consistently but is
    # not confident
    confident = agreement >= params.side_min_agreement and not any("(fallback)" in n for n in notes)
    root = skel.get(model.root.name)
    for lname, rname in pairs:
        have_l, have_r = lname in skel, rname in skel
        if have_l and have_r:
            d = (_side_point(skel[lname]) - _side_point(skel[rname])) @ left
            seps.append(abs(d))
            if abs(d) < params.side_min_separation_ratio * stature:
                confident = False
            if d < 0:
                rename[lname], rename[rname] = rname, lname
        elif have_l or have_r:
            name = lname if have_l else rname
            ref = root.mean(axis=0) if root is not None else np.zeros(3)
            d = (_side_point(skel[name]) - ref) @ left
            seps.append(abs(d))
            if abs(d) < 0.5 * params.side_min_separation_ratio * stature:
                confident = False
            want = lname if d >= 0 else rname
            if want != name:
                rename[name] = want
    res["rename"] = rename
    res["confident"] = bool(confident)
    sep = ", ".join(f"{s:.3f}" for s in seps)
    res["message"] = (
        f"left/right {'confident' if confident else 'NOT confident'}: forward from "
        f"{', '.join(notes)} (agreement {agreement:.2f}); pair separations along left {sep} m"
    )
    return res
