"""Pinhole cameras with OpenCV distortion, and named rigs of them.

Conventions (see ``docs/conventions.md``): the camera frame is OpenCV's
(x right, y down, z forward); ``R`` and ``t`` map world points into it,
``X_camera = R @ X_world + t``; pixel centres lie at integer coordinates, so
the top-left pixel covers ``[-0.5, 0.5]^2``; units are metres.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field

import numpy as np

from ._errors import EigenbodyError

__all__ = ["Camera", "Rig"]

_ROT_TOL = 1e-6


def _as_float_array(value, shape: tuple[int, ...] | None, what: str, where: str) -> np.ndarray:
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise EigenbodyError(f"{where}: {what} must be numeric, got {value!r}") from exc
    if shape is not None and arr.shape != shape:
        raise EigenbodyError(f"{where}: {what} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise EigenbodyError(f"{where}: {what} has a non-finite entry (NaN or inf): {arr.tolist()}")
    return arr


@dataclass(frozen=True, eq=False)
class Camera:
    """A calibrated camera: OpenCV pinhole model with distortion.

    Parameters
    ----------
    name : str
        Unique name within its rig (used for folder names).
    K : (3, 3) float64
        Intrinsics, upper triangular, positive focal lengths, ``K[2, 2] == 1``.
        Pixel units; pixel centres at integer coordinates.
    dist : (n,) float64, n in {0, 4, 5, 8, 12, 14}
        Distortion in OpenCV order ``k1 k2 p1 p2 [k3 [k4 k5 k6 [s1 s2 s3 s4 [tx ty]]]]``.
    width, height : int
        Image size in pixels.
    R : (3, 3) float64
        Rotation ``camera_from_world`` (orthonormal, det +1).
    t : (3,) float64
        Translation ``camera_from_world`` in metres: ``X_cam = R X_world + t``.
    source : str
        Where the calibration came from (file name), used in error messages.
    """

    name: str
    K: np.ndarray
    dist: np.ndarray
    width: int
    height: int
    R: np.ndarray
    t: np.ndarray
    source: str = ""

    def __post_init__(self) -> None:
        where = f"camera {self.name!r}" + (f" ({self.source})" if self.source else "")
        if not isinstance(self.name, str) or not self.name:
            raise EigenbodyError(f"{where}: camera name must be a non-empty string")
        K = _as_float_array(self.K, (3, 3), "K", where)
        if abs(K[1, 0]) > 1e-12 or abs(K[2, 0]) > 1e-12 or abs(K[2, 1]) > 1e-12:
            raise EigenbodyError(f"{where}: K must be upper triangular, got {K.tolist()}")
        if K[0, 0] <= 0 or K[1, 1] <= 0:
            raise EigenbodyError(
                f"{where}: K must have positive focal lengths, got fx={K[0, 0]}, fy={K[1, 1]}"
            )
        if abs(K[2, 2] - 1.0) > 1e-9:
            raise EigenbodyError(f"{where}: K[2, 2] must be 1, got {K[2, 2]}")
        dist = _as_float_array(self.dist, None, "dist", where).reshape(-1)
        if dist.size not in (0, 4, 5, 8, 12, 14):
            raise EigenbodyError(
                f"{where}: dist must have 0, 4, 5, 8, 12 or 14 coefficients, got {dist.size}"
            )
        R = _as_float_array(self.R, (3, 3), "R", where)
        err = float(np.abs(R @ R.T - np.eye(3)).max())
        if err > _ROT_TOL:
            raise EigenbodyError(
                f"{where}: R must be orthonormal (max |R R^T - I| <= {_ROT_TOL}), got {err:.3g}"
            )
        if np.linalg.det(R) < 0:
            raise EigenbodyError(f"{where}: R must have determinant +1, got {np.linalg.det(R):.6f}")
        t = _as_float_array(self.t, None, "t", where).reshape(-1)
        if t.shape != (3,):
            raise EigenbodyError(f"{where}: t must have 3 entries, got {t.shape}")
        try:
            width, height = int(self.width), int(self.height)
        except (TypeError, ValueError) as exc:
            raise EigenbodyError(f"{where}: width/height must be integers") from exc
        if width <= 0 or height <= 0 or width != self.width or height != self.height:
            raise EigenbodyError(
                f"{where}: width and height must be positive integers, got {self.width}x{self.height}"
            )
        for arr in (K, dist, R, t):
            arr.setflags(write=False)
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "dist", dist)
        object.__setattr__(self, "R", R)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "width", width)
        object.__setattr__(self, "height", height)

    # ------------------------------------------------------------------ frames
    @property
    def camera_from_world(self) -> np.ndarray:
        """(4, 4) float64 rigid transform taking world points to the camera frame."""
        T = np.eye(4)
        T[:3, :3] = self.R
        T[:3, 3] = self.t
        return T

    @property
    def world_from_camera(self) -> np.ndarray:
        """(4, 4) float64 rigid transform taking camera-frame points to the world."""
        T = np.eye(4)
        T[:3, :3] = self.R.T
        T[:3, 3] = -self.R.T @ self.t
        return T

    @property
    def center_world(self) -> np.ndarray:
        """(3,) float64 optical centre in world coordinates (metres)."""
        return -self.R.T @ self.t

    @property
    def P(self) -> np.ndarray:
        """(3, 4) float64 projection matrix ``K [R | t]`` (ignores distortion)."""
        return self.K @ np.hstack([self.R, self.t[:, None]])

    @property
    def has_distortion(self) -> bool:
        return bool(self.dist.size and np.any(self.dist != 0))

    @property
    def image_size(self) -> tuple[int, int]:
        """``(width, height)`` in pixels."""
        return self.width, self.height

    # -------------------------------------------------------------- projection
    def to_camera(self, points_world: np.ndarray) -> np.ndarray:
        """(n, 3) world points to (n, 3) camera-frame points (metres)."""
        pts = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
        return pts @ self.R.T + self.t

    def distort_normalized(self, xy: np.ndarray) -> np.ndarray:
        """Apply the distortion model to (n, 2) normalised coordinates ``(X/Z, Y/Z)``.

        Implements OpenCV's rational + thin-prism model (tilt ``tx ty`` is not
        supported and must be zero).
        """
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        if not self.has_distortion:
            return xy.copy()
        d = np.zeros(14)
        d[: self.dist.size] = self.dist
        if d[12] != 0 or d[13] != 0:
            raise EigenbodyError(f"camera {self.name!r}: tilted-sensor distortion is not supported")
        k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3, s4 = d[:12]
        x, y = xy[:, 0], xy[:, 1]
        r2 = x * x + y * y
        r4 = r2 * r2
        r6 = r4 * r2
        radial = (1 + k1 * r2 + k2 * r4 + k3 * r6) / (1 + k4 * r2 + k5 * r4 + k6 * r6)
        xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x) + s1 * r2 + s2 * r4
        yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y + s3 * r2 + s4 * r4
        return np.stack([xd, yd], axis=1)

    def project(self, points_world: np.ndarray, return_depth: bool = False):
        """Project world points to pixels, with distortion.

        Parameters
        ----------
        points_world : (n, 3) float
            Points in the world frame, metres.
        return_depth : bool
            Also return the camera-frame depth ``Z`` (metres); points with
            ``Z <= 0`` are behind the camera and their pixels are meaningless.

        Returns
        -------
        pixels : (n, 2) float64
            ``(u, v)`` with pixel centres at integer coordinates.
        depth : (n,) float64, only if ``return_depth``
        """
        pc = self.to_camera(points_world)
        z = pc[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            safe_z = np.where(np.abs(z) > 1e-12, z, 1e-12)
            xy = pc[:, :2] / safe_z[:, None]
        xyd = self.distort_normalized(xy)
        K = self.K
        u = K[0, 0] * xyd[:, 0] + K[0, 1] * xyd[:, 1] + K[0, 2]
        v = K[1, 1] * xyd[:, 1] + K[1, 2]
        pix = np.stack([u, v], axis=1)
        return (pix, z) if return_depth else pix

    def undistort_pixels(self, pixels: np.ndarray) -> np.ndarray:
        """(n, 2) distorted pixels to (n, 2) normalised undistorted coordinates ``(X/Z, Y/Z)``."""
        pix = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
        K = self.K
        yd = (pix[:, 1] - K[1, 2]) / K[1, 1]
        xd = (pix[:, 0] - K[0, 2] - K[0, 1] * yd) / K[0, 0]
        xyd = np.stack([xd, yd], axis=1)
        if not self.has_distortion:
            return xyd
        # Gauss-Newton on distort(x) = x_d with a numerical 2x2 Jacobian per
        # point; converges in a few steps for any physically sensible lens.
        x = xyd.copy()
        eps = 1e-7
        for _ in range(30):
            f = self.distort_normalized(x) - xyd
            if np.abs(f).max() < 1e-13:
                break
            jx = (self.distort_normalized(x + [eps, 0.0]) - xyd - f) / eps
            jy = (self.distort_normalized(x + [0.0, eps]) - xyd - f) / eps
            a, c = jx[:, 0], jx[:, 1]
            b, d = jy[:, 0], jy[:, 1]
            det = a * d - b * c
            det = np.where(np.abs(det) > 1e-12, det, 1e-12)
            dx = (d * f[:, 0] - b * f[:, 1]) / det
            dy = (-c * f[:, 0] + a * f[:, 1]) / det
            x -= np.stack([dx, dy], axis=1)
        return x

    def backproject(self, pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rays through pixels.

        Parameters
        ----------
        pixels : (n, 2) float
            Distorted pixel coordinates (as observed in the image).

        Returns
        -------
        origins_world : (n, 3) float64
            The camera centre, repeated.
        directions_world : (n, 3) float64
            Unit ray directions in the world frame.
        """
        xy = self.undistort_pixels(pixels)
        d_cam = np.hstack([xy, np.ones((xy.shape[0], 1))])
        d_world = d_cam @ self.R  # R^T d for each row
        d_world /= np.linalg.norm(d_world, axis=1, keepdims=True)
        origins = np.broadcast_to(self.center_world, d_world.shape).copy()
        return origins, d_world

    def in_image(self, pixels: np.ndarray) -> np.ndarray:
        """(n,) bool: pixel coordinates fall inside the image (pixel area, not centres)."""
        pix = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
        return (
            (pix[:, 0] >= -0.5)
            & (pix[:, 0] < self.width - 0.5)
            & (pix[:, 1] >= -0.5)
            & (pix[:, 1] < self.height - 0.5)
        )

    # -------------------------------------------------------------- utilities
    def with_name(self, name: str) -> Camera:
        return Camera(name, self.K, self.dist, self.width, self.height, self.R, self.t, self.source)

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "width": self.width,
            "height": self.height,
            "K": self.K.tolist(),
            "dist": self.dist.tolist(),
            "R": self.R.tolist(),
            "t": self.t.tolist(),
        }

    @classmethod
    def from_dict(cls, d: Mapping, source: str = "") -> Camera:
        where = f"{source}: camera {d.get('name', '?')!r}" if isinstance(d, Mapping) else source
        if not isinstance(d, Mapping):
            raise EigenbodyError(f"{source}: each camera must be a JSON object, got {type(d).__name__}")
        missing = [k for k in ("name", "width", "height", "K", "R", "t") if k not in d]
        if missing:
            raise EigenbodyError(f"{where}: missing field(s) {', '.join(missing)}")
        return cls(
            name=str(d["name"]),
            K=d["K"],
            dist=d.get("dist", []),
            width=d["width"],
            height=d["height"],
            R=d["R"],
            t=d["t"],
            source=source,
        )


