"""OpenCV FileStorage calibrations (YAML or XML, read with ``cv2.FileStorage``).

Two conventions:

* EasyMocap / ZJU-MoCap: ``intri.yml`` (``names``, ``K_<name>``, ``dist_<name>``,
  optional ``H_<name>``/``W_<name>``) and ``extri.yml`` (``R_<name>`` Rodrigues or
  ``Rot_<name>`` 3x3, ``T_<name>``), world to camera, metres, world +z up.
* One ``config.xml`` a camera folder (``uu-4cam-seated``): ``CameraMatrix``,
  ``DistortionCoeffs``, ``Rotation``/``RotationValues`` (Rodrigues) and
  ``Translation``/``TranslationValues``, world to camera, millimetres, world -z up.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .._camera import Rig
from .._errors import EigenbodyError
from ._common import (
    VIDEO_EXTS,
    Calibration,
    RawCamera,
    build_calibration,
    check_rotation,
    find_beside,
    image_size_of,
    natural_key,
)

__all__ = ["read_easymocap", "write_easymocap", "read_camera_xml", "write_camera_xml"]


def _open(path: Path, what: str):
    import cv2

    if not path.is_file():
        raise EigenbodyError(f"{path}: {what} not found")
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except Exception as exc:  # cv2.error, or SystemError wrapping it
        msg = str(exc.__cause__ or exc).strip().splitlines()[-1]
        raise EigenbodyError(f"{path}: cannot parse {what} as OpenCV FileStorage: {msg}") from exc
    if not fs.isOpened():
        raise EigenbodyError(f"{path}: cannot open {what} as OpenCV FileStorage")
    return fs


def _mat(fs, key: str, path: Path, shape_ok: Sequence[int], required: bool = True):
    node = fs.getNode(key)
    if node.empty() or node.isNone():
        if required:
            raise EigenbodyError(f"{path}: missing entry {key!r}")
        return None
    m = node.mat()
    if m is None:
        if node.isSeq():
            m = np.array([node.at(i).real() for i in range(node.size())])
        else:
            raise EigenbodyError(f"{path}: entry {key!r} is not a matrix")
    m = np.asarray(m, dtype=np.float64).reshape(-1)
    if m.size not in shape_ok:
        raise EigenbodyError(
            f"{path}: entry {key!r} has {m.size} numbers, expected {' or '.join(map(str, shape_ok))}"
        )
    if not np.all(np.isfinite(m)):
        raise EigenbodyError(f"{path}: entry {key!r} has a non-finite number")
    return m


def _rotation(vec: np.ndarray, path: Path, key: str) -> np.ndarray:
    import cv2

    if vec.size == 3:
        return cv2.Rodrigues(vec.reshape(3, 1))[0]
    return check_rotation(vec.reshape(3, 3), path, key)


# ------------------------------------------------------------------ EasyMocap
EASYMOCAP_EXTS = (".yml", ".yaml", ".xml")


def _intri_extri(path: Path) -> tuple[Path, Path]:
    if path.is_dir():
        for ext in EASYMOCAP_EXTS:
            if (path / f"intri{ext}").is_file():
                return path / f"intri{ext}", path / f"extri{ext}"
        return path / "intri.yml", path / "extri.yml"
    if path.name.startswith("intri"):
        return path, path.with_name(path.name.replace("intri", "extri", 1))
    if path.name.startswith("extri"):
        return path.with_name(path.name.replace("extri", "intri", 1)), path
    raise EigenbodyError(f"{path}: expected a folder holding intri.yml and extri.yml, or one of them")


def read_easymocap(
    path: str | os.PathLike,
    *,
    units: str | None = None,
    scale_to_m: float | None = None,
    up=None,
    image_sizes=None,
    ignore_distortion: bool = False,
) -> Calibration:
    """Read an EasyMocap / ZJU-MoCap ``intri.yml`` + ``extri.yml`` pair.

    Parameters
    ----------
    path : path
        The folder holding both files (``.yml``, ``.yaml`` or ``.xml``), or either file.
    units, scale_to_m : default metres
    up : default ``'+z'``
    image_sizes : (width, height) or mapping name -> (width, height), optional
        Needed when the files have no ``H_``/``W_`` entries and no image named after
        the camera lies beside them (``images/<name>/`` or ``videos/<name>.mp4``).
    """
    intri, extri = _intri_extri(Path(path))
    fi, fe = _open(intri, "intrinsics file"), _open(extri, "extrinsics file")
    node = fi.getNode("names")
    if node.empty() or not node.isSeq():
        raise EigenbodyError(f"{intri}: missing the 'names' list of cameras")
    names = [node.at(i).string() for i in range(node.size())]
    raw = []
    for n in names:
        K = _mat(fi, f"K_{n}", intri, (9,)).reshape(3, 3)
        dist = _mat(fi, f"dist_{n}", intri, (4, 5, 8, 12, 14), required=False)
        rot = _mat(fe, f"Rot_{n}", extri, (9,), required=False)
        if rot is None:
            rv = fe.getNode(f"R_{n}")
            if rv.empty():
                raise EigenbodyError(
                    f"{extri}: camera {n!r} listed in {intri.name} has no extrinsics (R_{n}/Rot_{n})"
                )
            rot = _mat(fe, f"R_{n}", extri, (3, 9))
        R = _rotation(rot, extri, f"R_{n}")
        t = _mat(fe, f"T_{n}", extri, (3,))
        size = None
        h, w = fi.getNode(f"H_{n}"), fi.getNode(f"W_{n}")
        if not h.empty() and not w.empty():
            size = (int(w.real()), int(h.real()))
        raw.append(RawCamera(n, K, np.zeros(0) if dist is None else dist, R, t, size))
    root = intri.parent

    def size_from(rc: RawCamera):
        for cand in (root / "images" / rc.name, root / rc.name):
            if cand.is_dir():
                files = sorted(p for p in cand.iterdir() if p.is_file())
                if files:
                    return image_size_of(files[0])
        p = find_beside(root / "videos", rc.name) or find_beside(root, rc.name)
        return image_size_of(p) if p else None

    return build_calibration(
        raw, fmt="easymocap", source=intri, units=units, scale_to_m=scale_to_m, up=up,
        default_units="m", default_up="+z", image_sizes=image_sizes, size_from=size_from,
        ignore_distortion=ignore_distortion,
    )


def _fs_write(path: Path):
    import cv2

    return cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)


def write_easymocap(path: str | os.PathLike, rig: Rig | Calibration, ext: str = ".yml") -> Path:
    """Write ``intri.yml`` and ``extri.yml`` (with ``H_``/``W_`` sizes) into folder ``path``.

    A Rig is written in our frame (metres, +z up); a Calibration in its file's frame.
    ``ext='.xml'`` writes OpenCV XML instead of YAML.
    """
    if ext not in EASYMOCAP_EXTS:
        raise EigenbodyError(f"{path}: ext must be one of {', '.join(EASYMOCAP_EXTS)}, got {ext!r}")
    import cv2

    from .._atomic import atomic_output_dir

    cams = rig.to_file_frame() if isinstance(rig, Calibration) else [
        RawCamera(c.name, c.K, c.dist, c.R, c.t, (c.width, c.height)) for c in rig
    ]
    with atomic_output_dir(path, overwrite=True) as tmp:
        fi, fe = _fs_write(tmp / f"intri{ext}"), _fs_write(tmp / f"extri{ext}")
        for fs in (fi, fe):
            fs.startWriteStruct("names", cv2.FileNode_SEQ)
            for c in cams:
                fs.write("", c.name)
            fs.endWriteStruct()
        for c in cams:
            fi.write(f"K_{c.name}", np.asarray(c.K, dtype=np.float64))
            d = np.zeros(5)
            d[: min(5, len(c.dist))] = np.asarray(c.dist)[:5]
            fi.write(f"dist_{c.name}", (np.asarray(c.dist) if len(c.dist) > 5 else d).reshape(1, -1))
            fi.write(f"H_{c.name}", int(c.size[1]))
            fi.write(f"W_{c.name}", int(c.size[0]))
            R = np.asarray(c.R_file, dtype=np.float64)
            fe.write(f"R_{c.name}", cv2.Rodrigues(R)[0])
            fe.write(f"Rot_{c.name}", R)
            fe.write(f"T_{c.name}", np.asarray(c.t_file, dtype=np.float64).reshape(3, 1))
        fi.release()
        fe.release()
    return Path(path)


# ------------------------------------------------------- per-camera config.xml
def _config_files(path: Path) -> list[Path]:
    if path.is_file():
        return [path]
    files = sorted(path.glob("*/config.xml"), key=lambda p: natural_key(p.parent.name))
    if not files:
        raise EigenbodyError(f"{path}: no <camera>/config.xml files found")
    return files


def read_camera_xml(
    path: str | os.PathLike | Sequence[str | os.PathLike],
    *,
    units: str | None = None,
    scale_to_m: float | None = None,
    up=None,
    image_sizes=None,
    ignore_distortion: bool = False,
) -> Calibration:
    """Read per-camera OpenCV ``config.xml`` files (one a camera folder).

    Parameters
    ----------
    path : path or list of paths
        A folder with ``<camera>/config.xml`` (the camera is named after its
        folder), one such file, or a list of them.
    units, scale_to_m : default millimetres
    up : default ``'-z'`` (the checkerboard frame of ``uu-4cam-seated``); it is
        turned to +z by a half turn about x, a proper rotation.
    image_sizes : optional
        Default: the size of a video (``video.avi`` first) or image in the camera folder.
    """
    if isinstance(path, (str, os.PathLike)):
        files = _config_files(Path(path))
        source = Path(path)
    else:
        files = [Path(p) for p in path]
        source = files[0].parent.parent if files else Path(".")
    raw = []
    for f in files:
        fs = _open(f, "camera calibration")
        K = _mat(fs, "CameraMatrix", f, (9,)).reshape(3, 3)
        dist = _mat(fs, "DistortionCoeffs", f, (4, 5, 8, 12, 14), required=False)
        rkey = "Rotation" if not fs.getNode("Rotation").empty() else "RotationValues"
        tkey = "Translation" if not fs.getNode("Translation").empty() else "TranslationValues"
        R = _rotation(_mat(fs, rkey, f, (3, 9)), f, rkey)
        t = _mat(fs, tkey, f, (3,))
        size = None
        w, h = fs.getNode("ImageWidth"), fs.getNode("ImageHeight")
        if not w.empty() and not h.empty():
            size = (int(w.real()), int(h.real()))
        raw.append(RawCamera(f.parent.name, K, np.zeros(0) if dist is None else dist, R, t, size))
    by_name = {f.parent.name: f.parent for f in files}

    def size_from(rc: RawCamera):
        folder = by_name[rc.name]
        videos = sorted(p for p in folder.iterdir() if p.suffix.lower() in VIDEO_EXTS)
        videos.sort(key=lambda p: (p.stem != "video", p.name))
        if videos:
            return image_size_of(videos[0])
        p = find_beside(folder, "image") or find_beside(folder, "000000")
        return image_size_of(p) if p else None

    return build_calibration(
        raw, fmt="camera-xml", source=source, units=units, scale_to_m=scale_to_m, up=up,
        default_units="mm", default_up="-z", image_sizes=image_sizes, size_from=size_from,
        ignore_distortion=ignore_distortion,
    )


def write_camera_xml(path: str | os.PathLike, rig: Rig | Calibration) -> Path:
    """Write ``<camera>/config.xml`` files into folder ``path`` (atomically).

    A Rig is written in our frame and metres; a Calibration in its file's frame and unit.
    The reader's defaults (mm, -z up) then need ``units='m', up='+z'`` for a Rig.
    """
    import cv2

    from .._atomic import atomic_output_dir

    cams = rig.to_file_frame() if isinstance(rig, Calibration) else [
        RawCamera(c.name, c.K, c.dist, c.R, c.t, (c.width, c.height)) for c in rig
    ]
    with atomic_output_dir(path, overwrite=True) as tmp:
        for c in cams:
            (tmp / c.name).mkdir()
            fs = _fs_write(tmp / c.name / "config.xml")
            fs.write("CameraMatrix", np.asarray(c.K, dtype=np.float64))
            d = np.asarray(c.dist, dtype=np.float64)
            fs.write("DistortionCoeffs", (d if d.size else np.zeros(5)).reshape(1, -1))
            fs.write("Rotation", cv2.Rodrigues(np.asarray(c.R_file, dtype=np.float64))[0])
            fs.write("Translation", np.asarray(c.t_file, dtype=np.float64).reshape(3, 1))
            fs.write("ImageWidth", int(c.size[0]))
            fs.write("ImageHeight", int(c.size[1]))
            fs.release()
    return Path(path)
