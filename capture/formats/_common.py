"""Shared pieces of the calibration readers: the Calibration record, units and up axis.

Every reader parses its file into cameras in the *file's* world frame and unit
(:class:`RawCamera`), then :func:`build_calibration` converts them into our
conventions (metres, +z up, OpenCV camera frame; ``docs/conventions.md``)::

    X_world = scale_to_m * A @ X_file        (A a proper rotation, det +1)
    R = R_file @ A.T,   t = scale_to_m * t_file

and records the scale and the rotation it applied in the :class:`Calibration`.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._camera import Camera, Rig
from .._errors import EigenbodyError

__all__ = [
    "UNITS_TO_M",
    "INFER_DISTANCE_RANGE_M",
    "Calibration",
    "RawCamera",
    "build_calibration",
    "infer_up_file",
    "infer_units",
    "rotation_up_to_z",
]

#: Length units a reader may be told (``units=``), and their size in metres.
UNITS_TO_M = {"m": 1.0, "dm": 0.1, "cm": 0.01, "mm": 0.001, "um": 1e-6, "km": 1000.0}

_AXES = {
    "+x": (1.0, 0.0, 0.0), "-x": (-1.0, 0.0, 0.0),
    "+y": (0.0, 1.0, 0.0), "-y": (0.0, -1.0, 0.0),
    "+z": (0.0, 0.0, 1.0), "-z": (0.0, 0.0, -1.0),
}


@dataclass(frozen=True, eq=False)
class RawCamera:
    """A camera as a file gives it: world frame and length unit of the file.

    Parameters
    ----------
    name : str
    K : (3, 3) float
        Intrinsics, pixels, pixel centres at integer coordinates (OpenCV).
    dist : (n,) float
        OpenCV-order distortion.
    R_file : (3, 3) float
        Rotation camera_from_file_world.
    t_file : (3,) float
        Translation camera_from_file_world, in the file's unit.
    size : (width, height) or None
        Image size when the file has it.
    image_name : str or None
        The image file the calibration belongs to, when the file names it.
    """

    name: str
    K: np.ndarray
    dist: np.ndarray
    R_file: np.ndarray
    t_file: np.ndarray
    size: tuple[int, int] | None = None
    image_name: str | None = None


@dataclass(frozen=True, eq=False)
class Calibration:
    """A rig read from a calibration file, and how it was brought into our conventions.

    Attributes
    ----------
    rig : Rig
        Cameras in metres, +z up, OpenCV camera frame.
    format : str
        Format name (a key of :data:`capture.formats.FORMATS`).
    source : str
        The file or folder read.
    scale_to_m : float
        Metres per file unit: ``X_world = scale_to_m * world_from_file @ X_file``.
    world_from_file : (3, 3) float64
        The proper rotation applied to bring the file's up axis to +z.
    up_file : (3,) float64
        The up direction in the file's frame (unit vector).
    up_how : str
        How ``up_file`` was decided (declared, format default, inferred and how).
    units_how : str
        How ``scale_to_m`` was decided.
    image_names : mapping camera name -> str
        Image file names the calibration names (COLMAP, Middlebury), else empty.
    """

    rig: Rig
    format: str
    source: str
    scale_to_m: float
    world_from_file: np.ndarray
    up_file: np.ndarray
    up_how: str
    units_how: str
    image_names: Mapping[str, str] = field(default_factory=dict)

    def metadata(self) -> dict:
        """A JSON-ready summary for ``capture.json`` (key ``calibration``)."""
        return {
            "format": self.format,
            "source": self.source,
            "scale_to_m": self.scale_to_m,
            "units_how": self.units_how,
            "world_from_file": np.asarray(self.world_from_file).tolist(),
            "up_file": np.asarray(self.up_file).tolist(),
            "up_how": self.up_how,
        }

    def to_file_frame(self) -> list[RawCamera]:
        """The cameras back in the file's frame and unit (for writers)."""
        A = np.asarray(self.world_from_file)
        out = []
        for cam in self.rig:
            out.append(
                RawCamera(
                    cam.name, cam.K, cam.dist, cam.R @ A, cam.t / self.scale_to_m,
                    (cam.width, cam.height), self.image_names.get(cam.name),
                )
            )
        return out


