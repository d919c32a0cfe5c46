"""Subjects: body dimensions from stature, proportions and girth.

A :class:`Subject` holds a handful of anthropometric ratios; :func:`dimensions`
turns them into segment lengths and solid radii in metres. The ratios of the
default adult follow the classic segment-length fractions of stature
(Drillis & Contini); children have a larger head and shorter legs.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass

import numpy as np

from capture import EigenbodyError

__all__ = ["Subject", "default_subject", "random_subject", "dimensions", "SUBJECT_RANGES"]


@dataclass(frozen=True)
class Subject:
    """A mannequin's body shape.

    Parameters
    ----------
    stature_m : float
        Standing height, floor to the top of the head, metres.
    leg_frac : float
        Height of the hip joints above the floor, as a fraction of stature.
    arm_frac : float
        Shoulder-to-wrist length as a fraction of stature.
    head_frac : float
        Head height (chin to top) as a fraction of stature.
    shoulder_frac : float
        Distance between the shoulder joints as a fraction of stature.
    hip_frac : float
        Distance between the hip joints as a fraction of stature.
    girth : float
        Build (1 = average): trunk breadth and depth scale with it, limb radii
        with ``girth ** 0.8``.
    kind : str
        ``"adult"`` or ``"child"`` (informative).
    seed : int or None
        The seed :func:`random_subject` drew it from, if any.
    """

    stature_m: float = 1.75
    leg_frac: float = 0.50
    arm_frac: float = 0.33
    head_frac: float = 0.13
    shoulder_frac: float = 0.20
    hip_frac: float = 0.10
    girth: float = 1.0
    kind: str = "adult"
    seed: int | None = None

    def __post_init__(self) -> None:
        for name, (lo, hi) in _HARD_LIMITS.items():
            v = getattr(self, name)
            if not isinstance(v, int | float) or not np.isfinite(v) or not lo <= v <= hi:
                raise EigenbodyError(f"Subject: {name} must be within [{lo}, {hi}], got {v!r}")
        if self.kind not in ("adult", "child"):
            raise EigenbodyError(f"Subject: kind must be 'adult' or 'child', got {self.kind!r}")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping, where: str = "subject") -> Subject:
        if not isinstance(d, Mapping):
            raise EigenbodyError(f"{where}: expected an object, got {type(d).__name__}")
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(d) - known)
        if unknown:
            raise EigenbodyError(f"{where}: unknown subject field(s) {', '.join(unknown)}")
        return cls(**dict(d))


# Physically sensible bounds (checked on construction) and the sampling ranges
# of random_subject per kind.
_HARD_LIMITS = {
    "stature_m": (0.7, 2.3),
    "leg_frac": (0.38, 0.56),
    "arm_frac": (0.26, 0.38),
    "head_frac": (0.10, 0.22),
    "shoulder_frac": (0.15, 0.25),
    "hip_frac": (0.07, 0.13),
    "girth": (0.6, 1.6),
}

SUBJECT_RANGES: dict[str, dict[str, tuple[float, float]]] = {
    "adult": {
        "stature_m": (1.50, 1.95),
        "leg_frac": (0.47, 0.53),
        "arm_frac": (0.31, 0.35),
        "head_frac": (0.12, 0.14),
        "shoulder_frac": (0.18, 0.22),
        "hip_frac": (0.09, 0.11),
        "girth": (0.85, 1.30),
    },
    "child": {
        "stature_m": (0.95, 1.45),
        "leg_frac": (0.42, 0.47),
        "arm_frac": (0.29, 0.32),
        "head_frac": (0.14, 0.18),
        "shoulder_frac": (0.18, 0.21),
        "hip_frac": (0.09, 0.11),
        "girth": (0.85, 1.15),
    },
}


def default_subject() -> Subject:
    """The average adult (1.75 m) that tests and the demo use."""
    return Subject()


def random_subject(seed: int, kind: str = "adult") -> Subject:
    """Draw a plausible subject.

    Parameters
    ----------
    seed : int
        Same seed, same subject.
    kind : {"adult", "child", "any"}
        ``"any"`` draws a child one time in four.

    Returns
    -------
    Subject
    """
    if kind not in ("adult", "child", "any"):
        raise EigenbodyError(f"random_subject: kind must be 'adult', 'child' or 'any', got {kind!r}")
    try:
        rng = np.random.default_rng(int(seed))
    except (TypeError, ValueError) as exc:
        raise EigenbodyError(f"random_subject: seed must be a non-negative integer, got {seed!r}") from exc
    if kind == "any":
        kind = "child" if rng.random() < 0.25 else "adult"
    ranges = SUBJECT_RANGES[kind]
    u = {k: float(rng.random()) for k in ranges}
    vals = {k: lo + u[k] * (hi - lo) for k, (lo, hi) in ranges.items()}
    if kind == "child":
        # Younger (shorter) children have relatively bigger heads and shorter legs.
        lo, hi = ranges["stature_m"]
        young = (hi - vals["stature_m"]) / (hi - lo)
        for k, sign in (("head_frac", 1.0), ("leg_frac", -1.0)):
            a, b = ranges[k]
            t = np.clip(0.5 + sign * (young - 0.5) + 0.3 * (u[k] - 0.5), 0.0, 1.0)
            vals[k] = a + t * (b - a)
    vals = {k: round(v, 4) for k, v in vals.items()}
    return Subject(**vals, kind=kind, seed=int(seed))


def dimensions(subject: Subject) -> dict[str, float]:
    """Segment lengths and radii of a subject, metres.

    Returns
    -------
    dict of str -> float
        Keys: ``hip_h`` (hip joints above the floor at rest), ``trunk`` (hip
        centre to neck base), ``neck``, ``head``, ``shoulder_half``,
        ``shoulder_drop``, ``hip_half``, ``upper_arm``, ``forearm``, ``hand``,
        ``thigh``, ``shank``, ``ankle_h``, ``foot``, and radii ``r_*``.
    """
    H = subject.stature_m
    g = subject.girth
    d: dict[str, float] = {}
    d["ankle_h"] = 0.040 * H
    d["hip_h"] = subject.leg_frac * H
    leg = d["hip_h"] - d["ankle_h"]
    d["thigh"] = 0.47 * leg
    d["shank"] = 0.53 * leg
    d["foot"] = 0.15 * H
    d["head"] = subject.head_frac * H
    d["neck"] = 0.045 * H
    # The top of the head lies 0.95 head heights above the head joint (skull base).
    d["trunk"] = H - d["hip_h"] - d["neck"] - 0.95 * d["head"]
    d["shoulder_half"] = 0.5 * subject.shoulder_frac * H
    d["shoulder_drop"] = 0.03 * H
    d["hip_half"] = 0.5 * subject.hip_frac * H
    arm = subject.arm_frac * H
    d["upper_arm"] = 0.53 * arm
    d["forearm"] = 0.47 * arm
    d["hand"] = 0.105 * H
    # Radii: proportional to stature, times girth (limbs a little less than the trunk).
    lg = g**0.8
    d["r_neck"] = 0.032 * H * lg
    d["r_shoulder"] = 0.031 * H * lg
    d["r_elbow"] = 0.022 * H * lg
    d["r_wrist"] = 0.0165 * H * lg
    d["r_hip"] = 0.052 * H * lg
    d["r_knee"] = 0.032 * H * lg
    d["r_ankle"] = 0.022 * H * lg
    d["r_heel"] = 0.023 * H * lg
    d["r_toe"] = 0.018 * H * lg
    d["r_clavicle"] = 0.030 * H * lg
    d["hand_half_thick"] = 0.012 * H * lg
    d["hand_half_width"] = 0.024 * H * lg
    # Trunk ellipsoid semi-axes (x = across, y = front-back, z = up) and breadth.
    d["pelvis_rx"] = 0.095 * H * g
    d["pelvis_ry"] = 0.062 * H * g
    d["pelvis_rz"] = 0.23 * d["trunk"]
    d["waist_rx"] = 0.080 * H * g
    d["waist_ry"] = 0.056 * H * g
    d["waist_rz"] = 0.29 * d["trunk"]
    d["chest_rx"] = 0.098 * H * g
    d["chest_ry"] = 0.064 * H * g
    d["chest_rz"] = 0.35 * d["trunk"]
    return d
