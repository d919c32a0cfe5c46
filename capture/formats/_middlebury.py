"""The Middlebury multi-view ``<name>_par.txt`` format.

First line: the number of views. Then one line a view::

    imgname.png k11 k12 k13 k21 k22 k23 k31 k32 k33 r11 ... r33 t1 t2 t3

with ``P = K [R t]``, world to camera; image origin at the top-left pixel's
centre (as ours). The dataset's unit is metres.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .._camera import Rig
from .._errors import EigenbodyError
from ._common import (
    Calibration,
    RawCamera,
    build_calibration,
    check_rotation,
    image_size_of,
    parse_floats,
    read_text,
)

__all__ = ["read_middlebury_par", "write_middlebury_par"]


def _par_file(path: Path) -> Path:
    if path.is_dir():
        files = sorted(path.glob("*_par.txt"))
        if len(files) != 1:
            raise EigenbodyError(
                f"{path}: expected exactly one *_par.txt file, found {len(files)}"
            )
        return files[0]
    return path


def read_middlebury_par(
    path: str | os.PathLike,
    *,
    units: str | None = None,
    scale_to_m: float | None = None,
    up=None,
    image_sizes=None,
) -> Calibration:
    """Read a Middlebury ``_par.txt`` file.

    Parameters
    ----------
    path : path
        The file, or a folder holding exactly one ``*_par.txt``.
    units, scale_to_m : default metres
    up : default ``'infer'`` (the gantry rolls its camera, so this falls back to
        "the cameras are above the subject"; see :func:`infer_up_file`)
    image_sizes : optional
        Default: read from the images named in the file, beside it.

    Returns
    -------
    Calibration
        Cameras named after their image (extension dropped), in file order.
    """
    path = _par_file(Path(path))
    lines = [ln.strip() for ln in read_text(path, "Middlebury camera file").splitlines()]
    lines = [ln for ln in lines if ln]
    if not lines:
        raise EigenbodyError(f"{path}: empty Middlebury camera file")
    try:
        count = int(lines[0])
    except ValueError:
        raise EigenbodyError(
            f"{path}: line 1 must be the number of views, found {lines[0]!r}"
        ) from None
    views = lines[1:]
    if len(views) != count:
        raise EigenbodyError(
            f"{path}: line 1 announces {count} views but {len(views)} view lines follow "
            "(a camera is missing or the file is truncated)"
        )
    raw = []
    for i, ln in enumerate(views, start=2):
        name, _, rest = ln.partition(" ")
        v = parse_floats(rest, path, f"line {i} ({name})", 21)
        R = check_rotation(v[9:18].reshape(3, 3), path, f"line {i} ({name}) rotation")
        raw.append(RawCamera(os.path.splitext(name)[0], v[:9].reshape(3, 3), np.zeros(0), R, v[18:],
                             None, name))

    def size_from(rc: RawCamera):
        p = path.parent / rc.image_name
        return image_size_of(p) if p.is_file() else None

    return build_calibration(
        raw, fmt="middlebury", source=path, units=units, scale_to_m=scale_to_m, up=up,
        default_units="m", default_up="infer", image_sizes=image_sizes, size_from=size_from,
    )


def write_middlebury_par(path: str | os.PathLike, rig: Rig | Calibration) -> Path:
    """Write a ``_par.txt`` file (distortion cannot be stored: it must be zero).

    A Rig is written in our frame and metres; a Calibration in its file's frame and unit.
    """
    from .._atomic import atomic_write_text

    if isinstance(rig, Calibration):
        cams = rig.to_file_frame()
        names = rig.image_names
    else:
        cams = [RawCamera(c.name, c.K, c.dist, c.R, c.t, (c.width, c.height)) for c in rig]
        names = {}
    out = [str(len(cams))]
    for c in cams:
        if np.any(np.asarray(c.dist) != 0):
            raise EigenbodyError(
                f"{path}: camera {c.name!r} has lens distortion, which the _par format cannot hold"
            )
        nums = [*np.asarray(c.K).ravel(), *np.asarray(c.R_file).ravel(), *np.asarray(c.t_file)]
        out.append(" ".join([names.get(c.name, f"{c.name}.png")] + [repr(float(x)) for x in nums]))
    atomic_write_text(path, "\n".join(out) + "\n")
    return Path(path)