# ------------------------------------------------------------------- helpers
def parse_floats(text: str, path: str | os.PathLike, what: str, count: int | None = None) -> np.ndarray:
    """Whitespace-separated numbers to a float64 array, or an error naming the file."""
    parts = text.split()
    try:
        vals = np.array([float(p) for p in parts], dtype=np.float64)
    except ValueError:
        bad = next(p for p in parts if not _is_float(p))
        raise EigenbodyError(f"{path}: {what}: expected numbers, found {bad!r}") from None
    if count is not None and vals.size != count:
        raise EigenbodyError(f"{path}: {what}: expected {count} numbers, found {vals.size}")
    if not np.all(np.isfinite(vals)):
        raise EigenbodyError(f"{path}: {what}: non-finite number (NaN or inf)")
    return vals


def _is_float(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def read_text(path: str | os.PathLike, what: str) -> str:
    path = Path(path)
    if not path.is_file():
        raise EigenbodyError(f"{path}: {what} not found")
    try:
        return path.read_text(encoding="utf-8", errors="strict")
    except (OSError, UnicodeDecodeError) as exc:
        raise EigenbodyError(f"{path}: cannot read {what}: {exc}") from exc


def orthonormalize(R: np.ndarray) -> np.ndarray:
    """Nearest rotation (det +1) to a nearly orthonormal 3x3 matrix (files print 6 digits)."""
    U, _, Vt = np.linalg.svd(np.asarray(R, dtype=np.float64))
    Rn = U @ Vt
    if np.linalg.det(Rn) < 0:
        U[:, -1] *= -1
        Rn = U @ Vt
    return Rn


def check_rotation(R: np.ndarray, path, what: str, tol: float = 1e-3) -> np.ndarray:
    """Check a file's rotation is a rotation to ``tol`` (printed digits), then re-orthonormalise."""
    R = np.asarray(R, dtype=np.float64).reshape(3, 3)
    err = float(np.abs(R @ R.T - np.eye(3)).max())
    if err > tol or np.linalg.det(R) < 0:
        raise EigenbodyError(
            f"{path}: {what} is not a rotation (max |R R^T - I| = {err:.3g}, "
            f"det = {np.linalg.det(R):.4f}); expected orthonormal with det +1"
        )
    return orthonormalize(R)


def rotation_up_to_z(up: np.ndarray) -> np.ndarray:
    """The smallest proper rotation ``A`` with ``A @ up = +z``.

    Parameters
    ----------
    up : (3,) float
        Up direction (any length > 0).

    Returns
    -------
    A : (3, 3) float64, orthonormal, det +1
    """
    u = np.asarray(up, dtype=np.float64).reshape(3)
    u = u / np.linalg.norm(u)
    z = np.array([0.0, 0.0, 1.0])
    c = float(u @ z)
    if c > 1 - 1e-12:
        return np.eye(3)
    if c < -1 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])  # half turn about x
    v = np.cross(u, z)
    s = np.linalg.norm(v)
    k = v / s
    Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    ang = np.arctan2(s, c)
    return np.eye(3) + np.sin(ang) * Kx + (1 - np.cos(ang)) * (Kx @ Kx)


def infer_up_file(cams: Sequence[RawCamera]) -> tuple[np.ndarray, str]:
    """Guess the up direction of a file's world frame from its cameras.

    Rule 1: cameras are usually mounted upright, so their image "down" axes
    (camera +y, i.e. the second row of ``R``) agree; when the mean of those unit
    vectors is long (> 0.5), up is minus its direction.

    Rule 2 (cameras rolled about their axes, e.g. a gantry on a hemisphere):
    the cameras sit above the subject, so up is the direction from the point
    nearest to all optical axes to the mean camera centre.
    """
    downs = np.array([c.R_file[1] for c in cams])
    mean_down = downs.mean(axis=0)
    if np.linalg.norm(mean_down) > 0.5:
        up = -mean_down / np.linalg.norm(mean_down)
        return up, f"inferred: minus the mean camera down axis (agreement {np.linalg.norm(mean_down):.2f})"
    centres = np.array([-c.R_file.T @ c.t_file for c in cams])
    axes = np.array([c.R_file[2] for c in cams])
    # least-squares point nearest to all optical axes
    A = np.zeros((3, 3))
    b = np.zeros(3)
    for ctr, d in zip(centres, axes, strict=True):
        P = np.eye(3) - np.outer(d, d)
        A += P
        b += P @ ctr
    target = np.linalg.lstsq(A, b, rcond=None)[0]
    v = centres.mean(axis=0) - target
    n = np.linalg.norm(v)
    if len(cams) < 2 or n < 1e-9 * max(1.0, float(np.abs(centres).max())):
        raise EigenbodyError(
            "cannot infer the up axis: camera down axes disagree and cameras surround the "
            "subject evenly; declare it (up='+y', '-z', ...)"
        )
    return v / n, (
        f"inferred: from the cameras' common target to their mean centre (down axes disagree, "
        f"agreement {np.linalg.norm(mean_down):.2f})"
    )


