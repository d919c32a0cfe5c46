"""Per-image 3x4 projection matrices (``david_00.pa`` ...), one plain-text file an image.

Each file holds 12 numbers, ``P`` row by row, with ``x ~ P X`` in pixels whose
centres lie at integer coordinates. ``P`` is decomposed by RQ into ``K [R | t]``
with positive focal lengths and ``det R = +1`` (the overall sign of ``P`` is
chosen so that ``det P[:, :3] > 0``).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .._camera import Rig
from .._errors import EigenbodyError
from ._common import (
    Calibration,
    RawCamera,
    build_calibration,
    find_beside,
    image_size_of,
    natural_key,
    parse_floats,
    read_text,
)

__all__ = ["PROJECTION_EXTS", "decompose_projection", "read_projection_matrices",
           "write_projection_matrices"]

#: File extensions taken as one-projection-matrix-a-file calibrations.
PROJECTION_EXTS = (".pa", ".P", ".proj")


def decompose_projection(P: np.ndarray, where: str = "projection matrix"):
    """Split ``P ~ K [R | t]`` by RQ decomposition.

    Parameters
    ----------
    P : (3, 4) float
        Any non-zero multiple of a finite camera's projection matrix.

    Returns
    -------
    K : (3, 3) float64
        Upper triangular, positive diagonal, ``K[2, 2] == 1``.
    R : (3, 3) float64
        camera_from_world rotation, det +1.
    t : (3,) float64
        camera_from_world translation (units of the world frame of ``P``).
    """
    import scipy.linalg

    P = np.asarray(P, dtype=np.float64).reshape(3, 4)
    M = P[:, :3]
    det = np.linalg.det(M)
    if not np.isfinite(det) or abs(det) < 1e-12 * max(1.0, np.abs(M).max()) ** 3:
        raise EigenbodyError(f"{where}: the left 3x3 block of P is singular (not a finite camera)")
    P = P * np.sign(det)
    K, R = scipy.linalg.rq(P[:, :3])
    D = np.diag(np.sign(np.diag(K)))
    K, R = K @ D, D @ R
    t = np.linalg.solve(K, P[:, 3])
    K = K / K[2, 2]
    K[1, 0] = K[2, 0] = K[2, 1] = 0.0
    return K, R, t


def _files(path) -> list[Path]:
    if isinstance(path, (str, os.PathLike)):
        p = Path(path)
        if p.is_file():
            return [p]
        files = [f for f in p.iterdir() if f.is_file() and f.suffix in PROJECTION_EXTS] if p.is_dir() else []
        if not files:
            raise EigenbodyError(
                f"{p}: no projection-matrix files ({', '.join(PROJECTION_EXTS)}) found"
            )
        return sorted(files, key=lambda f: natural_key(f.name))
    return [Path(f) for f in path]


def read_projection_matrices(
    path: str | os.PathLike | Sequence[str | os.PathLike],
    *,
    units: str | None = None,
    scale_to_m: float | None = None,
    up=None,
    image_sizes=None,
) -> Calibration:
    """Read one 3x4 projection matrix a file; the camera is named after the file stem.

    Parameters
    ----------
    path : folder, file, or list of files
    units, scale_to_m : default metres (the format has no unit)
    up : default ``'infer'``
    image_sizes : optional
        Default: the size of the image with the same stem beside each file.
    """
    files = _files(path)
    raw = []
    for f in files:
        P = parse_floats(read_text(f, "projection matrix file"), f, "3x4 projection matrix", 12)
        K, R, t = decompose_projection(P.reshape(3, 4), str(f))
        raw.append(RawCamera(f.stem, K, np.zeros(0), R, t))
    folder = {f.stem: f.parent for f in files}

    def size_from(rc: RawCamera):
        p = find_beside(folder[rc.name], rc.name)
        return image_size_of(p) if p else None

    source = path if isinstance(path, (str, os.PathLike)) else files[0].parent
    return build_calibration(
        raw, fmt="projection", source=source, units=units, scale_to_m=scale_to_m, up=up,
        default_units="m", default_up="infer", image_sizes=image_sizes, size_from=size_from,
    )


def write_projection_matrices(path: str | os.PathLike, rig: Rig | Calibration, ext: str = ".pa") -> Path:
    """Write ``<camera><ext>`` files holding ``P = K [R | t]`` into folder ``path``.

    Distortion cannot be stored and must be zero.
    """
    from .._atomic import atomic_output_dir

    cams = rig.to_file_frame() if isinstance(rig, Calibration) else [
        RawCamera(c.name, c.K, c.dist, c.R, c.t, (c.width, c.height)) for c in rig
    ]
    with atomic_output_dir(path, overwrite=True) as tmp:
        for c in cams:
            if np.any(np.asarray(c.dist) != 0):
                raise EigenbodyError(
                    f"{path}: camera {c.name!r} has lens distortion, which a 3x4 P cannot hold"
                )
            P = np.asarray(c.K) @ np.hstack([c.R_file, np.asarray(c.t_file).reshape(3, 1)])
            (tmp / f"{c.name}{ext}").write_text(
                "\n".join(" ".join(f"{v:.17g}" for v in row) for row in P) + "\n"
            )
    return Path(path)
