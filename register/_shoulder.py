"""Proximal joints placed from the trunk (the shoulders): a ``trunk_lateral_ratio`` rule.

Segmentation often stops an arm chain far from the shoulder: an upper arm that
hangs against the side, or is folded in front (hands clasped, on the knee, on
the head), stays in the trunk's voxels, and the chain starts at the elbow or
mid-arm. Read off the chain (``along``: an arm's length back from the wrist,
on along the chain's proximal tangent), the shoulder then lands where the
forearm points, 0.1-0.5 m off; where the chain does reach the shoulder, the
arm-length ratio still misses by the subject's proportions. The trunk gives
the shoulder without the arm: it sits a fixed drop below the neck and a fixed
half-width beside the trunk's line, on the arm's side (synth: ``0.03`` stature
below the neck base, half the shoulder breadth out).
"""

from __future__ import annotations

import numpy as np

from ._model import BodyModel, JointSpec

__all__ = ["trunk_point", "trunk_frame", "lateral_direction"]


def _across(v: np.ndarray, up: np.ndarray) -> np.ndarray | None:
    """``v`` (3,) with its component along unit ``up`` removed, normalised; None if ~0."""
    w = v - float(v @ up) * up
    n = float(np.linalg.norm(w))
    return w / n if n > 1e-9 else None


def lateral_direction(part_side: str | None, left_axis: np.ndarray | None, curve: np.ndarray,
                      root_end: np.ndarray, up: np.ndarray,
                      probe_fraction: float) -> np.ndarray | None:
    """Unit vector (3,) across the root's chord towards the part's side, world frame.

    ``left_axis`` (3,): the subject's left (``register._sides``: up x forward),
    or None where no forward cue was found; a part with ``side`` "left" /
    "right" points along / against it (a pair is named so that its left limb
    lies further along this axis). Otherwise (no axis, or a part without a
    side) the direction from ``root_end`` (3,) to the point of the part's
    ``curve`` (s, 3) at arc fraction ``probe_fraction``, across ``up``.
    None when neither gives a direction.
    """
    if left_axis is not None and part_side in ("left", "right"):
        d = _across(np.asarray(left_axis, np.float64) * (1.0 if part_side == "left" else -1.0), up)
        if d is not None:
            return d
    from ._joints import point_at_fraction

    return _across(point_at_fraction(curve, probe_fraction) - root_end, up)


def trunk_point(spec: JointSpec, model: BodyModel, curve: np.ndarray, root: np.ndarray,
                others: dict, left_axis: np.ndarray | None, scale_m: float,
                probe_fraction: float) -> np.ndarray | None:
    """The joint of a ``trunk_lateral_ratio`` rule (3,) world metres, or None.

    Parameters
    ----------
    spec : JointSpec
        With ``trunk_lateral_ratio`` set; ``trunk_up_ratio`` and
        ``trunk_anchor_joint`` as documented there.
    model : BodyModel
    curve : (s, 3) float64
        The part's skeleton curve, proximal -> distal, world metres.
    root : (r, 3) float64
        The root's curve (proximal junction -> distal junction).
    others : dict joint name -> (3,)
        Joints already found (the anchor joint, e.g. the neck).
    left_axis : (3,) float64 or None
        The subject's left, unit (``Registration.info["axes"]["left"]``).
    scale_m : float
        The length the ratios multiply (metres).
    probe_fraction : float
        Arc fraction of the part's curve whose direction from the root's end
        gives the side when ``left_axis`` is None
        (``RegisterParams.trunk_joint_probe_fraction``).

    The anchor is the root's end at the part's proximal junction, averaged
    with joint ``trunk_anchor_joint`` when that was found; up is the root's
    chord towards that end. The joint is ``anchor + trunk_up_ratio * scale *
    up + trunk_lateral_ratio * scale * lateral``; where the part's chain
    starts within ``trunk_chain_radius_ratio * scale`` of that point, it is
    moved ``trunk_chain_weight`` of the way to the chain's proximal end.
    """
    frame = trunk_frame(spec, model, root, others, left_axis, scale_m, curve, probe_fraction)
    if frame is None:
        return None
    t = frame[0]
    if spec.trunk_chain_radius_ratio is not None and \
            np.linalg.norm(curve[0] - t) < spec.trunk_chain_radius_ratio * scale_m:
        # the part's chain reaches the trunk point: its end says where the joint is too
        t = spec.trunk_chain_weight * curve[0] + (1.0 - spec.trunk_chain_weight) * t
    return t


def trunk_frame(spec: JointSpec, model: BodyModel, root: np.ndarray, others: dict,
                left_axis: np.ndarray | None, scale_m: float, curve: np.ndarray | None = None,
                probe_fraction: float = 0.5) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The trunk rule's point, before any chain moves it, with its frame; or None.

    Parameters as :func:`trunk_point`; ``curve`` may be None (a part no chain
    plays) when ``left_axis`` gives the side.

    Returns
    -------
    point, up, lateral : (3,) float64 each
        ``anchor + trunk_up_ratio * scale * up + trunk_lateral_ratio * scale *
        lateral`` (world metres), the root's unit chord towards the part's
        junction, and the unit direction across it towards the part's side.
    """
    if spec.trunk_lateral_ratio is None or root is None or len(root) < 2 or not np.isfinite(scale_m):
        return None
    part = model.part(spec.part)
    at_start = part.proximal_junction == model.root.proximal_junction
    end, other = (root[0], root[-1]) if at_start else (root[-1], root[0])
    chord = end - other
    n = float(np.linalg.norm(chord))
    if n <= 0:
        return None
    up = chord / n
    anchor = np.asarray(end, np.float64)
    a = others.get(spec.trunk_anchor_joint) if spec.trunk_anchor_joint else None
    if a is not None:
        anchor = 0.5 * (anchor + np.asarray(a, np.float64))
    if curve is None and (left_axis is None or part.side not in ("left", "right")):
        return None
    lat = lateral_direction(part.side, left_axis, curve, end, up, probe_fraction)
    if lat is None:
        return None
    return anchor + spec.trunk_up_ratio * scale_m * up + spec.trunk_lateral_ratio * scale_m * lat, up, lat
