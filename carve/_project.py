"""Projection of voxel centres, exact per voxel and conservative per cell.

The per-voxel test (:func:`voxel_votes`) is the definition of carving: both the
dense reference and the finest level of the octree call it, on the same
floating-point expressions, so their occupancies are equal bit for bit. It
computes what :meth:`capture.Camera.project` computes (full calibration,
distortion included), but only with element-wise operations and in a fixed
order, so that a voxel's result does not depend on how many voxels are
projected with it (a BLAS matrix product may round differently for different
batch sizes).

The per-cell test (:func:`cell_status`) bounds the pixels that the voxel
centres of a cubic block can project to, and decides the block for a camera
only when every centre in it certainly gets the same verdict.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from capture import Camera, EigenbodyError, Rig

__all__ = [
    "FG",
    "BG",
    "UNSEEN",
    "UNKNOWN",
    "CameraModel",
    "camera_model",
    "check_silhouettes",
    "axis_coords",
    "voxel_votes",
    "cell_status",
]

# Per (cell, camera) verdicts. Every voxel centre of the cell ...
FG = np.int8(1)  # ... projects into the image, onto the silhouette
BG = np.int8(2)  # ... projects into the image, off the silhouette
UNSEEN = np.int8(3)  # ... is behind the camera or projects outside the image
UNKNOWN = np.int8(0)  # ... not decided at this level

# Pixel slack added to every conservative bound: covers floating-point error
# of the cell bound against the per-voxel computation by many orders of magnitude.
_PIXEL_SLACK = 1e-3
# Safety factor on the sampled Lipschitz bound of a distorting lens.
_LIPSCHITZ_SAFETY = 1.05
_LIPSCHITZ_RADII = 257  # polar samples of the Jacobian: radii ...
_LIPSCHITZ_ANGLES = 96  # ... and angles
_LIPSCHITZ_BINS = 64  # radial table of the bound
_MIN_DEPTH_M = 1e-6


def check_silhouettes(rig: Rig, silhouettes: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Validate one (h, w) mask per camera of ``rig``; return them as bool arrays.

    Raises
    ------
    EigenbodyError
        A camera without a mask, a mask for an unknown camera, a mask that is
        not 2-D or whose size differs from its camera's image size.
    """
    if not isinstance(silhouettes, Mapping):
        raise EigenbodyError(
            f"silhouettes: expected a mapping camera name -> (h, w) bool mask, "
            f"got {type(silhouettes).__name__}"
        )
    missing = [n for n in rig.names if n not in silhouettes]
    if missing:
        raise EigenbodyError(f"silhouettes: no mask for camera(s) {', '.join(missing)}")
    extra = [str(n) for n in silhouettes if n not in rig.names]
    if extra:
        raise EigenbodyError(
            f"silhouettes: mask for unknown camera(s) {', '.join(extra)}; "
            f"the rig has {', '.join(rig.names)}"
        )
    out = {}
    for cam in rig:
        m = np.asarray(silhouettes[cam.name])
        if m.ndim != 2:
            raise EigenbodyError(
                f"silhouettes[{cam.name!r}]: expected a 2-D (h, w) mask, got shape {m.shape}"
            )
        if m.shape != (cam.height, cam.width):
            raise EigenbodyError(
                f"silhouettes[{cam.name!r}]: mask is {m.shape[1]}x{m.shape[0]} (w x h), "
                f"expected the camera's image size {cam.width}x{cam.height}"
            )
        out[cam.name] = np.ascontiguousarray(m if m.dtype == bool else m != 0)
    return out


def axis_coords(origin_m: np.ndarray, voxel_size_m: float, n: int, axis: int) -> np.ndarray:
    """(n,) float64 world coordinates of voxel centres along one axis.

    ``origin_m[axis] + voxel_size_m * i``: the one expression for a voxel
    centre, shared by every carving method.
    """
    return origin_m[axis] + voxel_size_m * np.arange(n, dtype=np.float64)


