"""The primitive solids a mannequin is made of: round cones and ellipsoids.

Each solid knows its exact inside test, a signed distance (exact for round
cones, a tight first-order estimate for ellipsoids), its lowest point, a
triangle mesh for rendering, and a JSON form for the truth files. All
coordinates are world metres.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from capture import PART_IDS, EigenbodyError

__all__ = ["RoundCone", "Ellipsoid", "Solid", "solid_from_dict"]


def _ring_mesh(profile: np.ndarray, frame: np.ndarray, origin: np.ndarray, n_around: int):
    """Mesh of revolution: profile (m, 2) of (axial, radial) from pole to pole."""
    ang = np.linspace(0.0, 2 * np.pi, n_around, endpoint=False)
    ca, sa = np.cos(ang), np.sin(ang)
    axial = profile[:, 0]
    inner = profile[1:-1]
    m = inner.shape[0]
    ring = np.empty((m, n_around, 3))
    ring[..., 0] = inner[:, 1, None] * ca
    ring[..., 1] = inner[:, 1, None] * sa
    ring[..., 2] = inner[:, 0, None]
    verts_local = np.vstack(
        [[0.0, 0.0, axial[0]], ring.reshape(-1, 3), [0.0, 0.0, axial[-1]]]
    )
    faces = []
    idx = np.arange(n_around)
    nxt = (idx + 1) % n_around
    # bottom cap fan (pole 0), outward normals point towards -axis
    faces.append(np.stack([np.zeros(n_around, int), 1 + nxt, 1 + idx], axis=1))
    for r in range(m - 1):
        a = 1 + r * n_around + idx
        b = 1 + r * n_around + nxt
        c = 1 + (r + 1) * n_around + idx
        d = 1 + (r + 1) * n_around + nxt
        faces.append(np.stack([a, b, d], axis=1))
        faces.append(np.stack([a, d, c], axis=1))
    top = 1 + m * n_around
    last = 1 + (m - 1) * n_around
    faces.append(np.stack([np.full(n_around, top), last + idx, last + nxt], axis=1))
    verts = verts_local @ frame.T + origin
    return verts, np.vstack(faces).astype(np.int64)


def _frame_from_axis(axis: np.ndarray) -> np.ndarray:
    """(3, 3) rotation whose third column is the unit ``axis``."""
    z = axis / np.linalg.norm(axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=1)


@dataclass(frozen=True, eq=False)
class RoundCone:
    """Two spheres joined by their tangent cone (a tapered capsule).

    Parameters
    ----------
    name : str
        Fine part name, e.g. ``"left_forearm"``.
    part : str
        One of ``capture.PARTS``.
    a_world, b_world : (3,) float64
        Sphere centres, world metres (``a`` is the proximal end).
    r_a_m, r_b_m : float
        Sphere radii, metres.
    """

    name: str
    part: str
    a_world: np.ndarray
    b_world: np.ndarray
    r_a_m: float
    r_b_m: float

    kind = "round_cone"

    @property
    def part_id(self) -> int:
        return PART_IDS[self.part]

    def sdf(self, points_world: np.ndarray) -> np.ndarray:
        """(n,) float64 exact signed distance (metres, negative inside)."""
        p = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
        a, b = np.asarray(self.a_world), np.asarray(self.b_world)
        r1, r2 = float(self.r_a_m), float(self.r_b_m)
        ba = b - a
        l2 = float(ba @ ba)
        if l2 < 1e-18:
            return np.linalg.norm(p - a, axis=1) - max(r1, r2)
        rr = r1 - r2
        a2 = l2 - rr * rr
        il2 = 1.0 / l2
        pa = p - a
        y = pa @ ba
        z = y - l2
        x2 = np.sum((pa * l2 - np.outer(y, ba)) ** 2, axis=1)
        y2 = y * y * l2
        z2 = z * z * l2
        k = np.sign(rr) * rr * rr * x2
        d_mid = (np.sqrt(np.maximum(x2 * a2 * il2, 0.0)) + y * rr) * il2 - r1
        d_b = np.sqrt(x2 + z2) * il2 - r2
        d_a = np.sqrt(x2 + y2) * il2 - r1
        return np.where(np.sign(z) * a2 * z2 > k, d_b, np.where(np.sign(y) * a2 * y2 < k, d_a, d_mid))

    def inside(self, points_world: np.ndarray) -> np.ndarray:
        return self.sdf(points_world) <= 0.0

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) axis-aligned box holding the solid, metres."""
        a, b = np.asarray(self.a_world), np.asarray(self.b_world)
        lo = np.minimum(a - self.r_a_m, b - self.r_b_m)
        hi = np.maximum(a + self.r_a_m, b + self.r_b_m)
        return lo, hi

    def mesh(self, n_around: int = 24, n_cap: int = 6, n_len: int = 1):
        """(vertices (v, 3) float64, faces (f, 3) int64) with vertices on the surface.

        ``n_len`` splits the straight (conical) part into that many rings
        (1 is enough to render it; more give surface samples along it).
        """
        a, b = np.asarray(self.a_world), np.asarray(self.b_world)
        r1, r2 = float(self.r_a_m), float(self.r_b_m)
        L = float(np.linalg.norm(b - a))
        axis = (b - a) / L if L > 1e-12 else np.array([0.0, 0.0, 1.0])
        s = np.clip((r1 - r2) / L, -1.0, 1.0) if L > 1e-12 else 0.0
        phi_t = np.pi / 2 + np.arcsin(s)  # polar angle (from -axis) of the tangent line
        phi_a = np.linspace(0.0, phi_t, n_cap + 1)
        phi_b = np.linspace(phi_t, np.pi, n_cap + 1)
        prof_a = np.stack([-r1 * np.cos(phi_a), r1 * np.sin(phi_a)], axis=1)
        prof_b = np.stack([L - r2 * np.cos(phi_b), r2 * np.sin(phi_b)], axis=1)
        w = np.linspace(0.0, 1.0, max(int(n_len), 1) + 1)[1:-1, None]
        prof_mid = (1 - w) * prof_a[-1] + w * prof_b[0]
        profile = np.vstack([prof_a, prof_mid, prof_b])
        return _ring_mesh(profile, _frame_from_axis(axis), a, n_around)

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "part": self.part,
            "part_id": self.part_id,
            "kind": self.kind,
            "a_world": np.asarray(self.a_world).tolist(),
            "b_world": np.asarray(self.b_world).tolist(),
            "r_a_m": float(self.r_a_m),
            "r_b_m": float(self.r_b_m),
        }


