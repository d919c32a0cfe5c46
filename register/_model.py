"""The body model: parts, the junctions that join them, priors, mirror pairs and joints.

A body model is a tree of 1-D parts meeting at named *junctions*. The root part
(the human trunk) runs from its ``proximal`` junction (end 0, the human
``pelvis``) to its ``distal`` junction (end 1, the human ``neck``); every other
part attaches its proximal end to one junction and may carry a junction at its
distal end (for deeper trees). A part whose distal junction is ``None`` has a
free end.

Priors are scale-free: each part's chain length and mean thickness are
log-normal with a median given as a ratio to the *stature* (the model's
reference length: standing height for the human, nose-to-tail length for the
quadruped) and a sigma in natural-log units.

Joints are read off the registered skeleton curves by rules written in the
model file (see :class:`JointSpec`), so another articulated object brings its
own joints with its graph.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path

from capture import EigenbodyError

__all__ = [
    "LogNormalPrior",
    "RisePrior",
    "PartSpec",
    "JointSpec",
    "AxisCue",
    "BodyModel",
    "load_body_model",
    "body_model_from_dict",
    "default_body_model",
    "builtin_model_path",
]

_JOINT_KINDS = ("proximal", "distal", "from_distal", "along", "fraction", "bend", "mean")
_AXIS_KINDS = ("junctions", "limbs", "feet", "bend", "offset")


@dataclass(frozen=True)
class LogNormalPrior:
    """log(value / stature) ~ Normal(log(median_ratio), sigma**2)."""

    median_ratio: float
    sigma: float


@dataclass(frozen=True)
class RisePrior:
    """cos(chord, world up) ~ Normal(mean, sigma**2), chord from proximal to distal end.

    The world frame has +z up (docs/conventions.md); this is what tells a
    standing body from one registered upside down, which nothing in the
    paper's Eq. 1 does.
    """

    mean: float
    sigma: float


@dataclass(frozen=True)
class PartSpec:
    """One part of the body graph.

    Attributes
    ----------
    name : str
    label_id : int
        Label id (1..255) used in label volumes; 0 is unassigned.
    proximal_junction : str
        Junction the part's proximal end (chain end that attaches) sits at.
        For the root: the junction at its end 0.
    distal_junction : str or None
        Junction at the distal end; ``None`` = free end.
    length : LogNormalPrior
        Prior on the segmented chain's arc length / stature.
    thickness : LogNormalPrior
        Prior on the chain's mean thickness (median voxel-to-curve distance) / stature.
    mirror : str or None
        Name of the mirrored partner (left/right pair), or ``None``.
    side : str or None
        ``"left"`` or ``"right"`` for a mirrored part (the subject's own side).
    rise : RisePrior or None
        Prior on which way the part points in the world: the cosine between
        its proximal-to-distal chord and world up (``RegisterParams.up_world``).
        ``None`` = any direction (the human arms).
    volume : LogNormalPrior or None
        Prior on the share of the body's segmented nodes that the part's
        chain holds (``median_ratio`` is a fraction of all nodes, not of the
        stature): the human trunk holds about half the body's volume, so a
        thin blob (folded thighs) or a limb cannot play it, nor the trunk a
        limb. Weighted by ``RegisterParams.volume_weight``. ``None`` = no prior.
    align : RisePrior or None
        Prior on the cosine between the part's proximal-to-distal chord and
        the root's chord (from its proximal to its distal junction end): the
        head continues the trunk's line whatever the trunk's pose (bowing,
        lying), which the world-up prior cannot say. Weighted by
        ``RegisterParams.align_weight``; not for the root. ``None`` = no prior.
    junction_keep_behind_radii : float or None
        Junction label refinement (``register._refine``): the part's own
        voxels (as the fill labelled them) go to the root only when they lie
        more than this many times the part's tube radius behind its proximal
        joint, along its bone. ``None``: those behind the refinement's plane
        (``RegisterParams.junction_cut_ratio``) go. The human arms keep 1.5
        radii: the upper arm ends in a rounded cap around the shoulder joint
        (synth: a sphere of the shoulder's radius, deeper than the trunk's
        there), which a plane through a well-placed shoulder would hand to the
        trunk. Not for the root.
    proximal_fill_ratio : float or None
        Folded-limb label fill (``RegisterParams.proximal_fill``): when the
        part's chain is much shorter than its prior (``z_length`` at most
        ``-RegisterParams.proximal_fill_min_shortfall_z``) at a limb's thickness,
        the chain is the distal piece only and its proximal piece lies in the
        root's segment; the root's voxels within this many times the stature
        (through the voxel graph) of the chain's proximal end become the
        part's. The human legs have 0.15: sitting or crouching, the thighs
        lie against the belly and segmentation leaves only the shins. ``None``
        (the arms: their short chains are the norm, the upper arm's top lies
        in the shoulder) = never. Not for the root.
    """

    name: str
    label_id: int
    proximal_junction: str
    distal_junction: str | None
    length: LogNormalPrior
    thickness: LogNormalPrior
    mirror: str | None = None
    side: str | None = None
    rise: RisePrior | None = None
    volume: LogNormalPrior | None = None
    align: RisePrior | None = None
    junction_keep_behind_radii: float | None = None
    proximal_fill_ratio: float | None = None


@dataclass(frozen=True)
class JointSpec:
    """How to read one joint off a part's skeleton curve (proximal -> distal).

    ``kind``:

    - ``"proximal"`` / ``"distal"``: the curve's end, moved ``extend_ratio *
      stature`` further outwards along the end tangent (negative = inwards).
      This is how the chain end, which segmentation leaves at the edge of the
      junction voxels, is moved to where the anatomical joint sits.
    - ``"from_distal"``: the point ``extend_ratio * stature`` of arc length in
      from the distal end (the wrist behind the hand, the ankle behind the
      toes).
    - ``"along"``: the point ``extend_ratio * stature`` of arc length from joint
      ``chord_joint`` (of the same part) back towards the proximal end, on past
      it along the proximal tangent when the chain is shorter (the hip above
      the ankle by the leg's length: segmentation stops limb chains well
      below the hip, so their proximal end is a poor hip).
    - ``"mean"``: the mean of the joints named in ``of`` that were found (the
      pelvis between the hips), else the ``proximal`` rule.
    - ``"fraction"``: the point at arc-length fraction ``fraction``.
    - ``"bend"``: the point of the curve, between arc fractions ``window``,
      farthest from the chord from the proximal end to the point at arc
      fraction ``chord_end`` (the elbow / knee; ``chord_end`` < 1 keeps a
      foot or hand bent at the distal end out of the chord), or, when
      ``chord_joint`` names another joint of the same part, the sub-curve up to
      that joint (``window`` and ``fraction`` then refer to it). When the
      limb is straight (the bend is smaller than the registration parameter
      ``straight_limb_ratio * stature``) the point at ``fraction`` is used.

    ``level_ratio`` (``along`` / ``proximal`` joints of a non-root part): the
    joint is instead the point of the part's *axis line* (the line fitted to
    the curve between arc fractions ``axis_window``: the thigh) at the *level*
    ``level_ratio * stature`` past the root's end at the part's proximal
    junction, the level measured along the root's chord towards its other end
    (the hip: where the thigh's axis reaches 0.025 stature above the trunk
    chain's pelvis end). Both anchors stay put where segmentation stops the
    limb chain (at the crotch, past the hip or deep in the thigh), which the
    arc length from the chain's end does not. When the axis line runs within
    ``arccos(level_min_cos)`` of perpendicular to the chord (a thigh raised
    forward, an arm held out sideways), the level does not pin a point on it:
    then, if ``lateral_ratio`` is set, the joint is the point of the axis line
    ``lateral_ratio * stature`` from the root's chord line on the part's side
    (the shoulder of an arm held out level), else the ``kind`` rule (with
    ``toward_junction``) is used. The level (or lateral) point is blended with
    the ``kind`` rule's point: ``level_weight`` of the way from the latter to
    the former (1 = the level point alone). With ``level_on_axis`` the blend
    is of the two points' levels instead: the joint is the point of the axis
    line at the blended level (the limb-length point, pulled ``toward_junction``
    off the axis, then only sets the height; off by default, see
    docs/register.md).

    Otherwise the joint finally moves ``toward_junction`` of the way to the
    root's end at the part's proximal junction (hips towards the pelvis: the
    leg chain starts at the outside of the thigh's top, the hip joint sits
    further in).

    ``trunk_lateral_ratio`` (``along`` / ``proximal`` joints of a non-root
    part; the shoulders): the joint is placed from the root instead of the
    part's chain (``register._shoulder.trunk_point``): from the *anchor* (the
    root's end at the part's proximal junction, averaged with joint
    ``trunk_anchor_joint`` when that was found, e.g. the neck read off the
    head chain), ``trunk_up_ratio * stature`` along the root's chord towards
    that end (negative: below it) and ``trunk_lateral_ratio * stature``
    across it towards the part's side (the subject's left axis for a
    left/right part). An arm chain that segmentation stops at the elbow (the
    upper arm against the trunk) then does not move the shoulder. The point
    is blended with the other rules' point, ``trunk_weight`` of the way
    towards it (1 = the trunk point alone); off with
    ``RegisterParams.trunk_joints``. With ``trunk_chain_radius_ratio``, a part
    chain whose proximal end lies within that times the stature of the trunk
    point (the arm chain reaches the shoulder) moves it ``trunk_chain_weight``
    of the way to that end.
    """

    name: str
    part: str
    kind: str
    fraction: float = 0.5
    extend_ratio: float = 0.0
    window: tuple[float, float] = (0.15, 0.85)
    chord_end: float = 1.0
    chord_joint: str | None = None
    toward_junction: float = 0.0
    of: tuple[str, ...] = ()
    level_ratio: float | None = None
    axis_window: tuple[float, float] = (0.03, 0.3)
    level_min_cos: float = 0.4
    level_weight: float = 1.0
    lateral_ratio: float | None = None
    level_on_axis: bool = False
    trunk_lateral_ratio: float | None = None
    trunk_up_ratio: float = 0.0
    trunk_anchor_joint: str | None = None
    trunk_weight: float = 1.0
    trunk_chain_radius_ratio: float | None = None
    trunk_chain_weight: float = 0.5


_JOINT_DEFAULTS = {f.name: f.default for f in fields(JointSpec)}


@dataclass(frozen=True)
class AxisCue:
    """One cue for the body's up or forward axis (for telling left from right).

    ``kind``:

    - ``"junctions"``: from junction ``parts[0]`` to junction ``parts[1]``.
    - ``"limbs"``: mean over ``parts`` of (proximal end - distal end).
    - ``"feet"``: the side towards which the distal ends of ``parts`` (the
      feet) stick out from the line of the limb: toes point forward.
    - ``"bend"``: the side towards which the bends of ``parts`` point (knees
      point forward), times ``sign``.
    - ``"offset"`` (forward cues): the centroid of each of ``parts``' voxels
      from the root's centroid, across up, times ``sign`` (independent of
      the chains' orientation).

    Forward cues vote together, each with its offset times ``weight`` (up
    cues are summed the same way). A ``fallback`` forward cue votes only when
    no other forward cue found anything (the human legs' offset: legs
    stretched out in front when sitting on the floor, where the feet point
    up and give no forward offset); the left/right call is then not
    confident, but the pairs are named consistently with each other.
    """

    kind: str
    parts: tuple[str, ...]
    weight: float = 1.0
    sign: float = 1.0
    fallback: bool = False


@dataclass(frozen=True)
class BodyModel:
    """A body graph with priors (see the module docstring).

    Attributes
    ----------
    name : str
    parts : tuple of PartSpec
        ``parts[0]`` is the root.
    joints : tuple of JointSpec
    up_cues, forward_cues : tuple of AxisCue
        Up cues are summed (weighted); forward cues vote together, a
        ``fallback`` cue only when no other found anything (see
        ``register._sides``). The subject's left is ``up x forward``.
    description : str
    """

    name: str
    parts: tuple[PartSpec, ...]
    joints: tuple[JointSpec, ...] = ()
    up_cues: tuple[AxisCue, ...] = ()
    forward_cues: tuple[AxisCue, ...] = ()
    description: str = ""

    def __post_init__(self) -> None:
        _validate(self)

    @property
    def root(self) -> PartSpec:
        return self.parts[0]

    @property
    def part_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parts)

    def part(self, name: str) -> PartSpec:
        for p in self.parts:
            if p.name == name:
                return p
        raise EigenbodyError(f"body model {self.name!r}: no part named {name!r}")

    @property
    def label_ids(self) -> dict[str, int]:
        return {p.name: p.label_id for p in self.parts}

    @property
    def junctions(self) -> tuple[str, ...]:
        out: list[str] = []
        for p in self.parts:
            for j in (p.proximal_junction, p.distal_junction):
                if j is not None and j not in out:
                    out.append(j)
        return tuple(out)

    def mirror_pairs(self) -> tuple[tuple[str, str], ...]:
        """(left part, right part) for each mirrored pair."""
        out = []
        for p in self.parts:
            if p.mirror is not None and p.side == "left":
                out.append((p.name, p.mirror))
        return tuple(out)

    def part_order(self) -> tuple[str, ...]:
        """Parts ordered so that each part comes after a part holding its proximal junction."""
        order = [self.root.name]
        have = {self.root.proximal_junction, self.root.distal_junction} - {None}
        rest = [p for p in self.parts[1:]]
        while rest:
            for p in rest:
                if p.proximal_junction in have:
                    order.append(p.name)
                    if p.distal_junction is not None:
                        have.add(p.distal_junction)
                    rest.remove(p)
                    break
            else:  # pragma: no cover - _validate rules this out
                raise EigenbodyError(f"body model {self.name!r}: parts not reachable from the root")
        return tuple(order)


def _err(model_name: str, what: str) -> EigenbodyError:
    return EigenbodyError(f"body model {model_name!r}: {what}")


def _validate(m: BodyModel) -> None:
    if not m.parts:
        raise _err(m.name, "expected at least one part, found none")
    names = [p.name for p in m.parts]
    if len(set(names)) != len(names):
        raise _err(m.name, f"part names must be unique, found {names}")
    ids = [p.label_id for p in m.parts]
    if len(set(ids)) != len(ids) or not all(1 <= i <= 255 for i in ids):
        raise _err(m.name, f"label ids must be unique integers in 1..255, found {ids}")
    for p in m.parts:
        for what, pr in (("length", p.length), ("thickness", p.thickness), ("volume", p.volume)):
            if pr is None:
                continue
            if not (pr.median_ratio > 0 and pr.sigma > 0):
                raise _err(m.name, f"part {p.name!r}: {what} prior needs median_ratio > 0 and "
                           f"sigma > 0, found {pr}")
        if p.mirror is not None:
            if p.mirror not in names:
                raise _err(m.name, f"part {p.name!r}: mirror {p.mirror!r} is not a part")
            q = m.parts[names.index(p.mirror)]
            if q.mirror != p.name or {p.side, q.side} != {"left", "right"}:
                raise _err(m.name, f"mirror pair {p.name!r}/{q.name!r} must name each other and "
                           "have sides 'left' and 'right'")
            if p.proximal_junction != q.proximal_junction:
                raise _err(m.name, f"mirror pair {p.name!r}/{q.name!r} must share a junction")
    if m.parts[0].distal_junction is None:
        raise _err(m.name, "the root part (the first) needs a distal junction")
    if m.parts[0].align is not None:
        raise _err(m.name, f"part {m.parts[0].name!r}: the root has no 'align' prior (it is what "
                   "the other parts align to)")
    if m.parts[0].junction_keep_behind_radii is not None:
        raise _err(m.name, f"part {m.parts[0].name!r}: the root has no "
                   "'junction_keep_behind_radii' (it is what the other parts are cut from)")
    if m.parts[0].proximal_fill_ratio is not None:
        raise _err(m.name, f"part {m.parts[0].name!r}: the root has no 'proximal_fill_ratio' "
                   "(it is what the other parts take voxels from)")
    for p in m.parts:
        f = p.proximal_fill_ratio
        if f is not None and not (isinstance(f, (int, float)) and math.isfinite(f) and f > 0):
            raise _err(m.name, f"part {p.name!r}: proximal_fill_ratio must be a number > 0 or "
                       f"null, found {f!r}")
        c = p.junction_keep_behind_radii
        if c is not None and not (isinstance(c, (int, float)) and math.isfinite(c) and c >= 0):
            raise _err(m.name, f"part {p.name!r}: junction_keep_behind_radii must be a number "
                       f">= 0 or null, found {c!r}")
    have = {m.parts[0].proximal_junction, m.parts[0].distal_junction}
    rest = list(m.parts[1:])
    while rest:
        nxt = [p for p in rest if p.proximal_junction in have]
        if not nxt:
            raise _err(m.name, "parts "
                       f"{[p.name for p in rest]} attach to junctions no part reaches from the root")
        for p in nxt:
            rest.remove(p)
            if p.distal_junction is not None:
                have.add(p.distal_junction)
    for j in m.joints:
        if j.part not in names:
            raise _err(m.name, f"joint {j.name!r}: part {j.part!r} is not a part")
        if j.kind not in _JOINT_KINDS:
            raise _err(m.name, f"joint {j.name!r}: kind must be one of {_JOINT_KINDS}, found {j.kind!r}")
        lo, hi = j.window
        if not (0.0 <= lo < hi <= 1.0) or not (0.0 <= j.fraction <= 1.0) or not (
                hi < j.chord_end <= 1.0):
            raise _err(m.name, f"joint {j.name!r}: fraction, window and chord_end must lie in [0, 1] "
                       "with window[1] < chord_end")
        if not isinstance(j.level_on_axis, bool):
            raise _err(m.name, f"joint {j.name!r}: level_on_axis must be true or false, found "
                       f"{j.level_on_axis!r}")
        if j.level_on_axis and j.level_ratio is None:
            raise _err(m.name, f"joint {j.name!r}: level_on_axis needs a level_ratio")
        if j.level_ratio is not None or j.lateral_ratio is not None:
            alo, ahi = j.axis_window
            if j.kind not in ("along", "proximal") or j.part == m.parts[0].name:
                raise _err(m.name, f"joint {j.name!r}: level_ratio / lateral_ratio need an 'along' "
                           "or 'proximal' "
                           f"joint of a non-root part, found kind {j.kind!r} on part {j.part!r}")
            if not (0.0 <= alo < ahi <= 1.0) or not (0.0 <= j.level_min_cos < 1.0) or not (
                    0.0 < j.level_weight <= 1.0):
                raise _err(m.name, f"joint {j.name!r}: axis_window must lie in [0, 1] with "
                           f"axis_window[0] < axis_window[1], level_min_cos in [0, 1) and level_weight in "
                           f"(0, 1], found {j.axis_window}, {j.level_min_cos} and {j.level_weight}")
    jnames = {j.name: j for j in m.joints}
    for j in m.joints:
        if j.trunk_lateral_ratio is not None:
            if j.kind not in ("along", "proximal") or j.part == m.parts[0].name:
                raise _err(m.name, f"joint {j.name!r}: trunk_lateral_ratio needs an 'along' or "
                           f"'proximal' joint of a non-root part, found kind {j.kind!r} on part {j.part!r}")
            if not 0.0 < j.trunk_weight <= 1.0 or not 0.0 <= j.trunk_chain_weight <= 1.0:
                raise _err(m.name, f"joint {j.name!r}: trunk_weight must lie in (0, 1] and "
                           f"trunk_chain_weight in [0, 1], found {j.trunk_weight!r} and "
                           f"{j.trunk_chain_weight!r}")
        if j.trunk_anchor_joint is not None:
            o = jnames.get(j.trunk_anchor_joint)
            if j.trunk_lateral_ratio is None or o is None or o.kind not in (
                    "proximal", "distal", "from_distal", "fraction"):
                raise _err(m.name, f"joint {j.name!r}: trunk_anchor_joint {j.trunk_anchor_joint!r} "
                           "needs a trunk_lateral_ratio and must be a proximal/distal/from_distal/"
                           "fraction joint (found before the trunk rule runs)")
        if j.chord_joint is not None:
            o = jnames.get(j.chord_joint)
            if o is None or o.part != j.part or o.kind in ("bend", "along", "mean"):
                raise _err(m.name, f"joint {j.name!r}: chord_joint {j.chord_joint!r} must be a "
                           "proximal/distal/from_distal/fraction joint of the same part")
        if j.kind == "along" and j.chord_joint is None:
            raise _err(m.name, f"joint {j.name!r}: kind 'along' needs a chord_joint")
        if j.kind == "mean" and (not j.of or any(x not in jnames or jnames[x].kind == "mean"
                                                 for x in j.of)):
            raise _err(m.name, f"joint {j.name!r}: kind 'mean' needs 'of', a list of other joints")
    for c in m.up_cues + m.forward_cues:
        if c.kind not in _AXIS_KINDS:
            raise _err(m.name, f"axis cue kind must be one of {_AXIS_KINDS}, found {c.kind!r}")
        pool = m.junctions if c.kind == "junctions" else names
        for x in c.parts:
            if x not in pool:
                raise _err(m.name, f"axis cue {c.kind!r}: {x!r} is not a "
                           f"{'junction' if c.kind == 'junctions' else 'part'}")


def _prior(d, where: str) -> LogNormalPrior:
    try:
        return LogNormalPrior(float(d["median_ratio"]), float(d["sigma"]))
    except (KeyError, TypeError, ValueError) as exc:
        raise EigenbodyError(
            f"{where}: expected {{'median_ratio': number, 'sigma': number}}, found {d!r}"
        ) from exc


def _rise(d, where: str) -> RisePrior:
    try:
        r = RisePrior(float(d["mean"]), float(d["sigma"]))
    except (KeyError, TypeError, ValueError) as exc:
        raise EigenbodyError(f"{where}: expected {{'mean': number, 'sigma': number}}, found {d!r}") from exc
    if not (-1.0 <= r.mean <= 1.0) or r.sigma <= 0:
        raise EigenbodyError(f"{where}: mean must be in [-1, 1] and sigma > 0, found {d!r}")
    return r


def _flag(v, where: str) -> bool:
    if not isinstance(v, bool):
        raise EigenbodyError(f"{where}: expected true or false, found {v!r}")
    return v


def body_model_from_dict(d: dict, source: str = "<dict>") -> BodyModel:
    """Build a :class:`BodyModel` from the JSON structure documented in docs/register.md."""
    if not isinstance(d, dict):
        raise EigenbodyError(f"{source}: expected a JSON object, found {type(d).__name__}")
    name = str(d.get("name", Path(source).stem))
    try:
        parts = []
        for i, p in enumerate(d["parts"]):
            where = f"{source}: parts[{i}]"
            parts.append(PartSpec(
                name=str(p["name"]),
                label_id=int(p["label_id"]),
                proximal_junction=str(p["proximal_junction"]),
                distal_junction=None if p.get("distal_junction") is None else str(p["distal_junction"]),
                length=_prior(p["length"], where + ".length"),
                thickness=_prior(p["thickness"], where + ".thickness"),
                mirror=p.get("mirror"),
                side=p.get("side"),
                rise=None if p.get("rise") is None else _rise(p["rise"], where + ".rise"),
                volume=None if p.get("volume") is None else _prior(p["volume"], where + ".volume"),
                align=None if p.get("align") is None else _rise(p["align"], where + ".align"),
                junction_keep_behind_radii=None if p.get("junction_keep_behind_radii") is None
                else float(p["junction_keep_behind_radii"]),
                proximal_fill_ratio=None if p.get("proximal_fill_ratio") is None
                else float(p["proximal_fill_ratio"]),
            ))
        joints = tuple(
            JointSpec(
                name=str(j["name"]),
                part=str(j["part"]),
                kind=str(j["kind"]),
                fraction=float(j.get("fraction", 0.5)),
                extend_ratio=float(j.get("extend_ratio", 0.0)),
                window=tuple(float(x) for x in j.get("window", (0.15, 0.85))),
                chord_end=float(j.get("chord_end", 1.0)),
                chord_joint=None if j.get("chord_joint") is None else str(j["chord_joint"]),
                toward_junction=float(j.get("toward_junction", 0.0)),
                of=tuple(str(x) for x in j.get("of", ())),
                level_ratio=None if j.get("level_ratio") is None else float(j["level_ratio"]),
                axis_window=tuple(float(x) for x in j.get("axis_window", (0.03, 0.3))),
                level_min_cos=float(j.get("level_min_cos", 0.4)),
                level_weight=float(j.get("level_weight", 1.0)),
                lateral_ratio=None if j.get("lateral_ratio") is None else float(j["lateral_ratio"]),
                level_on_axis=j.get("level_on_axis", False),
                trunk_lateral_ratio=None if j.get("trunk_lateral_ratio") is None
                else float(j["trunk_lateral_ratio"]),
                trunk_up_ratio=float(j.get("trunk_up_ratio", _JOINT_DEFAULTS["trunk_up_ratio"])),
                trunk_anchor_joint=None if j.get("trunk_anchor_joint") is None
                else str(j["trunk_anchor_joint"]),
                trunk_weight=float(j.get("trunk_weight", _JOINT_DEFAULTS["trunk_weight"])),
                trunk_chain_radius_ratio=None if j.get("trunk_chain_radius_ratio") is None
                else float(j["trunk_chain_radius_ratio"]),
                trunk_chain_weight=float(j.get("trunk_chain_weight",
                                               _JOINT_DEFAULTS["trunk_chain_weight"])),
            )
            for j in d.get("joints", ())
        )

        def cues(key):
            return tuple(
                AxisCue(kind=str(c["kind"]), parts=tuple(str(x) for x in c["parts"]),
                        weight=float(c.get("weight", 1.0)), sign=float(c.get("sign", 1.0)),
                        fallback=_flag(c.get("fallback", False), f"{source}: {key}.fallback"))
                for c in d.get(key, ())
            )

        return BodyModel(name=name, parts=tuple(parts), joints=joints, up_cues=cues("up_cues"),
                         forward_cues=cues("forward_cues"), description=str(d.get("description", "")))
    except KeyError as exc:
        raise EigenbodyError(f"{source}: missing key {exc.args[0]!r} in body model") from exc
    except (TypeError, ValueError) as exc:
        if isinstance(exc, EigenbodyError):
            raise
        raise EigenbodyError(f"{source}: malformed body model: {exc}") from exc


def load_body_model(path: str | os.PathLike) -> BodyModel:
    """Load a body model from a ``.json`` or ``.toml`` file.

    Parameters
    ----------
    path : path
        A body-graph spec (format: docs/register.md). A bare name such as
        ``"human"`` or ``"quadruped"`` loads a model shipped in
        ``register/models/``.
    """
    p = Path(path)
    if not p.exists() and p.suffix == "" and p.parent == Path("."):
        p = builtin_model_path(p.name)
    if not p.is_file():
        raise EigenbodyError(f"{p}: body model file not found")
    try:
        if p.suffix.lower() == ".toml":
            import tomllib

            d = tomllib.loads(p.read_text(encoding="utf-8"))
        else:
            d = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise EigenbodyError(f"{p}: cannot read body model ({exc})") from exc
    return body_model_from_dict(d, str(p))


def builtin_model_path(name: str) -> Path:
    """Path of a model shipped in ``register/models/`` (``"human"``, ``"quadruped"``)."""
    p = Path(str(resources.files("register") / "models" / f"{name}.json"))
    if not p.is_file():
        shipped = sorted(q.stem for q in p.parent.glob("*.json"))
        raise EigenbodyError(f"body model {name!r}: not shipped; expected one of {shipped}")
    return p


_DEFAULT: BodyModel | None = None


def default_body_model() -> BodyModel:
    """The six-part human graph (``capture.PARTS``, ids ``capture.PART_IDS``)."""
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = load_body_model(builtin_model_path("human"))
    return _DEFAULT