def _camera_coords(cam: Camera, x: np.ndarray, y: np.ndarray, z: np.ndarray):
    """Camera-frame coordinates of world points, element-wise, fixed order.

    ``x, y, z`` broadcast against each other (e.g. per-axis tables of a grid).
    """
    R, t = cam.R, cam.t
    return tuple(((R[r, 0] * x + R[r, 1] * y) + R[r, 2] * z) + t[r] for r in range(3))


def _pixels(cam: Camera, X: np.ndarray, Y: np.ndarray, Z: np.ndarray, distorted: bool | None = None):
    """Pixel coordinates ``(u, v)`` of camera-frame points, as Camera.project does."""
    if distorted is None:
        distorted = cam.has_distortion
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        safe_z = np.where(np.abs(Z) > 1e-12, Z, 1e-12)
        xn = X / safe_z
        yn = Y / safe_z
        if distorted:
            shape = xn.shape
            xyd = cam.distort_normalized(np.stack([xn.reshape(-1), yn.reshape(-1)], axis=1))
            xn, yn = xyd[:, 0].reshape(shape), xyd[:, 1].reshape(shape)
        K = cam.K
        u = K[0, 0] * xn + K[0, 1] * yn + K[0, 2]
        v = K[1, 1] * yn + K[1, 2]
    return u, v