def _ellipsoid_outside_distance(q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Distance from (m, 3) points ``q >= 0`` outside the ellipsoid of semi-axes ``r`` to it.

    The closest point is ``x_i = r_i^2 q_i / (t + r_i^2)`` with ``t`` the root
    of ``F(t) = sum (r_i q_i / (t + r_i^2))^2 - 1``, convex and decreasing for
    ``t >= 0``; Newton from ``t = 0`` (where ``F >= 0``) climbs to it monotonically.
    """
    r2 = r * r
    t = np.zeros(q.shape[0])
    active = np.arange(q.shape[0])
    for _ in range(100):
        w = t[active, None] + r2
        a2 = (r * q[active] / w) ** 2
        F = a2.sum(axis=1) - 1.0
        dF = -2.0 * (a2 / w).sum(axis=1)
        t[active] -= F / dF
        keep = F > 1e-12
        if not keep.any():
            break
        active = active[keep]
    x = r2 * q / (t[:, None] + r2)
    return np.linalg.norm(x - q, axis=1)


@dataclass(frozen=True, eq=False)
class Ellipsoid:
    """An ellipsoid ``|diag(1/radii) axes^T (x - c)| <= 1``.

    Parameters
    ----------
    name, part : str
        Fine part name and its chain (one of ``capture.PARTS``).
    center_world : (3,) float64
        Centre, world metres.
    axes_world : (3, 3) float64
        Rotation whose columns are the ellipsoid's principal axes (world frame).
    radii_m : (3,) float64
        Semi-axes along those columns, metres.
    """

    name: str
    part: str
    center_world: np.ndarray
    axes_world: np.ndarray
    radii_m: np.ndarray

    kind = "ellipsoid"

    @property
    def part_id(self) -> int:
        return PART_IDS[self.part]

    def _local(self, points_world: np.ndarray) -> np.ndarray:
        p = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
        return (p - np.asarray(self.center_world)) @ np.asarray(self.axes_world)

    def sdf(self, points_world: np.ndarray) -> np.ndarray:
        """(n,) float64 signed distance (metres, negative inside).

        Outside, the exact Euclidean distance to the surface (Newton's method
        on the closest-point equation, converging monotonically from ``t = 0``);
        inside, the first-order estimate ``k0 (k0 - 1) / k1`` (exact on the
        axes). The sign is exact everywhere.
        """
        q = self._local(points_world)
        r = np.asarray(self.radii_m, dtype=np.float64)
        k0 = np.linalg.norm(q / r, axis=1)
        k1 = np.linalg.norm(q / (r * r), axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            d = np.where(k1 > 1e-15, k0 * (k0 - 1.0) / k1, -float(r.min()))
        out = np.flatnonzero(k0 > 1.0)
        if out.size:
            d[out] = _ellipsoid_outside_distance(np.abs(q[out]), r)
        return d

    def inside(self, points_world: np.ndarray) -> np.ndarray:
        q = self._local(points_world)
        return np.sum((q / np.asarray(self.radii_m)) ** 2, axis=1) <= 1.0

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        ext = np.sqrt(np.sum((np.asarray(self.axes_world) * np.asarray(self.radii_m)) ** 2, axis=1))
        c = np.asarray(self.center_world)
        return c - ext, c + ext

    def mesh(self, n_around: int = 24, n_cap: int = 12, n_len: int = 1):
        """(vertices (v, 3) float64, faces (f, 3) int64) with vertices on the surface.

        ``n_len`` is accepted for symmetry with :meth:`RoundCone.mesh` (unused).
        """
        del n_len
        phi = np.linspace(0.0, np.pi, n_cap + 1)
        profile = np.stack([-np.cos(phi), np.sin(phi)], axis=1)
        verts, faces = _ring_mesh(profile, np.eye(3), np.zeros(3), n_around)
        verts = (verts * np.asarray(self.radii_m)) @ np.asarray(self.axes_world).T + np.asarray(
            self.center_world
        )
        return verts, faces

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "part": self.part,
            "part_id": self.part_id,
            "kind": self.kind,
            "center_world": np.asarray(self.center_world).tolist(),
            "axes_world": np.asarray(self.axes_world).tolist(),
            "radii_m": np.asarray(self.radii_m).tolist(),
        }


Solid = RoundCone | Ellipsoid


def solid_from_dict(d: Mapping, where: str = "truth") -> Solid:
    """Rebuild a solid from :meth:`RoundCone.to_dict` / :meth:`Ellipsoid.to_dict`."""
    if not isinstance(d, Mapping):
        raise EigenbodyError(f"{where}: each solid must be an object, got {type(d).__name__}")
    kind = d.get("kind")
    try:
        part = str(d["part"])
        if part not in PART_IDS:
            raise EigenbodyError(f"{where}: solid {d.get('name')!r} has unknown part {part!r}")
        if kind == "round_cone":
            return RoundCone(
                str(d["name"]),
                part,
                np.asarray(d["a_world"], dtype=np.float64).reshape(3),
                np.asarray(d["b_world"], dtype=np.float64).reshape(3),
                float(d["r_a_m"]),
                float(d["r_b_m"]),
            )
        if kind == "ellipsoid":
            return Ellipsoid(
                str(d["name"]),
                part,
                np.asarray(d["center_world"], dtype=np.float64).reshape(3),
                np.asarray(d["axes_world"], dtype=np.float64).reshape(3, 3),
                np.asarray(d["radii_m"], dtype=np.float64).reshape(3),
            )
    except (KeyError, TypeError, ValueError) as exc:
        if isinstance(exc, EigenbodyError):
            raise
        raise EigenbodyError(f"{where}: malformed solid {d.get('name')!r}: {exc!r}") from exc
    raise EigenbodyError(
        f"{where}: solid kind must be 'round_cone' or 'ellipsoid', got {kind!r}"
    )