@dataclass(frozen=True)
class Rig:
    """Named cameras, in a fixed order.

    Parameters
    ----------
    cameras : tuple of Camera
        Names must be unique.
    """

    cameras: tuple[Camera, ...]
    _by_name: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        cams = tuple(self.cameras)
        if not cams:
            raise EigenbodyError("rig: at least one camera is required")
        names = [c.name for c in cams]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise EigenbodyError(f"rig: camera names must be unique, repeated: {', '.join(dup)}")
        object.__setattr__(self, "cameras", cams)
        object.__setattr__(self, "_by_name", {c.name: c for c in cams})

    @property
    def names(self) -> list[str]:
        return [c.name for c in self.cameras]

    def __len__(self) -> int:
        return len(self.cameras)

    def __iter__(self) -> Iterator[Camera]:
        return iter(self.cameras)

    def __getitem__(self, key: str | int) -> Camera:
        if isinstance(key, int):
            return self.cameras[key]
        try:
            return self._by_name[key]
        except KeyError:
            raise EigenbodyError(
                f"rig: no camera named {key!r}; cameras are {', '.join(self.names)}"
            ) from None

    def subset(self, names: Iterable[str]) -> Rig:
        return Rig(tuple(self[n] for n in names))

    def to_dict(self) -> dict:
        return {"cameras": [c.to_dict() for c in self.cameras]}

    @classmethod
    def from_dict(cls, d: Mapping, source: str = "") -> Rig:
        if not isinstance(d, Mapping) or not isinstance(d.get("cameras"), list):
            raise EigenbodyError(f"{source}: expected an object with a 'cameras' list")
        return cls(tuple(Camera.from_dict(c, source) for c in d["cameras"]))
