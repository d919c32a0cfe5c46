"""Posing a subject: forward kinematics, contact fitting, the Body record, voxels.

Body-local frame (before placement): x = the subject's right, y = forward,
z = up, the pelvis joint on the z axis. :func:`pose_body` grounds the body
(lowest point on ``z = 0``), turns it by the heading about the vertical through
the pelvis and moves the pelvis over ``position_m``. Heading 0 faces +y; heading
``h`` faces ``(-sin h, cos h, 0)`` (counter-clockwise seen from above).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from capture import JOINTS, PART_IDS, PARTS, EigenbodyError

from ._pose import DOF_LIMITS_DEG, POSES, Pose
from ._solids import Ellipsoid, RoundCone, Solid, solid_from_dict
from ._subject import Subject, default_subject, dimensions

__all__ = ["Body", "pose_body", "body_from_truth", "voxelize_body", "FINE_PARTS", "TRUTH_VERSION"]

TRUTH_VERSION = 1
_M = np.diag([-1.0, 1.0, 1.0])  # left-right mirror of the body-local frame


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _spinal(ang, prefix):
    r = np.radians
    return _rx(-r(ang(f"{prefix}_flex"))) @ _ry(r(ang(f"{prefix}_bend"))) @ _rz(r(ang(f"{prefix}_twist")))


#: Fine part (solid name) -> chain of ``capture.PARTS``.
FINE_PARTS: dict[str, str] = {
    "pelvis": "trunk", "waist": "trunk", "chest": "trunk",
    "left_clavicle": "trunk", "right_clavicle": "trunk",
    "neck": "head", "head": "head",
}
for _s in ("left", "right"):
    FINE_PARTS.update({f"{_s}_upper_arm": f"{_s}_arm", f"{_s}_forearm": f"{_s}_arm",
                       f"{_s}_hand": f"{_s}_arm", f"{_s}_thigh": f"{_s}_leg",
                       f"{_s}_shank": f"{_s}_leg", f"{_s}_foot": f"{_s}_leg"})

# Solid whose overlap proves a contact made by an effector point.
_EFFECTOR_SOLID = {}
for _s in ("left", "right"):
    _EFFECTOR_SOLID.update({f"{_s}_hand": f"{_s}_hand", f"{_s}_wrist": f"{_s}_forearm",
                            f"{_s}_elbow": f"{_s}_forearm", f"{_s}_knee": f"{_s}_shank",
                            f"{_s}_ankle": f"{_s}_foot"})


def _forward(subject: Subject, angles: Mapping[str, float], dims: dict | None = None):
    """Body-local solids, joints and effector radii for a set of angles (degrees)."""
    d = dims or dimensions(subject)

    def ang(k):
        return float(angles.get(k, 0.0))

    r = np.radians
    joints: dict[str, np.ndarray] = {}
    radius: dict[str, float] = {}
    solids: list[Solid] = []

    R0 = _rz(r(ang("pelvis_yaw"))) @ _ry(r(ang("pelvis_roll"))) @ _rx(-r(ang("pelvis_tilt")))
    p0 = np.array([0.0, 0.0, d["hip_h"]])
    T = d["trunk"]
    R1 = R0 @ _spinal(ang, "spine")
    p1 = p0 + R0 @ [0.0, 0.0, 0.20 * T]
    R2 = R1 @ _spinal(ang, "chest")
    p2 = p1 + R1 @ [0.0, 0.0, 0.35 * T]
    p3 = p2 + R2 @ [0.0, 0.0, 0.45 * T]  # neck base
    R3 = R2 @ _spinal(ang, "neck")
    p4 = p3 + R3 @ [0.0, 0.0, d["neck"]]  # skull base
    h = d["head"]
    head_c = p4 + R3 @ [0.0, 0.08 * h, 0.45 * h]
    joints["pelvis"], joints["neck"] = p0, p3
    joints["head_top"] = head_c + R3 @ [0.0, 0.0, 0.5 * h]
    radius["neck"] = d["r_neck"]

    solids.append(Ellipsoid("pelvis", "trunk", p0 + R0 @ [0.0, -0.01 * T, 0.05 * T], R0,
                            np.array([d["pelvis_rx"], d["pelvis_ry"], d["pelvis_rz"]])))
    solids.append(Ellipsoid("waist", "trunk", p1 + R1 @ [0.0, 0.0, 0.15 * T], R1,
                            np.array([d["waist_rx"], d["waist_ry"], d["waist_rz"]])))
    solids.append(Ellipsoid("chest", "trunk", p2 + R2 @ [0.0, 0.0, 0.12 * T], R2,
                            np.array([d["chest_rx"], d["chest_ry"], d["chest_rz"]])))
    solids.append(RoundCone("neck", "head", p3 - R3 @ [0.0, 0.0, 0.02 * T], p4 + R3 @ [0.0, 0.02 * h, 0.1 * h],
                            d["r_neck"], 0.9 * d["r_neck"]))
    solids.append(Ellipsoid("head", "head", head_c, R3, h * np.array([0.33, 0.42, 0.5])))

    for side, sgn in (("right", 1.0), ("left", -1.0)):
        def lat(R, side=side):
            return R if side == "right" else _M @ R @ _M

        def a(k, side=side):
            return ang(f"{side}_{k}")

        # Shoulder (ISB-like plane / elevation / axial rotation; see _pose).
        pl, el, tw = r(a("shoulder_plane")), r(a("shoulder_elev")), r(a("shoulder_twist"))
        Rs = R2 @ lat(_rz(pl) @ _ry(-el) @ _rz(tw - pl))
        ps = p2 + R2 @ [sgn * d["shoulder_half"], 0.0, 0.45 * T - d["shoulder_drop"]]
        Re = Rs @ lat(_rx(r(a("elbow_flex"))))
        pe = ps + Rs @ [0.0, 0.0, -d["upper_arm"]]
        Rw = Re @ lat(_ry(r(a("wrist_flex"))))
        pw = pe + Re @ [0.0, 0.0, -d["forearm"]]
        hand_c = pw + Rw @ [0.0, 0.0, -0.5 * d["hand"]]
        clav_a = p2 + R2 @ [sgn * 0.3 * d["shoulder_half"], 0.0, 0.45 * T - 1.3 * d["shoulder_drop"]]
        solids.append(RoundCone(f"{side}_clavicle", "trunk", clav_a, ps, d["r_clavicle"],
                                0.9 * d["r_shoulder"]))
        solids.append(RoundCone(f"{side}_upper_arm", f"{side}_arm", ps, pe, d["r_shoulder"], d["r_elbow"]))
        solids.append(RoundCone(f"{side}_forearm", f"{side}_arm", pe, pw, d["r_elbow"], d["r_wrist"]))
        solids.append(Ellipsoid(f"{side}_hand", f"{side}_arm", hand_c, Rw,
                                np.array([d["hand_half_thick"], d["hand_half_width"], 0.5 * d["hand"]])))
        joints[f"{side}_shoulder"], joints[f"{side}_elbow"], joints[f"{side}_wrist"] = ps, pe, pw
        joints[f"{side}_hand"] = hand_c
        radius[f"{side}_shoulder"], radius[f"{side}_elbow"] = d["r_shoulder"], d["r_elbow"]
        radius[f"{side}_wrist"], radius[f"{side}_hand"] = d["r_wrist"], d["hand_half_thick"]

        # Leg.
        Rh = R0 @ lat(_rx(r(a("hip_flex"))) @ _ry(-r(a("hip_abd"))) @ _rz(r(a("hip_rot"))))
        ph = p0 + R0 @ [sgn * d["hip_half"], 0.0, 0.0]
        Rk = Rh @ _rx(-r(a("knee_flex")))
        pk = ph + Rh @ [0.0, 0.0, -d["thigh"]]
        Ra = Rk @ _rx(r(a("ankle_flex")))
        pa = pk + Rk @ [0.0, 0.0, -d["shank"]]
        heel = pa + Ra @ [0.0, -0.22 * d["foot"] + d["r_heel"], -d["ankle_h"] + d["r_heel"]]
        toe = pa + Ra @ [0.0, 0.78 * d["foot"] - d["r_toe"], -d["ankle_h"] + d["r_toe"]]
        # The thighs never overlap each other standing (keeps the legs apart at the crotch).
        r_hip = min(d["r_hip"], 0.97 * d["hip_half"])
        solids.append(RoundCone(f"{side}_thigh", f"{side}_leg", ph, pk, r_hip, d["r_knee"]))
        solids.append(RoundCone(f"{side}_shank", f"{side}_leg", pk, pa, d["r_knee"], d["r_ankle"]))
        solids.append(RoundCone(f"{side}_foot", f"{side}_leg", heel, toe, d["r_heel"], d["r_toe"]))
        joints[f"{side}_hip"], joints[f"{side}_knee"], joints[f"{side}_ankle"] = ph, pk, pa
        radius[f"{side}_hip"], radius[f"{side}_knee"], radius[f"{side}_ankle"] = r_hip, d["r_knee"], d["r_ankle"]
    return solids, joints, radius


@functools.lru_cache(maxsize=64)
def _rest_overlaps(subject: Subject) -> frozenset:
    """Pairs of solids of different parts that overlap where they join (limb roots).

    Measured in a T pose with the legs a little apart, where no limb touches
    anything but its root.
    """
    angles = {"left_shoulder_elev": 90.0, "right_shoulder_elev": 90.0,
              "left_hip_abd": 10.0, "right_hip_abd": 10.0}
    solids, _, _ = _forward(subject, angles)
    return frozenset(_overlapping_pairs(solids, 0.0))


def _overlapping_pairs(solids, tol_m: float) -> set:
    """{(name_a, name_b)} of solids of different parts penetrating by more than tol_m."""
    verts = [s.mesh(n_around=12, n_cap=4, n_len=8)[0] for s in solids]
    boxes = [s.bounds() for s in solids]
    pairs = set()
    for i, a in enumerate(solids):
        for j, b in enumerate(solids):
            if j <= i or a.part == b.part:
                continue
            if np.any(boxes[i][0] > boxes[j][1] + tol_m) or np.any(boxes[j][0] > boxes[i][1] + tol_m):
                continue
            if b.sdf(verts[i]).min() < -tol_m or a.sdf(verts[j]).min() < -tol_m:
                pairs.add((a.name, b.name))
    return pairs


def self_intersections(subject: Subject, angles_deg: Mapping[str, float], tol_m: float = 0.01) -> set:
    """Pairs of solids of different parts that interpenetrate by more than ``tol_m``.

    Pairs that overlap at rest (a limb's root sphere inside the trunk) are not
    counted. Used by :func:`synth.random_pose` to reject impossible poses.
    """
    solids, _, _ = _forward(subject, angles_deg)
    return _overlapping_pairs(solids, tol_m) - _rest_overlaps(subject)


def _min_sdf(solids, points: np.ndarray) -> np.ndarray:
    return np.min(np.stack([s.sdf(points) for s in solids]), axis=0)


def _target_solids(target: str, solids, joints, radius):
    if target in FINE_PARTS:
        return [s for s in solids if s.name == target]
    if target in PART_IDS:
        return [s for s in solids if s.part == target]
    if target in radius:
        return [RoundCone(target, "trunk", joints[target], joints[target], radius[target], radius[target])]
    raise EigenbodyError(f"contact target {target!r} is not a solid, a part or a joint")


def _fit_contacts(subject: Subject, pose: Pose) -> tuple[dict[str, float], float]:
    """Refine the contact angles; returns (angles, worst residual in metres).

    Memoised on the subject and the pose's content (fits are deterministic).
    """
    angles, worst = _fit_contacts_cached(subject, pose.name, tuple(sorted(pose.angles_deg.items())),
                                         pose.contacts)
    return dict(angles), worst


@functools.lru_cache(maxsize=256)
def _fit_contacts_cached(subject: Subject, name: str, angle_items: tuple, contacts: tuple):
    angles, worst = _fit_contacts_uncached(subject, Pose(name, dict(angle_items), contacts))
    return tuple(angles.items()), worst


def _fit_contacts_uncached(subject: Subject, pose: Pose) -> tuple[dict[str, float], float]:
    from scipy.optimize import least_squares

    dims = dimensions(subject)
    dofs = sorted({d for c in pose.contacts for d in c.dofs})
    base = dict(pose.angles_deg)
    lo = np.array([DOF_LIMITS_DEG[k][0] for k in dofs])
    hi = np.array([DOF_LIMITS_DEG[k][1] for k in dofs])
    x0 = np.clip(np.array([base.get(k, 0.0) for k in dofs]), lo + 1e-6, hi - 1e-6)
    reg = 0.01  # metres of residual per radian away from the library angles

    def residuals(x):
        angles = dict(base)
        angles.update(zip(dofs, x, strict=True))
        solids, joints, radius = _forward(subject, angles, dims)
        res = []
        for c in pose.contacts:
            tgt = _target_solids(c.target, solids, joints, radius)
            if c.effector not in joints:
                raise EigenbodyError(f"pose {pose.name!r}: contact effector {c.effector!r} is not a body point")
            p = joints[c.effector][None]
            want = (1.0 - c.depth) * radius[c.effector]
            res.append(float(_min_sdf(tgt, p)[0]) - want)
        return np.concatenate([res, reg * np.radians(x - x0)])

    sol = least_squares(residuals, x0, bounds=(lo, hi), x_scale=10.0, diff_step=1e-4, max_nfev=200)
    angles = dict(base)
    angles.update({k: float(v) for k, v in zip(dofs, sol.x, strict=True)})
    worst = float(np.abs(residuals(sol.x)[: len(pose.contacts)]).max())
    return angles, worst


@dataclass(frozen=True, eq=False)
class Body:
    """A posed, placed mannequin: its solids and joints in the world frame.

    Attributes
    ----------
    solids : tuple of RoundCone / Ellipsoid
        World metres; each has ``.name`` (fine part) and ``.part`` (chain).
    joints_world : mapping str -> (3,) float64
        Every name of ``capture.JOINTS``, metres, world frame (+z up).
    subject : Subject
    pose : Pose
        The pose as posed (contact angles already fitted for this subject).
    position_m : (3,) float64
        Where the pelvis stands: its world x, y, and an added height offset.
    heading_deg : float
        0 faces +y; heading ``h`` faces ``(-sin h, cos h, 0)``.
    contact_residual_m : float
        Worst contact-fit residual (0 for poses without contacts).
    """

    solids: tuple[Solid, ...]
    joints_world: Mapping[str, np.ndarray]
    subject: Subject = field(default_factory=default_subject)
    pose: Pose = field(default_factory=lambda: POSES["t_pose"])
    position_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    heading_deg: float = 0.0
    contact_residual_m: float = 0.0

    def __post_init__(self) -> None:
        missing = [j for j in JOINTS if j not in self.joints_world]
        if missing:
            raise EigenbodyError(f"Body: joints missing: {', '.join(missing)}")
        joints = {k: np.asarray(v, dtype=np.float64).reshape(3) for k, v in self.joints_world.items()}
        object.__setattr__(self, "joints_world", MappingProxyType(joints))
        object.__setattr__(self, "solids", tuple(self.solids))
        object.__setattr__(self, "position_m", np.asarray(self.position_m, dtype=np.float64).reshape(3))

    # ---------------------------------------------------------------- queries
    @property
    def part_ids(self) -> np.ndarray:
        """(n_solids,) uint8 part id of each solid."""
        return np.array([s.part_id for s in self.solids], dtype=np.uint8)

    def solid(self, name: str) -> Solid:
        for s in self.solids:
            if s.name == name:
                return s
        raise EigenbodyError(f"Body: no solid named {name!r}")

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) (3,) float64 world box holding every solid, metres."""
        b = [s.bounds() for s in self.solids]
        return np.min([x[0] for x in b], axis=0), np.max([x[1] for x in b], axis=0)

    def sdf(self, points_world: np.ndarray, chunk: int = 200_000) -> np.ndarray:
        """(n, n_solids) float64 signed distance of each point to each solid (metres)."""
        pts = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
        out = np.empty((pts.shape[0], len(self.solids)))
        for i in range(0, pts.shape[0], chunk):
            blk = pts[i : i + chunk]
            for j, s in enumerate(self.solids):
                out[i : i + chunk, j] = s.sdf(blk)
        return out

    def _boxes(self) -> tuple[np.ndarray, np.ndarray]:
        b = [s.bounds() for s in self.solids]
        return np.array([x[0] for x in b]), np.array([x[1] for x in b])

    def inside(self, points_world: np.ndarray) -> np.ndarray:
        """(n,) bool: the point lies in at least one solid."""
        pts = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
        out = np.zeros(pts.shape[0], dtype=bool)
        lo, hi = self._boxes()
        for j, s in enumerate(self.solids):
            idx = np.flatnonzero(~out & np.all(pts >= lo[j], axis=1) & np.all(pts <= hi[j], axis=1))
            if idx.size:
                out[idx] |= s.inside(pts[idx])
        return out

    def label_points(self, points_world: np.ndarray, chunk: int = 100_000) -> np.ndarray:
        """Part id of each point: the solid holding it, else the nearest solid.

        Where solids overlap (at joints, or at a contact) the point goes to the
        solid it lies deepest in (smallest signed distance); outside the body,
        to the solid with the smallest signed distance. So 0 is never
        returned: carved voxels outside the true body (phantom volume) get the
        part they are closest to.

        Parameters
        ----------
        points_world : (n, 3) float
            World metres.
        chunk : int
            Points handled at a time (memory).

        Returns
        -------
        (n,) uint8
            Ids of ``capture.PART_IDS`` (1..6).
        """
        pts = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
        out = np.empty(pts.shape[0], dtype=np.uint8)
        for i in range(0, pts.shape[0], chunk):
            out[i : i + chunk] = self.part_ids[self._nearest_solid(pts[i : i + chunk])]
        return out

    def _nearest_solid(self, pts: np.ndarray) -> np.ndarray:
        """(n,) index of the solid of smallest signed distance, solids holding a point first."""
        n, S = pts.shape[0], len(self.solids)
        lo, hi = self._boxes()
        best = np.full(n, np.inf)
        arg = np.zeros(n, dtype=np.int64)
        held = np.zeros(n, dtype=bool)
        # Inside: only solids whose box holds the point can hold it.
        for j, s in enumerate(self.solids):
            idx = np.flatnonzero(np.all(pts >= lo[j], axis=1) & np.all(pts <= hi[j], axis=1))
            if not idx.size:
                continue
            ins = s.inside(pts[idx])
            idx = idx[ins]
            if not idx.size:
                continue
            d = np.minimum(s.sdf(pts[idx]), -1e-12)
            better = d < best[idx]
            best[idx[better]], arg[idx[better]] = d[better], j
            held[idx] = True
        rest = np.flatnonzero(~held)
        if not rest.size:
            return arg
        q = pts[rest]
        # Outside: a solid lies within its box, so the distance to the box is a
        # lower bound of the distance to the solid. Evaluate the solid of the
        # nearest box first, then only solids whose box is nearer than the
        # best distance found (with a margin for the ellipsoid estimate).
        box_d = np.stack([np.linalg.norm(np.maximum(np.maximum(lo[j] - q, q - hi[j]), 0.0), axis=1)
                          for j in range(S)], axis=1)
        first = np.argmin(box_d, axis=1)
        d_out = np.full(q.shape[0], np.inf)
        a_out = first.copy()
        for j in range(S):
            idx = np.flatnonzero(first == j)
            if idx.size:
                d_out[idx] = self.solids[j].sdf(q[idx])
        for j in range(S):
            idx = np.flatnonzero((box_d[:, j] < 1.5 * d_out + 0.01) & (first != j))
            if not idx.size:
                continue
            d = self.solids[j].sdf(q[idx])
            better = d < d_out[idx]
            d_out[idx[better]], a_out[idx[better]] = d[better], j
        arg[rest] = a_out
        return arg

    def to_trimesh(self, n_around: int = 32):
        """The body as one ``trimesh.Trimesh`` (solids concatenated, overlapping), world metres.

        Face colours are :data:`synth.PART_COLORS_RGB` of each solid's part;
        export it with ``mesh.export("body.ply")``.
        """
        import trimesh

        from ._render import PART_COLORS_RGB

        meshes = []
        for s in self.solids:
            v, f = s.mesh(n_around=n_around, n_cap=max(4, n_around // 4))
            m = trimesh.Trimesh(v, f, process=False)
            m.visual.face_colors = np.append(PART_COLORS_RGB[s.part_id], 255)
            meshes.append(m)
        return trimesh.util.concatenate(meshes)

    def penetration_m(self, solid_name: str, target: str) -> float:
        """How deep a solid's surface sinks into a target (solid or part), metres.

        Positive when they overlap (touch), negative: the gap between them.
        """
        s = self.solid(solid_name)
        tgt = [t for t in self.solids if t.name == target or t.part == target]
        if not tgt:
            raise EigenbodyError(f"Body: no solid or part named {target!r}")
        v, _ = s.mesh(n_around=48, n_cap=16, n_len=24)
        depth = -float(_min_sdf(tgt, v).min())
        for t in tgt:
            tv, _ = t.mesh(n_around=48, n_cap=16, n_len=24)
            depth = max(depth, -float(s.sdf(tv).min()))
        return depth

    def contacts_made(self) -> dict[str, float]:
        """For each contact of the pose: ``"effector->target"`` -> penetration (m, > 0 = touching)."""
        out = {}
        for c in self.pose.contacts:
            out[f"{c.effector}->{c.target}"] = self.penetration_m(
                _EFFECTOR_SOLID[c.effector], _target_name(c.target)
            )
        return out

    # ------------------------------------------------------------------ truth
    def to_truth(self) -> dict:
        """JSON-serialisable ground truth: joints, solids with part ids, subject, pose."""
        return {
            "truth_version": TRUTH_VERSION,
            "generator": "synth",
            "joints_world": {j: self.joints_world[j].tolist() for j in JOINTS},
            "solids": [s.to_dict() for s in self.solids],
            "parts": {p: PART_IDS[p] for p in PARTS},
            "subject": self.subject.to_dict(),
            "pose": self.pose.to_dict(),
            "position_m": self.position_m.tolist(),
            "heading_deg": float(self.heading_deg),
            "contact_residual_m": float(self.contact_residual_m),
            "units": "m",
            "frame": "world, +z up",
        }

    @classmethod
    def from_truth(cls, d: Mapping, where: str = "truth") -> Body:
        """Rebuild a Body from :meth:`to_truth` (for example a capture's ``truth/<frame>.json``)."""
        if not isinstance(d, Mapping):
            raise EigenbodyError(f"{where}: expected a truth object, got {type(d).__name__}")
        for key in ("joints_world", "solids"):
            if key not in d:
                raise EigenbodyError(f"{where}: truth has no {key!r}; was it written by synth?")
        solids = tuple(solid_from_dict(s, where) for s in d["solids"])
        if not solids:
            raise EigenbodyError(f"{where}: truth lists no solids")
        try:
            joints = {k: np.asarray(v, dtype=np.float64).reshape(3) for k, v in d["joints_world"].items()}
        except (TypeError, ValueError, AttributeError) as exc:
            raise EigenbodyError(f"{where}: malformed joints_world: {exc}") from exc
        subject = Subject.from_dict(d["subject"], where) if "subject" in d else default_subject()
        pose = Pose.from_dict(d["pose"], where) if "pose" in d else Pose("unknown")
        return cls(solids, joints, subject, pose, d.get("position_m", [0.0, 0.0, 0.0]),
                   float(d.get("heading_deg", 0.0)), float(d.get("contact_residual_m", 0.0)))


def _target_name(target: str) -> str:
    # Joint targets are proved by the limb solids around the joint.
    for s in ("left", "right"):
        if target == f"{s}_knee":
            return f"{s}_leg"
        if target in (f"{s}_elbow", f"{s}_wrist"):
            return f"{s}_arm"
    return target


def body_from_truth(d: Mapping, where: str = "truth") -> Body:
    """Rebuild the labeller from a capture frame's truth (see :meth:`Body.from_truth`)."""
    return Body.from_truth(d, where)


def _transform_solid(s: Solid, R: np.ndarray, t: np.ndarray) -> Solid:
    if isinstance(s, RoundCone):
        return RoundCone(s.name, s.part, R @ s.a_world + t, R @ s.b_world + t, s.r_a_m, s.r_b_m)
    return Ellipsoid(s.name, s.part, R @ s.center_world + t, R @ s.axes_world, s.radii_m)


def pose_body(subject: Subject, pose: Pose | str, position_m=(0.0, 0.0, 0.0),
              heading_deg: float = 0.0) -> Body:
    """Pose and place a subject.

    Parameters
    ----------
    subject : Subject
    pose : Pose or str
        A pose, or the name of one in :data:`synth.POSES`. Its contacts are
        fitted for this subject (the fitted angles stay within the limits).
    position_m : (3,) float
        World x, y of the pelvis; the third entry lifts the grounded body.
    heading_deg : float
        Rotation about +z; 0 faces +y, ``h`` faces ``(-sin h, cos h, 0)``.

    Returns
    -------
    Body
        Standing on ``z = position_m[2]`` (its lowest point).
    """
    if isinstance(pose, str):
        if pose not in POSES:
            raise EigenbodyError(f"pose_body: unknown pose {pose!r}; poses are {', '.join(POSES)}")
        pose = POSES[pose]
    if not isinstance(subject, Subject):
        raise EigenbodyError(f"pose_body: subject must be a synth.Subject, got {type(subject).__name__}")
    pos = np.asarray(position_m, dtype=np.float64).reshape(-1)
    if pos.shape != (3,) or not np.all(np.isfinite(pos)):
        raise EigenbodyError(f"pose_body: position_m must be 3 finite numbers, got {position_m!r}")
    try:
        heading = float(heading_deg)
    except (TypeError, ValueError) as exc:
        raise EigenbodyError(f"pose_body: heading_deg must be a number, got {heading_deg!r}") from exc
    residual = 0.0
    if pose.contacts:
        angles, residual = _fit_contacts(subject, pose)
        pose = Pose(pose.name, angles, pose.contacts)
    solids, joints, _ = _forward(subject, pose.angles_deg)
    z_min = min(float(s.bounds()[0][2]) for s in solids)
    R = _rz(np.radians(heading))
    t = np.array([pos[0], pos[1], pos[2] - z_min])
    solids = [_transform_solid(s, R, t) for s in solids]
    joints_w = {k: R @ joints[k] + t for k in JOINTS}
    return Body(tuple(solids), joints_w, subject, pose, pos, heading, residual)


def voxelize_body(body: Body, voxel_size_m: float):
    """Occupancy and part labels of a body on a voxel lattice.

    Follows ``carve.VoxelGrid``'s conventions: arrays are ``(nx, ny, nz)``
    indexed ``[i, j, k]`` along world ``x, y, z``; ``origin_m`` is the centre of
    voxel ``(0, 0, 0)``, voxel ``(i, j, k)`` is centred at
    ``origin_m + voxel_size_m * (i, j, k)``. The lattice is aligned to
    multiples of ``voxel_size_m`` and covers the body with one voxel to spare.
    A voxel is occupied when its centre is inside the body.

    Parameters
    ----------
    body : Body
    voxel_size_m : float
        Edge length, metres.

    Returns
    -------
    origin_m : (3,) float64
    occupancy : (nx, ny, nz) bool
    labels : (nx, ny, nz) uint8
        Part id of every occupied voxel (0 elsewhere).
    """
    try:
        vs = float(voxel_size_m)
    except (TypeError, ValueError) as exc:
        raise EigenbodyError(f"voxelize_body: voxel_size_m must be a number, got {voxel_size_m!r}") from exc
    if not np.isfinite(vs) or vs <= 0:
        raise EigenbodyError(f"voxelize_body: voxel_size_m must be positive, got {voxel_size_m!r}")
    lo, hi = body.bounds()
    ilo = np.floor(lo / vs).astype(np.int64) - 1
    ihi = np.ceil(hi / vs).astype(np.int64) + 1
    shape = tuple(int(v) for v in ihi - ilo + 1)
    if np.prod(shape) > 400_000_000:
        raise EigenbodyError(f"voxelize_body: {shape} voxels at {vs} m is too many; use a larger voxel_size_m")
    origin = ilo * vs
    best = np.full(shape, np.inf)
    labels = np.zeros(shape, dtype=np.uint8)
    for s in body.solids:
        slo, shi = s.bounds()
        a = np.clip(np.floor((slo - origin) / vs).astype(np.int64), 0, np.array(shape) - 1)
        b = np.clip(np.ceil((shi - origin) / vs).astype(np.int64), 0, np.array(shape) - 1) + 1
        ax = [origin[i] + vs * np.arange(a[i], b[i]) for i in range(3)]
        g = np.stack(np.meshgrid(*ax, indexing="ij"), axis=-1).reshape(-1, 3)
        d = s.sdf(g)
        d = np.where(s.inside(g), np.minimum(d, -1e-12), np.inf)
        d = d.reshape(b[0] - a[0], b[1] - a[1], b[2] - a[2])
        blk = np.s_[a[0] : b[0], a[1] : b[1], a[2] : b[2]]
        better = d < best[blk]
        best[blk] = np.where(better, d, best[blk])
        labels[blk] = np.where(better, s.part_id, labels[blk])
    occupancy = np.isfinite(best)
    return origin.astype(np.float64), occupancy, labels