def _resolve_up(up, cams, default, path) -> tuple[np.ndarray, str]:
    how = "declared"
    if up is None:
        up, how = default, "format default"
    if isinstance(up, str):
        key = up.strip().lower()
        if key == "infer":
            return infer_up_file(cams)
        if key in ("z", "x", "y"):
            key = "+" + key
        if key not in _AXES:
            raise EigenbodyError(
                f"{path}: up axis must be one of {', '.join(_AXES)} or 'infer', got {up!r}"
            )
        return np.array(_AXES[key]), f"{how}: {key}"
    vec = np.asarray(up, dtype=np.float64).reshape(-1)
    if vec.shape != (3,) or not np.all(np.isfinite(vec)) or np.linalg.norm(vec) == 0:
        raise EigenbodyError(f"{path}: up must be an axis name or a non-zero 3-vector, got {up!r}")
    return vec / np.linalg.norm(vec), f"{how}: vector {vec.tolist()}"


#: ``units='infer'`` picks the unit that puts the median camera-to-subject distance here (m).
INFER_DISTANCE_RANGE_M = (0.3, 10.0)


def infer_units(cams: Sequence[RawCamera]) -> tuple[str, str]:
    """Guess the file's length unit from how far the cameras are from what they look at.

    The median distance from the camera centres to the point nearest all optical
    axes is taken in each of m, dm, cm, mm (in that order) and the first unit that
    puts it within :data:`INFER_DISTANCE_RANGE_M` wins. A heuristic: declare the
    unit when it is known.
    """
    centres = np.array([-c.R_file.T @ c.t_file for c in cams])
    axes = np.array([c.R_file[2] for c in cams])
    A = sum(np.eye(3) - np.outer(d, d) for d in axes)
    b = sum((np.eye(3) - np.outer(d, d)) @ c for c, d in zip(centres, axes, strict=True))
    target = np.linalg.lstsq(A, b, rcond=None)[0]
    dist = float(np.median(np.linalg.norm(centres - target, axis=1)))
    lo, hi = INFER_DISTANCE_RANGE_M
    for unit in ("m", "dm", "cm", "mm"):
        if lo <= dist * UNITS_TO_M[unit] < hi:
            return unit, f"inferred: {unit} (median camera distance {dist:.4g} file units)"
    raise EigenbodyError(
        f"cannot infer the unit: the median camera distance is {dist:.4g} file units, which is "
        f"within {lo}-{hi} m in none of m, dm, cm, mm; declare units or scale_to_m"
    )


def _resolve_scale(units, scale_to_m, default_units, path, cams=()) -> tuple[float, str]:
    if scale_to_m is not None:
        s = float(scale_to_m)
        if not np.isfinite(s) or s <= 0:
            raise EigenbodyError(f"{path}: scale_to_m must be a positive number, got {scale_to_m!r}")
        if units is not None:
            raise EigenbodyError(f"{path}: give either units or scale_to_m, not both")
        return s, f"declared scale_to_m={s:g}"
    how = "declared"
    if units is None:
        units, how = default_units, "format default"
    key = str(units).strip().lower()
    if key == "infer":
        try:
            key, how = infer_units(cams)
        except EigenbodyError as exc:
            raise EigenbodyError(f"{path}: {exc}") from None
        return UNITS_TO_M[key], how
    if key not in UNITS_TO_M:
        raise EigenbodyError(
            f"{path}: units must be one of {', '.join(UNITS_TO_M)} or 'infer', got {units!r}"
        )
    return UNITS_TO_M[key], f"{how}: {key}"


