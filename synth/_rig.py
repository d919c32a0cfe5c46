"""Camera rigs looking at the subject: rings, domes, given positions.

Cameras are OpenCV pinholes (``capture.Camera``), named ``cam00``, ``cam01``, ...
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from capture import Camera, EigenbodyError, Rig

from ._params import DEFAULTS

__all__ = [
    "intrinsics_from_fov",
    "look_at_camera",
    "rig_from_positions",
    "ring_rig",
    "dome_rig",
    "perturb_rig",
]


def intrinsics_from_fov(width: int, height: int, fov_deg: float) -> np.ndarray:
    """(3, 3) float64 K with square pixels, the principal point at the image centre.

    ``fov_deg`` is the horizontal field of view; with OpenCV pixel centres the
    image spans ``[-0.5, width - 0.5]``, so the centre is ``((w - 1) / 2, (h - 1) / 2)``.
    """
    if not (isinstance(width, int | np.integer) and isinstance(height, int | np.integer)) or width <= 0 or height <= 0:
        raise EigenbodyError(f"image size must be positive integers, got {width}x{height}")
    if not 1.0 <= float(fov_deg) <= 170.0:
        raise EigenbodyError(f"fov_deg must be within [1, 170] degrees, got {fov_deg}")
    f = 0.5 * width / np.tan(0.5 * np.radians(float(fov_deg)))
    return np.array([[f, 0.0, 0.5 * (width - 1)], [0.0, f, 0.5 * (height - 1)], [0.0, 0.0, 1.0]])


def look_at_camera(name: str, center_world, look_at_world, K: np.ndarray, width: int, height: int,
                   dist=(), up=(0.0, 0.0, 1.0)) -> Camera:
    """A camera at ``center_world`` looking at ``look_at_world`` with world ``up`` up in the image."""
    c = np.asarray(center_world, dtype=np.float64).reshape(3)
    z = np.asarray(look_at_world, dtype=np.float64).reshape(3) - c
    n = np.linalg.norm(z)
    if n < 1e-9:
        raise EigenbodyError(f"camera {name!r}: position and look-at point coincide at {c.tolist()}")
    z /= n
    up = np.asarray(up, dtype=np.float64)
    x = np.cross(z, up)  # image right = forward x up (OpenCV: y down)
    if np.linalg.norm(x) < 1e-6:  # looking straight up or down
        x = np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z])
    return Camera(name, K, np.asarray(dist, dtype=np.float64), int(width), int(height), R, -R @ c,
                  source="synth")


def rig_from_positions(positions_world, width: int = DEFAULTS.width, height: int = DEFAULTS.height,
                       fov_deg: float = DEFAULTS.fov_deg, look_at_m=DEFAULTS.look_at_m,
                       dist: Sequence[float] = ()) -> Rig:
    """Cameras at the given (n, 3) world positions (metres), all looking at ``look_at_m``."""
    pos = np.asarray(positions_world, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 3 or pos.shape[0] < 1:
        raise EigenbodyError(f"positions_world must be (n, 3) with n >= 1, got shape {pos.shape}")
    K = intrinsics_from_fov(width, height, fov_deg)
    return Rig(tuple(look_at_camera(f"cam{i:02d}", p, look_at_m, K, width, height, dist)
                     for i, p in enumerate(pos)))


def _check_count(n_cameras) -> int:
    if not isinstance(n_cameras, int | np.integer) or n_cameras < 1:
        raise EigenbodyError(f"n_cameras must be a positive integer, got {n_cameras!r}")
    return int(n_cameras)


def ring_rig(n_cameras: int = DEFAULTS.n_cameras, width: int = DEFAULTS.width,
             height: int = DEFAULTS.height, fov_deg: float = DEFAULTS.fov_deg,
             radius_m: float = DEFAULTS.radius_m, height_m: float = DEFAULTS.camera_height_m,
             look_at_m=DEFAULTS.look_at_m, rings: int = 1,
             ring_spacing_m: float = DEFAULTS.ring_spacing_m, dist: Sequence[float] = (),
             perturb: float = 0.0, seed: int = DEFAULTS.seed, start_deg: float = 0.0) -> Rig:
    """Cameras evenly spaced on one or more horizontal rings around the look-at point.

    Parameters
    ----------
    n_cameras : int
        Total cameras (split as evenly as possible between the rings).
    width, height : int
        Image size, pixels.
    fov_deg : float
        Horizontal field of view, degrees.
    radius_m : float
        Ring radius about the vertical through ``look_at_m``, metres.
    height_m : float
        Height of the middle ring above the floor, metres.
    look_at_m : (3,) float
        The point all cameras aim at, metres.
    rings : int
        Number of rings, ``ring_spacing_m`` apart, centred on ``height_m``;
        successive rings are staggered by half a step in azimuth.
    dist : sequence of float
        OpenCV distortion coefficients given to every camera.
    perturb : float
        If > 0, the calibration is perturbed (see :func:`perturb_rig`) with this scale.
    seed : int
        Seed of the perturbation.
    start_deg : float
        Azimuth of ``cam00`` about the look-at point, degrees from +y
        (counter-clockwise seen from above); 0 puts it in front of a subject at heading 0.

    Returns
    -------
    capture.Rig
    """
    n = _check_count(n_cameras)
    if not isinstance(rings, int | np.integer) or not 1 <= rings <= n:
        raise EigenbodyError(f"rings must be an integer in [1, n_cameras], got {rings!r}")
    if not float(radius_m) > 0:
        raise EigenbodyError(f"radius_m must be positive, got {radius_m}")
    look = np.asarray(look_at_m, dtype=np.float64).reshape(3)
    per = [n // rings + (1 if i < n % rings else 0) for i in range(rings)]
    positions = []
    for ri, m in enumerate(per):
        z = float(height_m) + (ri - (rings - 1) / 2) * float(ring_spacing_m)
        offset = 0.5 * ri / max(m, 1)
        for k in range(m):
            az = np.radians(start_deg) + 2 * np.pi * (k + offset) / m
            positions.append([look[0] - radius_m * np.sin(az), look[1] + radius_m * np.cos(az), z])
    rig = rig_from_positions(np.array(positions), width, height, fov_deg, look, dist)
    return perturb_rig(rig, perturb, seed) if perturb > 0 else rig


def dome_rig(n_cameras: int = DEFAULTS.n_cameras, width: int = DEFAULTS.width,
             height: int = DEFAULTS.height, fov_deg: float = DEFAULTS.fov_deg,
             radius_m: float = DEFAULTS.radius_m, look_at_m=DEFAULTS.look_at_m,
             elevation_deg: tuple[float, float] = DEFAULTS.dome_elevation_deg,
             dist: Sequence[float] = (), perturb: float = 0.0, seed: int = DEFAULTS.seed) -> Rig:
    """Cameras spread over a spherical cap (Fibonacci spiral) around the look-at point.

    ``elevation_deg`` is the lowest and highest elevation above the horizontal
    through ``look_at_m``; ``radius_m`` the distance to it. Other parameters
    as :func:`ring_rig`.
    """
    n = _check_count(n_cameras)
    lo, hi = (np.radians(float(e)) for e in elevation_deg)
    if not -np.pi / 2 < lo <= hi < np.pi / 2:
        raise EigenbodyError(f"elevation_deg must be increasing within (-90, 90), got {elevation_deg}")
    look = np.asarray(look_at_m, dtype=np.float64).reshape(3)
    golden = np.pi * (3.0 - np.sqrt(5.0))
    s = (np.arange(n) + 0.5) / n
    el = np.arcsin(np.sin(lo) + s * (np.sin(hi) - np.sin(lo)))  # equal area in elevation
    az = golden * np.arange(n)
    pos = look + radius_m * np.stack([-np.cos(el) * np.sin(az), np.cos(el) * np.cos(az), np.sin(el)], axis=1)
    rig = rig_from_positions(pos, width, height, fov_deg, look, dist)
    return perturb_rig(rig, perturb, seed) if perturb > 0 else rig


def perturb_rig(rig: Rig, scale: float = 1.0, seed: int = DEFAULTS.seed) -> Rig:
    """A copy of the rig with its calibration perturbed, seeded.

    At ``scale = 1`` each camera gets about 0.5 degrees of rotation error,
    1 cm of position error and 1 % of focal length error (normal, standard
    deviations); the principal point moves by about 2 pixels. The silhouettes
    should be rendered with the true rig and the perturbed one given to the
    pipeline, to test its robustness to calibration error.
    """
    rng = np.random.default_rng(seed)
    cams = []
    for cam in rig:
        w = rng.normal(0.0, np.radians(0.5) * scale, 3)
        th = np.linalg.norm(w)
        if th > 0:
            k = w / th
            Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
            dR = np.eye(3) + np.sin(th) * Kx + (1 - np.cos(th)) * Kx @ Kx
        else:
            dR = np.eye(3)
        R = dR @ cam.R
        c = cam.center_world + rng.normal(0.0, 0.01 * scale, 3)
        K = cam.K.copy()
        K[0, 0] *= 1 + rng.normal(0.0, 0.01 * scale)
        K[1, 1] = K[0, 0] * cam.K[1, 1] / cam.K[0, 0]
        K[:2, 2] += rng.normal(0.0, 2.0 * scale, 2)
        cams.append(Camera(cam.name, K, cam.dist, cam.width, cam.height, R, -R @ c, source="synth (perturbed)"))
    return Rig(tuple(cams))