def voxel_votes(
    cam: Camera,
    mask: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    distorted: bool | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The exact per-voxel test of one camera.

    Parameters
    ----------
    cam : Camera
    mask : (h, w) bool
        The camera's silhouette.
    x, y, z : float64 arrays, broadcastable
        World coordinates (metres) of voxel centres, from :func:`axis_coords`.

    Returns
    -------
    seen : bool array
        The centre is in front of the camera and projects inside the image
        (``-0.5 <= u < w - 0.5`` and likewise for ``v``).
    on_silhouette : bool array
        ``seen`` and the pixel holding the projection, ``(round(u), round(v))``
        with ties rounded up, is on the silhouette.
    """
    X, Y, Z = _camera_coords(cam, x, y, z)
    u, v = _pixels(cam, X, Y, Z, distorted)
    with np.errstate(invalid="ignore"):
        seen = (Z > 0) & (u >= -0.5) & (u < cam.width - 0.5) & (v >= -0.5) & (v < cam.height - 0.5)
    iu = np.floor(np.where(seen, u, 0.0) + 0.5).astype(np.intp)
    iv = np.floor(np.where(seen, v, 0.0) + 0.5).astype(np.intp)
    on = seen & mask[iv, iu]
    return seen, on


# --------------------------------------------------------------------- cells
@dataclass(frozen=True, eq=False)
class CameraModel:
    """What the cell test needs to know of a camera's projection.

    Attributes
    ----------
    lipschitz_px : (n_bins,) float64
        ``lipschitz_px[b]`` bounds the norm of the Jacobian of normalised ->
        pixel coordinates (distortion and ``K``) on the disc
        ``|x| <= rho_max * (b + 1) / n_bins``; one entry, exact, without distortion.
    rho_max : float
        Radius in normalised coordinates covered by the table; ``inf`` for a
        camera without distortion.
    distorted : bool
        The camera has non-zero distortion coefficients.
    """

    lipschitz_px: np.ndarray
    rho_max: float
    distorted: bool

    def bound(self, radius_normalised: np.ndarray) -> np.ndarray:
        """(n,) Jacobian bound on the disc ``|x| <= radius``; ``inf`` beyond ``rho_max``."""
        if not self.distorted:
            return np.full(np.shape(radius_normalised), self.lipschitz_px[0])
        n = self.lipschitz_px.size
        b = np.ceil(np.asarray(radius_normalised) / self.rho_max * n) - 1
        ok = np.isfinite(b) & (b < n)
        table = np.append(self.lipschitz_px, np.inf)
        return table[np.where(ok, np.maximum(b, 0), n).astype(np.intp)]


_MODEL_CACHE: dict[tuple, CameraModel] = {}


def camera_model(cam: Camera) -> CameraModel:
    """Bound how far distortion and ``K`` can stretch a disc of normalised coordinates.

    Without distortion the map is ``K``'s linear part and its spectral norm is
    exact. With distortion the Jacobian's norm is sampled on a polar grid
    (257 radii x 96 angles) out to 1.5 times the normalised radius of the image
    border; the bound on the disc of radius ``r`` is 1.05 times the largest
    sample within ``r`` plus one radial step (a smooth lens varies far less
    than that between samples), tabulated in 64 radial bins so that cells near
    the image centre get the small bound of the centre, not the large one a
    strong lens has far out. Cells reaching beyond the table are never decided
    coarsely, only voxel by voxel. Cached per calibration.
    """
    key = (cam.K.tobytes(), cam.dist.tobytes(), cam.width, cam.height)
    hit = _MODEL_CACHE.get(key)
    if hit is not None:
        return hit
    K2 = cam.K[:2, :2]
    if not cam.has_distortion:
        model = CameraModel(np.array([np.linalg.norm(K2, 2)]), float("inf"), False)
    else:
        w, h = cam.width, cam.height
        s = np.linspace(0.0, 1.0, 33)
        border = np.concatenate(
            [
                np.stack([s * w - 0.5, np.full_like(s, -0.5)], 1),
                np.stack([s * w - 0.5, np.full_like(s, h - 0.5)], 1),
                np.stack([np.full_like(s, -0.5), s * h - 0.5], 1),
                np.stack([np.full_like(s, w - 0.5), s * h - 0.5], 1),
            ]
        )
        r_img = float(np.linalg.norm(cam.undistort_pixels(border), axis=1).max())
        rho = 1.5 * r_img
        radii = np.linspace(0.0, rho, _LIPSCHITZ_RADII)
        angles = np.linspace(0.0, 2 * np.pi, _LIPSCHITZ_ANGLES, endpoint=False)
        rr, aa = np.meshgrid(radii, angles, indexing="ij")
        pts = np.stack([(rr * np.cos(aa)).ravel(), (rr * np.sin(aa)).ravel()], 1)
        eps = 1e-6 * max(rho, 1e-3)
        with np.errstate(over="ignore", invalid="ignore"):
            jx = (cam.distort_normalized(pts + [eps, 0]) - cam.distort_normalized(pts - [eps, 0])) / (2 * eps)
            jy = (cam.distort_normalized(pts + [0, eps]) - cam.distort_normalized(pts - [0, eps])) / (2 * eps)
        J = np.stack([jx, jy], axis=2)  # (n, 2 out, 2 in)
        J = np.where(np.isfinite(J), J, np.inf)
        norms = np.linalg.norm(np.nan_to_num(K2[None] @ J, nan=np.inf), ord=2, axis=(1, 2))
        per_radius = norms.reshape(_LIPSCHITZ_RADII, _LIPSCHITZ_ANGLES).max(axis=1)
        step = rho / (_LIPSCHITZ_RADII - 1)
        edges = rho * np.arange(1, _LIPSCHITZ_BINS + 1) / _LIPSCHITZ_BINS
        table = np.array([per_radius[radii <= e + step].max() for e in edges])
        table = np.maximum.accumulate(_LIPSCHITZ_SAFETY * table)
        model = CameraModel(table, rho, True)
    if len(_MODEL_CACHE) > 1024:  # many calibrations (e.g. a perturbation study): start over
        _MODEL_CACHE.clear()
    _MODEL_CACHE[key] = model
    return model


def cell_status(
    cam: Camera,
    model: CameraModel,
    integral: np.ndarray,
    X: np.ndarray,
    Y: np.ndarray,
    Z: np.ndarray,
    radius_m: float,
) -> np.ndarray:
    """Conservative verdict of one camera on cubic blocks of voxel centres.

    Parameters
    ----------
    cam : Camera
    model : CameraModel
    integral : (h + 1, w + 1) int32
        Summed-area table of the camera's silhouette (``cv2.integral``).
    X, Y, Z : (n,) float64
        Camera-frame centre of each block (metres).
    radius_m : float
        Radius of a ball holding every voxel centre of a block (metres).

    Returns
    -------
    (n,) int8
        ``FG``, ``BG`` or ``UNSEEN`` where every voxel centre of the block
        certainly gets that verdict from :func:`voxel_votes`, else ``UNKNOWN``.

    Notes
    -----
    A ball of radius ``rho`` at camera-frame ``C`` with ``Z > rho`` projects
    into the disc of normalised radius ``rho |C| / (Z (Z - rho))`` around
    ``(X/Z, Y/Z)``; the lens maps it into the pixel disc of radius
    the Jacobian bound (:meth:`CameraModel.bound`) times that. Every pixel holding a point of the disc lies in
    the pixel square ``[floor(c - r + 0.5), floor(c + r + 0.5)]``, whose
    silhouette pixels are counted with the summed-area table.
    """
    w, h = cam.width, cam.height
    front = Z - radius_m > _MIN_DEPTH_M
    idx = None
    if not front.all():
        status = np.zeros(X.shape, dtype=np.int8)
        status[Z + radius_m < -1e-9] = UNSEEN
        if not front.any():
            return status
        idx = np.flatnonzero(front)
        X, Y, Z = X[idx], Y[idx], Z[idx]
    inv_z = 1.0 / Z
    xn, yn = X * inv_z, Y * inv_z
    rn = radius_m * np.sqrt(X * X + Y * Y + Z * Z) * inv_z / (Z - radius_m)
    if model.distorted:
        with np.errstate(over="ignore", invalid="ignore"):
            xyd = cam.distort_normalized(np.stack([xn, yn], axis=1))
        xd, yd = xyd[:, 0], xyd[:, 1]
    else:
        xd, yd = xn, yn
    K = cam.K
    u = K[0, 0] * xd + K[0, 1] * yd + K[0, 2]
    v = K[1, 1] * yd + K[1, 2]
    ok = None
    if model.distorted:
        lip = model.bound(np.sqrt(xn * xn + yn * yn) + rn)
        ok = np.isfinite(u) & np.isfinite(v) & np.isfinite(lip)
        u, v = np.where(ok, u, 0.0), np.where(ok, v, 0.0)
        r_px = np.where(ok, lip * rn, 0.0) + _PIXEL_SLACK
    else:
        r_px = model.lipschitz_px[0] * rn + _PIXEL_SLACK
    # Pixel squares, as floats (only those inside the image become indices).
    lo_u, hi_u = np.floor(u - r_px + 0.5), np.floor(u + r_px + 0.5)
    lo_v, hi_v = np.floor(v - r_px + 0.5), np.floor(v + r_px + 0.5)
    outside = (hi_u < 0) | (lo_u > w - 1) | (hi_v < 0) | (lo_v > h - 1)
    inside = (lo_u >= 0) & (hi_u <= w - 1) & (lo_v >= 0) & (hi_v <= h - 1)
    if ok is not None:
        outside &= ok
        inside &= ok
    res = np.zeros(u.shape, dtype=np.int8)
    res[outside] = UNSEEN
    ii = np.flatnonzero(inside)
    if ii.size:
        a_u, b_u = lo_u[ii].astype(np.intp), hi_u[ii].astype(np.intp) + 1
        a_v, b_v = lo_v[ii].astype(np.intp), hi_v[ii].astype(np.intp) + 1
        count = (
            integral[b_v, b_u].astype(np.int64)
            - integral[a_v, b_u]
            - integral[b_v, a_u]
            + integral[a_v, a_u]
        )
        area = (b_u - a_u) * (b_v - a_v)
        sub = np.zeros(ii.shape, dtype=np.int8)
        sub[count == area] = FG
        sub[count == 0] = BG
        res[ii] = sub
    if idx is None:
        return res
    status[idx] = res
    return status
