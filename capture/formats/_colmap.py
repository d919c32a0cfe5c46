"""COLMAP sparse models (text or binary), read and written through pycolmap 4.x.

COLMAP puts the centre of the top-left pixel at (0.5, 0.5); we put it at
(0, 0), so principal points move by half a pixel on the way in and out. COLMAP
has no skew. Every registered image becomes one camera of the rig, named after
its image file (extension dropped, ``/`` replaced by ``_``).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .._camera import Rig
from .._errors import EigenbodyError
from ._common import Calibration, RawCamera, build_calibration

__all__ = ["read_colmap", "write_colmap", "COLMAP_MODELS"]

#: Camera models we convert, with the OpenCV distortion vector each gives.
COLMAP_MODELS = ("SIMPLE_PINHOLE", "PINHOLE", "SIMPLE_RADIAL", "RADIAL", "OPENCV", "FULL_OPENCV")


def _model_folder(path: Path) -> Path:
    if path.is_file():
        path = path.parent
    for cand in (path, path / "sparse" / "0", path / "sparse", path / "0"):
        if any((cand / f"cameras{e}").is_file() for e in (".txt", ".bin")):
            return cand
    raise EigenbodyError(
        f"{path}: no COLMAP model found (expected cameras.txt/.bin and images.txt/.bin here "
        "or in sparse/0)"
    )


def _intrinsics(model: str, params: np.ndarray, where: str) -> tuple[np.ndarray, np.ndarray]:
    p = [float(v) for v in params]
    half = 0.5  # COLMAP pixel centres at +0.5
    if model == "SIMPLE_PINHOLE":
        f, cx, cy = p
        fx = fy = f
        dist: list[float] = []
    elif model == "PINHOLE":
        fx, fy, cx, cy = p
        dist = []
    elif model == "SIMPLE_RADIAL":
        f, cx, cy, k = p
        fx = fy = f
        dist = [k, 0.0, 0.0, 0.0]
    elif model == "RADIAL":
        f, cx, cy, k1, k2 = p
        fx = fy = f
        dist = [k1, k2, 0.0, 0.0]
    elif model == "OPENCV":
        fx, fy, cx, cy, k1, k2, p1, p2 = p
        dist = [k1, k2, p1, p2]
    elif model == "FULL_OPENCV":
        fx, fy, cx, cy, *rest = p
        dist = list(rest)  # k1 k2 p1 p2 k3 k4 k5 k6: OpenCV's own order
    else:
        raise EigenbodyError(
            f"{where}: COLMAP camera model {model} is not supported; supported: "
            f"{', '.join(COLMAP_MODELS)}"
        )
    K = np.array([[fx, 0.0, cx - half], [0.0, fy, cy - half], [0.0, 0.0, 1.0]])
    return K, np.array(dist, dtype=np.float64)


def read_colmap(
    path: str | os.PathLike,
    *,
    units: str | None = None,
    scale_to_m: float | None = None,
    up=None,
    ignore_distortion: bool = False,
) -> Calibration:
    """Read a COLMAP sparse model (``cameras``, ``images``: text or binary).

    Parameters
    ----------
    path : path
        The model folder (or a file in it, or a project folder with ``sparse/0``).
    units, scale_to_m : str or float, optional
        COLMAP's unit is arbitrary; the default takes it as metres.
    up : str or (3,) float
        Up axis of the model's frame (``'+y'``, ``'-y'``, ... or ``'infer'``, the
        default: from the cameras' down axes, see :func:`infer_up_file`).
    ignore_distortion : bool

    Returns
    -------
    Calibration
        One camera per registered image, in image-name order.
    """
    import pycolmap

    folder = _model_folder(Path(path))
    try:
        rec = pycolmap.Reconstruction(str(folder))
    except Exception as exc:  # pycolmap raises RuntimeError/ValueError on bad files
        raise EigenbodyError(f"{folder}: cannot read COLMAP model: {exc}") from exc
    raw = []
    for _, img in sorted(rec.images.items(), key=lambda kv: kv[1].name):
        if not img.has_pose:
            continue
        cam = rec.cameras[img.camera_id]
        where = f"{folder}: image {img.name!r} (camera {img.camera_id})"
        K, dist = _intrinsics(cam.model.name, np.asarray(cam.params), where)
        pose = img.cam_from_world()
        M = np.asarray(pose.matrix())
        name = os.path.splitext(img.name)[0].replace("/", "_").replace("\\", "_")
        raw.append(RawCamera(name, K, dist, M[:, :3], M[:, 3], (int(cam.width), int(cam.height)),
                             img.name))
    if not raw:
        raise EigenbodyError(f"{folder}: COLMAP model has no registered images")
    return build_calibration(
        raw, fmt="colmap", source=folder, units=units, scale_to_m=scale_to_m, up=up,
        default_units="m", default_up="infer", ignore_distortion=ignore_distortion,
    )


def _colmap_camera(cam, where: str):
    K, d = cam.K, np.asarray(cam.dist)
    if abs(K[0, 1]) > 1e-9:
        raise EigenbodyError(f"{where}: COLMAP cameras have no skew, camera has K[0, 1]={K[0, 1]}")
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2] + 0.5, K[1, 2] + 0.5
    d = np.trim_zeros(d, "b")
    if d.size == 0:
        return "PINHOLE", [fx, fy, cx, cy]
    if d.size <= 2 and fx == fy:
        k = np.zeros(2)
        k[: d.size] = d
        return "RADIAL", [fx, cx, cy, k[0], k[1]]
    if d.size <= 4:
        k = np.zeros(4)
        k[: d.size] = d
        return "OPENCV", [fx, fy, cx, cy, *k]
    if d.size <= 8:
        k = np.zeros(8)
        k[: d.size] = d
        return "FULL_OPENCV", [fx, fy, cx, cy, *k]
    raise EigenbodyError(f"{where}: {d.size} distortion coefficients do not fit a COLMAP model")


def write_colmap(path: str | os.PathLike, rig: Rig | Calibration, binary: bool = False) -> Path:
    """Write a rig as a COLMAP sparse model (one camera and one image per rig camera).

    Parameters
    ----------
    path : path
        Folder to create (written atomically).
    rig : Rig or Calibration
        A Rig is written in our frame (metres, +z up); a Calibration in the frame and
        unit of the file it came from.
    binary : bool
        ``.bin`` files instead of ``.txt``.
    """
    import pycolmap

    from .._atomic import atomic_output_dir

    cams = rig.to_file_frame() if isinstance(rig, Calibration) else list(rig)
    names = rig.image_names if isinstance(rig, Calibration) else {}
    rec = pycolmap.Reconstruction()
    for i, cam in enumerate(cams, start=1):
        where = f"{path}: camera {cam.name!r}"
        size = cam.size if isinstance(cam, RawCamera) else (cam.width, cam.height)
        R = cam.R_file if isinstance(cam, RawCamera) else cam.R
        t = cam.t_file if isinstance(cam, RawCamera) else cam.t
        model, params = _colmap_camera(cam, where)
        pc = pycolmap.Camera(model=model, width=size[0], height=size[1], params=params, camera_id=i)
        rec.add_camera_with_trivial_rig(pc)
        im = pycolmap.Image(name=names.get(cam.name, f"{cam.name}.png"), camera_id=i, image_id=i)
        rec.add_image_with_trivial_frame(
            im, pycolmap.Rigid3d(pycolmap.Rotation3d(np.asarray(R)), np.asarray(t, dtype=np.float64))
        )
    with atomic_output_dir(path, overwrite=True) as tmp:
        (rec.write_binary if binary else rec.write_text)(str(tmp))
    return Path(path)