def build_calibration(
    raw: Sequence[RawCamera],
    *,
    fmt: str,
    source: str | os.PathLike,
    units: str | None,
    scale_to_m: float | None,
    up,
    default_units: str,
    default_up,
    image_sizes=None,
    size_from=None,
    ignore_distortion: bool = False,
) -> Calibration:
    """Convert file-frame cameras into a :class:`Calibration` (metres, +z up).

    Parameters
    ----------
    raw : sequence of RawCamera
    units, scale_to_m : declared unit name (or ``'infer'``, :func:`infer_units`) or metres per
        file unit (or None: the format's default)
    up : axis name ('+x' ... '-z'), 'infer', a 3-vector in the file frame, or None (default)
    image_sizes : (width, height), mapping name -> (width, height), or None
        Sizes for formats that do not store them.
    size_from : callable(RawCamera) -> (width, height) or None
        Fallback to find a size (e.g. from the image beside the calibration).
    ignore_distortion : bool
        Drop the distortion coefficients.
    """
    source = str(source)
    if not raw:
        raise EigenbodyError(f"{source}: no cameras found in the calibration")
    names = [c.name for c in raw]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise EigenbodyError(f"{source}: camera names repeated: {', '.join(dup)}")
    s, units_how = _resolve_scale(units, scale_to_m, default_units, source, raw)
    up_file, up_how = _resolve_up(up, raw, default_up, source)
    A = rotation_up_to_z(up_file)
    cams = []
    for rc in raw:
        size = _size_for(rc, image_sizes, size_from, source)
        R = orthonormalize(np.asarray(rc.R_file) @ A.T)
        t = s * np.asarray(rc.t_file, dtype=np.float64)
        dist = np.zeros(0) if ignore_distortion else np.asarray(rc.dist, dtype=np.float64)
        cams.append(Camera(rc.name, rc.K, dist, size[0], size[1], R, t, source))
    imgs = {c.name: c.image_name for c in raw if c.image_name}
    return Calibration(Rig(tuple(cams)), fmt, source, s, A, up_file, up_how, units_how, imgs)


def _size_for(rc: RawCamera, image_sizes, size_from, source) -> tuple[int, int]:
    if image_sizes is not None:
        if isinstance(image_sizes, Mapping):
            if rc.name in image_sizes:
                return tuple(int(v) for v in image_sizes[rc.name])  # type: ignore[return-value]
        else:
            w, h = image_sizes
            return int(w), int(h)
    if rc.size is not None:
        return rc.size
    if size_from is not None:
        found = size_from(rc)
        if found is not None:
            return found
    raise EigenbodyError(
        f"{source}: camera {rc.name!r}: the calibration has no image size and no image was "
        "found beside it; pass image_sizes=(width, height) or point at the image folder"
    )


def image_size_of(path: Path) -> tuple[int, int]:
    """(width, height) of an image or of a video's frames, or an error naming the file."""
    import cv2

    if path.suffix.lower() in VIDEO_EXTS:
        cap = cv2.VideoCapture(str(path))
        try:
            ok, frame = cap.read() if cap.isOpened() else (False, None)
        finally:
            cap.release()
        if not ok or frame is None:
            raise EigenbodyError(f"{path}: cannot read a frame from this video (corrupt or unsupported)")
        return frame.shape[1], frame.shape[0]
    from .._capture import read_image

    img = read_image(path)
    return img.shape[1], img.shape[0]


IMAGE_EXTS = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".ppm", ".pgm")
VIDEO_EXTS = (".avi", ".mp4", ".mov", ".mkv", ".webm", ".m4v", ".mpg", ".mpeg")


def find_beside(folder: Path, stem: str) -> Path | None:
    """An image (or video) named ``stem`` + a known extension in ``folder``."""
    for ext in IMAGE_EXTS + VIDEO_EXTS:
        for e in (ext, ext.upper()):
            p = folder / f"{stem}{e}"
            if p.is_file():
                return p
    return None


def natural_key(s: str):
    """Sort key putting 'cam2' before 'cam10'."""
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", s)]
