"""Calibration readers and writers for other tools' formats.

Each reader returns a :class:`Calibration` whose ``rig`` is in our conventions
(metres, +z up, OpenCV camera frame) and which records the scale and rotation
it applied. :func:`read_calibration` detects the format of a file or folder.

=================  ==========================================  ====================
format             files                                       reader / writer
=================  ==========================================  ====================
``colmap``         ``cameras.txt|bin``, ``images.txt|bin``     read_colmap / write_colmap
``easymocap``      ``intri.yml`` + ``extri.yml``               read_easymocap / write_easymocap
``camera-xml``     ``<camera>/config.xml`` (OpenCV XML)        read_camera_xml / write_camera_xml
``middlebury``     ``<name>_par.txt``                          read_middlebury_par / write_middlebury_par
``projection``     ``<image>.pa`` (3x4 P a file)               read_projection_matrices / write_projection_matrices
``thu``            ``CalibParams*.txt``                        read_thu_calib / write_thu_calib
=================  ==========================================  ====================
"""

from __future__ import annotations

import os
from pathlib import Path

from .._errors import EigenbodyError
from ._colmap import COLMAP_MODELS, read_colmap, write_colmap
from ._common import (
    UNITS_TO_M,
    Calibration,
    RawCamera,
    infer_units,
    infer_up_file,
    rotation_up_to_z,
)
from ._middlebury import read_middlebury_par, write_middlebury_par
from ._opencv import read_camera_xml, read_easymocap, write_camera_xml, write_easymocap
from ._projection import (
    PROJECTION_EXTS,
    decompose_projection,
    read_projection_matrices,
    write_projection_matrices,
)
from ._thu import read_thu_calib, thu_camera_name, write_thu_calib

__all__ = [
    "Calibration",
    "RawCamera",
    "FORMATS",
    "UNITS_TO_M",
    "COLMAP_MODELS",
    "PROJECTION_EXTS",
    "detect_calibration_format",
    "read_calibration",
    "read_colmap",
    "write_colmap",
    "read_easymocap",
    "write_easymocap",
    "read_camera_xml",
    "write_camera_xml",
    "read_middlebury_par",
    "write_middlebury_par",
    "read_projection_matrices",
    "write_projection_matrices",
    "decompose_projection",
    "read_thu_calib",
    "write_thu_calib",
    "thu_camera_name",
    "infer_up_file",
    "infer_units",
    "rotation_up_to_z",
]

#: Format name -> reader.
FORMATS = {
    "colmap": read_colmap,
    "easymocap": read_easymocap,
    "camera-xml": read_camera_xml,
    "middlebury": read_middlebury_par,
    "projection": read_projection_matrices,
    "thu": read_thu_calib,
}


def _detect_file(p: Path) -> str | None:
    name = p.name.lower()
    if name in ("cameras.txt", "cameras.bin", "images.txt", "images.bin"):
        return "colmap"
    if name in ("intri.yml", "extri.yml", "intri.yaml", "extri.yaml", "intri.xml", "extri.xml"):
        return "easymocap"
    if name.endswith("_par.txt"):
        return "middlebury"
    if p.suffix in PROJECTION_EXTS:
        return "projection"
    if name.startswith("calibparams") and name.endswith(".txt"):
        return "thu"
    if p.suffix.lower() == ".xml":
        try:
            head = p.read_text(errors="replace")[:4000]
        except OSError:
            return None
        if "<opencv_storage>" in head and "CameraMatrix" in head:
            return "camera-xml"
    return None


def detect_calibration_format(path: str | os.PathLike) -> tuple[str, Path]:
    """Find the calibration in a file or folder.

    Returns
    -------
    (format, path) : (str, Path)
        A key of :data:`FORMATS` and the path to pass to its reader.

    Raises
    ------
    EigenbodyError
        Naming the path and the formats looked for, when none matches.
    """
    p = Path(path)
    if not p.exists():
        raise EigenbodyError(f"{p}: calibration not found")
    if p.is_file():
        fmt = _detect_file(p)
        if fmt is None:
            raise EigenbodyError(
                f"{p}: unknown calibration format; expected one of {', '.join(FORMATS)} "
                "(see capture.formats)"
            )
        return fmt, p
    for cand in (p, p / "sparse" / "0", p / "sparse"):
        if (cand / "cameras.txt").is_file() or (cand / "cameras.bin").is_file():
            return "colmap", cand
    if any((p / f"intri{e}").is_file() for e in (".yml", ".yaml", ".xml")):
        return "easymocap", p
    found = [f for f in sorted(p.iterdir()) if f.is_file()]
    thu = [f for f in found if _detect_file(f) == "thu"]
    if len(thu) == 1:
        return "thu", thu[0]
    par = [f for f in found if f.name.lower().endswith("_par.txt")]
    if len(par) == 1:
        return "middlebury", par[0]
    if any(f.suffix in PROJECTION_EXTS for f in found):
        return "projection", p
    if any((d / "config.xml").is_file() for d in p.iterdir() if d.is_dir()):
        return "camera-xml", p
    raise EigenbodyError(
        f"{p}: no known calibration found (looked for COLMAP cameras.txt/.bin, intri.yml + "
        "extri.yml, <camera>/config.xml, *_par.txt, *.pa projection matrices, CalibParams*.txt)"
    )


def read_calibration(path: str | os.PathLike, format: str | None = None, **options) -> Calibration:
    """Read a calibration, detecting its format unless ``format`` is given.

    Parameters
    ----------
    path : path
        A calibration file, or a folder holding one.
    format : str, optional
        A key of :data:`FORMATS`.
    **options
        Passed to the reader: ``units``, ``scale_to_m``, ``up``, ``image_sizes``,
        ``ignore_distortion`` (where the format has distortion).
    """
    if format is None:
        format, path = detect_calibration_format(path)
    elif format not in FORMATS:
        raise EigenbodyError(
            f"{path}: unknown calibration format {format!r}; expected one of {', '.join(FORMATS)}"
        )
    return FORMATS[format](path, **options)
