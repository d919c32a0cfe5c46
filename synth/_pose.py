"""Joint angles with anatomical limits, the named pose library and a sampler.

Angles are in degrees. Every lateral angle exists for both sides
(``left_...``/``right_...``) with mirror-symmetric meaning, so a pose and its
mirror image (:func:`mirror_pose`) swap sides. Sign conventions, for a subject
standing at rest (arms hanging, palms towards the thighs):

- ``pelvis_tilt``, ``spine_flex``, ``chest_flex``, ``neck_flex``: forward bend.
- ``*_bend``, ``pelvis_roll``: lean to the subject's right.
- ``*_twist``, ``pelvis_yaw``: turn to the subject's left (counter-clockwise seen from above).
- ``*_shoulder_plane``: the plane the arm is raised in, 0 = sideways (abduction),
  90 = forwards (flexion), 180 = across to the other side, negative = backwards;
  ``*_shoulder_elev``: how far the arm is raised from hanging (0) to straight up (180);
  ``*_shoulder_twist``: rotation about the upper arm, positive = inwards.
- ``*_elbow_flex``, ``*_knee_flex``: bending from straight (0).
- ``*_wrist_flex``: palm towards the forearm; ``*_ankle_flex``: toes up (dorsiflexion).
- ``*_hip_flex``: thigh forwards; ``*_hip_abd``: thigh sideways, outwards;
  ``*_hip_rot``: toes turned inwards.

A pose may list :class:`Contact` constraints; :func:`synth.pose_body` refines
the listed angles (within their limits) for the subject at hand so that the
effector really touches its target, whatever the body's proportions.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from capture import EigenbodyError

__all__ = [
    "DOF_LIMITS_DEG",
    "Contact",
    "Pose",
    "POSES",
    "POSE_CLASS",
    "random_pose",
    "mirror_pose",
    "interpolate_poses",
]

_CENTRAL = {
    "pelvis_tilt": (-30.0, 90.0),
    "pelvis_roll": (-30.0, 30.0),
    "pelvis_yaw": (-45.0, 45.0),
    "spine_flex": (-30.0, 60.0),
    "spine_bend": (-30.0, 30.0),
    "spine_twist": (-30.0, 30.0),
    "chest_flex": (-20.0, 40.0),
    "chest_bend": (-20.0, 20.0),
    "chest_twist": (-30.0, 30.0),
    "neck_flex": (-50.0, 60.0),
    "neck_bend": (-40.0, 40.0),
    "neck_twist": (-70.0, 70.0),
}
_LATERAL = {
    "shoulder_plane": (-90.0, 180.0),
    "shoulder_elev": (0.0, 180.0),
    "shoulder_twist": (-90.0, 90.0),
    "elbow_flex": (0.0, 150.0),
    "wrist_flex": (-70.0, 80.0),
    "hip_flex": (-20.0, 130.0),
    "hip_abd": (-30.0, 50.0),
    "hip_rot": (-40.0, 45.0),
    "knee_flex": (0.0, 150.0),
    "ankle_flex": (-50.0, 30.0),
}
#: Anatomical range of every angle, degrees: name -> (lowest, highest).
DOF_LIMITS_DEG: dict[str, tuple[float, float]] = dict(_CENTRAL)
for _side in ("left", "right"):
    for _k, _v in _LATERAL.items():
        DOF_LIMITS_DEG[f"{_side}_{_k}"] = _v

# Angles whose sign flips under a left-right mirror.
_MIRROR_NEGATE = {"pelvis_roll", "pelvis_yaw", "spine_bend", "spine_twist", "chest_bend",
                  "chest_twist", "neck_bend", "neck_twist"}


def _mirror_name(name: str) -> str:
    if name.startswith("left_"):
        return "right_" + name[5:]
    if name.startswith("right_"):
        return "left_" + name[6:]
    return name


@dataclass(frozen=True)
class Contact:
    """A self-contact a pose must make.

    Parameters
    ----------
    effector : str
        A point of the body: a joint of ``capture.JOINTS`` (e.g. ``"right_wrist"``)
        or a hand centre (``"left_hand"``/``"right_hand"``).
    target : str
        A fine solid name (``"head"``, ``"pelvis"``, ``"left_upper_arm"``, ...),
        a chain of ``capture.PARTS`` (any of its solids), or a joint name
        (the limb sphere around that joint).
    dofs : tuple of str
        Angles the fit may change (names of :data:`DOF_LIMITS_DEG`).
    depth : float
        Fraction of the effector's radius that sinks into the target (> 0:
        the solids overlap).
    """

    effector: str
    target: str
    dofs: tuple[str, ...]
    depth: float = 0.3

    def mirrored(self) -> Contact:
        return Contact(_mirror_name(self.effector), _mirror_name(self.target),
                       tuple(_mirror_name(d) for d in self.dofs), self.depth)

    def to_dict(self) -> dict:
        return {"effector": self.effector, "target": self.target, "dofs": list(self.dofs),
                "depth": self.depth}


@dataclass(frozen=True, eq=False)
class Pose:
    """A named set of joint angles (degrees); angles not given are 0 (rest).

    Parameters
    ----------
    name : str
    angles_deg : mapping str -> float
        Names from :data:`DOF_LIMITS_DEG`, each within its limits.
    contacts : tuple of Contact
        Self-contacts to enforce for each subject (see :func:`synth.pose_body`).
    """

    name: str
    angles_deg: Mapping[str, float] = field(default_factory=dict)
    contacts: tuple[Contact, ...] = ()

    def __post_init__(self) -> None:
        angles = {}
        for k, v in dict(self.angles_deg).items():
            if k not in DOF_LIMITS_DEG:
                raise EigenbodyError(
                    f"pose {self.name!r}: unknown angle {k!r}; angles are {', '.join(DOF_LIMITS_DEG)}"
                )
            try:
                v = float(v)
            except (TypeError, ValueError) as exc:
                raise EigenbodyError(f"pose {self.name!r}: angle {k} must be a number, got {v!r}") from exc
            lo, hi = DOF_LIMITS_DEG[k]
            if not (lo - 1e-9 <= v <= hi + 1e-9):
                raise EigenbodyError(
                    f"pose {self.name!r}: angle {k} = {v} deg is outside its limits [{lo}, {hi}]"
                )
            angles[k] = v
        for c in self.contacts:
            bad = [d for d in c.dofs if d not in DOF_LIMITS_DEG]
            if bad:
                raise EigenbodyError(f"pose {self.name!r}: contact names unknown angle(s) {bad}")
        object.__setattr__(self, "angles_deg", MappingProxyType(angles))
        object.__setattr__(self, "contacts", tuple(self.contacts))

    def angle(self, name: str) -> float:
        """The angle in degrees (0 when not set)."""
        return float(self.angles_deg.get(name, 0.0))

    def vector_deg(self) -> np.ndarray:
        """(len(DOF_LIMITS_DEG),) float64 every angle in :data:`DOF_LIMITS_DEG` order."""
        return np.array([self.angle(k) for k in DOF_LIMITS_DEG])

    def with_angles(self, angles_deg: Mapping[str, float], name: str | None = None,
                    contacts: tuple[Contact, ...] | None = None) -> Pose:
        merged = dict(self.angles_deg)
        merged.update(angles_deg)
        return Pose(self.name if name is None else name, merged,
                    self.contacts if contacts is None else contacts)

    def to_dict(self) -> dict:
        return {"name": self.name, "angles_deg": dict(self.angles_deg),
                "contacts": [c.to_dict() for c in self.contacts]}

    @classmethod
    def from_dict(cls, d: Mapping, where: str = "pose") -> Pose:
        if not isinstance(d, Mapping) or "name" not in d:
            raise EigenbodyError(f"{where}: expected an object with a 'name'")
        try:
            contacts = tuple(
                Contact(str(c["effector"]), str(c["target"]), tuple(c["dofs"]), float(c.get("depth", 0.3)))
                for c in d.get("contacts", [])
            )
            angles = dict(d.get("angles_deg", {}))
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise EigenbodyError(f"{where}: malformed pose {d.get('name')!r}: {exc!r}") from exc
        return cls(str(d["name"]), angles, contacts)


def mirror_pose(pose: Pose, name: str | None = None) -> Pose:
    """The left-right mirror image of a pose."""
    angles = {}
    for k, v in pose.angles_deg.items():
        angles[_mirror_name(k)] = -v if k in _MIRROR_NEGATE else v
    return Pose(name or f"{pose.name}_mirrored", angles, tuple(c.mirrored() for c in pose.contacts))


def interpolate_poses(a: Pose, b: Pose, t: float, name: str | None = None) -> Pose:
    """Angles linearly between ``a`` (t = 0) and ``b`` (t = 1); contacts of the nearer end.

    Contacts are kept only at the end points (t = 0 or 1) so that the
    in-between frames move smoothly.
    """
    t = float(t)
    angles = {k: (1 - t) * a.angle(k) + t * b.angle(k)
              for k in set(a.angles_deg) | set(b.angles_deg)}
    contacts = a.contacts if t <= 0.0 else b.contacts if t >= 1.0 else ()
    return Pose(name or f"{a.name}->{b.name}@{t:.3f}", angles, contacts)


def _sym(**kw: float) -> dict[str, float]:
    """Expand ``shoulder_elev=90`` into both sides (central names pass through)."""
    out = {}
    for k, v in kw.items():
        if k in _CENTRAL:
            out[k] = v
        else:
            out[f"left_{k}"] = v
            out[f"right_{k}"] = v
    return out


_ARM = ("shoulder_plane", "shoulder_elev", "shoulder_twist", "elbow_flex")


def _arm(side: str) -> tuple[str, ...]:
    return tuple(f"{side}_{k}" for k in _ARM)


def _build_library() -> tuple[dict[str, Pose], dict[str, str]]:
    P: dict[str, Pose] = {}
    C: dict[str, str] = {}

    def add(cls: str, name: str, angles: dict, contacts: tuple[Contact, ...] = ()) -> None:
        P[name] = Pose(name, angles, contacts)
        C[name] = cls

    # ---------------------------------------------------------------- open
    add("open", "t_pose", _sym(shoulder_elev=90.0))
    add("open", "a_pose", _sym(shoulder_elev=45.0, elbow_flex=5.0))
    add("open", "star", _sym(shoulder_elev=135.0, hip_abd=25.0))
    add("open", "walk", {
        "right_hip_flex": 25.0, "right_knee_flex": 8.0, "right_ankle_flex": 5.0,
        "left_hip_flex": -15.0, "left_knee_flex": 25.0, "left_ankle_flex": -15.0,
        "left_shoulder_plane": 90.0, "left_shoulder_elev": 25.0, "left_elbow_flex": 25.0,
        "right_shoulder_plane": -90.0, "right_shoulder_elev": 20.0, "right_elbow_flex": 15.0,
        "left_shoulder_twist": 20.0, "right_shoulder_twist": 20.0,
    })
    add("open", "run", {
        "spine_flex": 10.0,
        "right_hip_flex": 60.0, "right_knee_flex": 75.0, "right_ankle_flex": 10.0,
        "left_hip_flex": -15.0, "left_knee_flex": 45.0, "left_ankle_flex": -30.0,
        "left_shoulder_plane": 90.0, "left_shoulder_elev": 45.0, "left_elbow_flex": 95.0,
        "right_shoulder_plane": -60.0, "right_shoulder_elev": 40.0, "right_elbow_flex": 80.0,
        "left_shoulder_twist": 30.0, "right_shoulder_twist": 20.0,
    })
    add("open", "reach_up", _sym(shoulder_plane=60.0, shoulder_elev=165.0, elbow_flex=5.0,
                                 neck_flex=-15.0))
    # ------------------------------------------------------------- contact
    add("contact", "hands_on_hips",
        _sym(shoulder_plane=-30.0, shoulder_elev=50.0, shoulder_twist=60.0, elbow_flex=90.0),
        (Contact("left_hand", "pelvis", _arm("left")), Contact("right_hand", "pelvis", _arm("right"))))
    add("contact", "arms_crossed",
        _sym(shoulder_plane=110.0, shoulder_elev=35.0, shoulder_twist=40.0, elbow_flex=115.0),
        (Contact("right_hand", "left_upper_arm", _arm("right")),
         Contact("left_hand", "right_upper_arm", _arm("left"))))
    add("contact", "hand_on_head",
        {"right_shoulder_plane": 30.0, "right_shoulder_elev": 150.0, "right_shoulder_twist": 0.0,
         "right_elbow_flex": 120.0, "left_shoulder_elev": 10.0},
        (Contact("right_hand", "head", _arm("right"), depth=0.15),))
    add("contact", "arms_at_sides",
        _sym(shoulder_plane=180.0, shoulder_elev=2.0, elbow_flex=5.0),
        (Contact("right_elbow", "trunk", _arm("right"), depth=0.25),
         Contact("right_wrist", "trunk", _arm("right"), depth=0.25),
         Contact("left_elbow", "trunk", _arm("left"), depth=0.25),
         Contact("left_wrist", "trunk", _arm("left"), depth=0.25)))
    add("contact", "hands_clasped",
        _sym(shoulder_plane=100.0, shoulder_elev=30.0, shoulder_twist=30.0, elbow_flex=70.0),
        (Contact("right_hand", "left_hand", _arm("right"), depth=0.5),
         Contact("left_hand", "right_hand", _arm("left"), depth=0.5)))
    add("contact", "hand_on_knee",
        {"spine_flex": 15.0, "left_hip_flex": 75.0, "left_knee_flex": 90.0,
         "right_shoulder_plane": 130.0, "right_shoulder_elev": 50.0, "right_elbow_flex": 20.0,
         "left_shoulder_elev": 15.0},
        (Contact("right_hand", "left_knee", _arm("right") + ("spine_flex",), depth=0.2),))
    # --------------------------------------------------------------- other
    add("other", "stand", _sym(shoulder_elev=8.0, elbow_flex=10.0))
    add("other", "sit", _sym(hip_flex=90.0, knee_flex=5.0, spine_flex=5.0, shoulder_plane=90.0,
                             shoulder_elev=25.0, elbow_flex=30.0, ankle_flex=-10.0))
    add("other", "kneel", _sym(knee_flex=90.0, ankle_flex=-45.0, shoulder_elev=10.0, elbow_flex=10.0))
    add("other", "crouch", _sym(hip_flex=115.0, knee_flex=130.0, ankle_flex=30.0, spine_flex=25.0,
                                shoulder_plane=90.0, shoulder_elev=50.0, elbow_flex=20.0))
    add("other", "lean", {"spine_bend": 20.0, "chest_bend": 12.0, "neck_bend": -10.0,
                          "left_shoulder_elev": 30.0, "right_shoulder_elev": 25.0,
                          "right_hip_abd": 5.0, "left_hip_abd": 5.0})
    add("other", "leg_raised", {"right_hip_flex": 70.0, "right_knee_flex": 15.0,
                                "left_shoulder_elev": 60.0, "right_shoulder_elev": 60.0})
    add("other", "bow", _sym(pelvis_tilt=20.0, spine_flex=30.0, chest_flex=15.0, shoulder_plane=90.0,
                             shoulder_elev=20.0, elbow_flex=10.0))
    add("other", "wave", {"right_shoulder_elev": 100.0, "right_shoulder_twist": -60.0,
                          "right_elbow_flex": 80.0, "left_shoulder_elev": 10.0, "neck_twist": -15.0})
    return P, C


#: The named pose library: name -> Pose.
POSES: dict[str, Pose]
#: Pose name -> "open" | "contact" | "other".
POSE_CLASS: dict[str, str]
POSES, POSE_CLASS = _build_library()

# Spread of the random sampler around rest, as a fraction of each half-range;
# the trunk and neck stay closer to upright than the limbs.
_SAMPLER_SPREAD = {"pelvis": 0.15, "spine": 0.3, "chest": 0.3, "neck": 0.3}


def random_pose(rng: np.random.Generator, name: str = "random", max_tries: int = 200) -> Pose:
    """Draw a pose within :data:`DOF_LIMITS_DEG` whose limbs do not pass through the body.

    Each angle is drawn from a normal distribution centred inside its range
    (near rest for the trunk) and clipped to the limits, so that every angle
    is anatomically possible and the body is mostly upright. Draws in which
    solids of different parts interpenetrate by more than 1 cm (for the
    default subject; touching is allowed) are rejected and drawn again.

    Parameters
    ----------
    rng : numpy.random.Generator
    name : str
    max_tries : int
        Draws before giving up on the collision test (the last draw is kept).
    """
    if not isinstance(rng, np.random.Generator):
        raise EigenbodyError(f"random_pose: rng must be a numpy.random.Generator, got {type(rng).__name__}")
    from ._body import self_intersections
    from ._subject import default_subject

    subject = default_subject()
    for _ in range(max_tries):
        angles = _draw_angles(rng)
        if not self_intersections(subject, angles):
            break
    return Pose(name, angles)


def _draw_angles(rng: np.random.Generator) -> dict[str, float]:
    angles = {}
    for k, (lo, hi) in DOF_LIMITS_DEG.items():
        base = k.split("_")[0]
        if base in _SAMPLER_SPREAD:
            centre, spread = 0.0, _SAMPLER_SPREAD[base] * 0.5 * (hi - lo)
        else:
            centre, spread = 0.5 * (lo + hi), 0.35 * (hi - lo)
            if k.endswith(("hip_flex", "knee_flex")):
                centre, spread = lo + 0.2 * (hi - lo), 0.2 * (hi - lo)
        angles[k] = float(np.clip(rng.normal(centre, spread), lo, hi))
    # Keep at least one leg nearly straight so the body stands on it.
    side = "left" if rng.random() < 0.5 else "right"
    angles[f"{side}_hip_flex"] = float(np.clip(angles[f"{side}_hip_flex"], -15.0, 20.0))
    angles[f"{side}_knee_flex"] = float(np.clip(angles[f"{side}_knee_flex"], 0.0, 20.0))
    return angles
