"""The ``CalibParamsB.txt`` text of ``thu-20cam-dress``.

Eight non-blank lines a camera (blank lines between cameras are ignored): the
0-based camera index; three lines of K (note the small skew ``K[0, 1]``); one
line ``k1 k2``; three lines of ``[R | t]`` (world to camera, ``x ~ K [R | t] X``).
The world frame is camera 0's (``R = I, t = 0``), so up is not an axis of it:
it is inferred from the cameras' mean down axis. The unit is about a decimetre
(the subject is about 16 units tall), hence ``units='dm'`` by default.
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
    parse_floats,
    read_text,
)

__all__ = ["read_thu_calib", "write_thu_calib", "thu_camera_name"]


def thu_camera_name(index: int) -> str:
    """Our name for camera ``index`` of a THU file: ``cam00``, ``cam01``, ..."""
    return f"cam{index:02d}"


def read_thu_calib(
    path: str | os.PathLike,
    *,
    units: str | None = None,
    scale_to_m: float | None = None,
    up=None,
    image_sizes=None,
    size_from=None,
    ignore_distortion: bool = False,
) -> Calibration:
    """Read a THU ``CalibParams*.txt`` file.

    Parameters
    ----------
    path : path
        The file (or a folder holding one ``CalibParams*.txt``).
    units, scale_to_m : default ``'dm'``
    up : default ``'infer'``
    image_sizes : (width, height) or mapping, optional
        The file has no image size; the image-folder importer passes the sizes of
        the images it finds.
    ignore_distortion : bool
        Drop ``k1 k2``.

    Raises
    ------
    EigenbodyError
        A camera index missing or repeated, a block that is not 8 lines of the
        expected counts of numbers, a rotation that is not one.
    """
    path = Path(path)
    if path.is_dir():
        files = sorted(path.glob("CalibParams*.txt"))
        if len(files) != 1:
            raise EigenbodyError(f"{path}: expected one CalibParams*.txt, found {len(files)}")
        path = files[0]
    lines = [(i + 1, ln.strip()) for i, ln in enumerate(read_text(path, "THU calibration").splitlines())]
    lines = [(i, ln) for i, ln in lines if ln]
    if not lines or len(lines) % 8:
        raise EigenbodyError(
            f"{path}: expected 8 non-blank lines a camera, found {len(lines)} lines "
            "(a camera is incomplete or the file is truncated)"
        )
    raw = []
    indices = []
    for b in range(0, len(lines), 8):
        block = lines[b : b + 8]
        ln0, head = block[0]
        try:
            idx = int(head)
        except ValueError:
            raise EigenbodyError(
                f"{path}: line {ln0}: expected a camera index, found {head!r}"
            ) from None
        K = np.stack([parse_floats(block[1 + r][1], path, f"line {block[1 + r][0]} (K row)", 3)
                      for r in range(3)])
        k = parse_floats(block[4][1], path, f"line {block[4][0]} (k1 k2)", 2)
        Rt = np.stack([parse_floats(block[5 + r][1], path, f"line {block[5 + r][0]} ([R|t] row)", 4)
                       for r in range(3)])
        R = check_rotation(Rt[:, :3], path, f"camera {idx} rotation")
        indices.append(idx)
        raw.append(RawCamera(thu_camera_name(idx), K, np.array([k[0], k[1], 0.0, 0.0]), R, Rt[:, 3]))
    expected = set(range(len(indices)))
    if set(indices) != expected or len(set(indices)) != len(indices):
        missing = sorted(set(range(max(indices) + 1)) - set(indices))
        raise EigenbodyError(
            f"{path}: camera indices must be 0..{len(indices) - 1} once each; "
            f"found {indices}" + (f", missing {missing}" if missing else "")
        )
    return build_calibration(
        raw, fmt="thu", source=path, units=units, scale_to_m=scale_to_m, up=up,
        default_units="dm", default_up="infer", image_sizes=image_sizes, size_from=size_from,
        ignore_distortion=ignore_distortion,
    )


def write_thu_calib(path: str | os.PathLike, rig: Rig | Calibration) -> Path:
    """Write a ``CalibParamsB.txt``-style file (cameras numbered in rig order).

    Only ``k1 k2`` distortion can be stored; anything else must be zero.
    """
    from .._atomic import atomic_write_text

    cams = rig.to_file_frame() if isinstance(rig, Calibration) else [
        RawCamera(c.name, c.K, c.dist, c.R, c.t, (c.width, c.height)) for c in rig
    ]
    blocks = []
    for i, c in enumerate(cams):
        d = np.zeros(max(2, len(c.dist)))
        d[: len(c.dist)] = c.dist
        if np.any(d[2:] != 0):
            raise EigenbodyError(f"{path}: camera {c.name!r}: only k1 k2 distortion can be written")
        rows = [str(i)]
        rows += ["\t".join(f"{v:.17g}" for v in r) for r in np.asarray(c.K)]
        rows.append(f"{d[0]:.17g}\t{d[1]:.17g}")
        Rt = np.hstack([c.R_file, np.asarray(c.t_file).reshape(3, 1)])
        rows += ["\t".join(f"{v:.17g}" for v in r) for r in Rt]
        blocks.append("\n".join(rows))
    atomic_write_text(path, "\n\n".join(blocks) + "\n")
    return Path(path)
