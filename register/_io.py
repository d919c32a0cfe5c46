"""Joint export: JSON (one frame, metres) and TRC (frames, millimetres, read by OpenSim).

TRC layout (Motion Analysis "Track Row Column", as OpenSim reads it): three
header lines (``PathFileType``; the key names; their values, with
``Units = mm``), two rows of column labels (``Frame#  Time  name  ...`` and
``X1 Y1 Z1 ...``), one blank row, then one tab-separated row per frame: the
1-based frame number, the time in seconds and X/Y/Z of every marker. A joint
missing from a frame is written as three empty fields (OpenSim reads them as
NaN). Coordinates are our world frame (+z up) unless ``y_up=True``, which
rotates them into OpenSim's y-up convention: ``(x, y, z) -> (x, z, -y)``.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

from capture import JOINTS, EigenbodyError, atomic_write_text, read_json

from ._records import Registration

__all__ = ["write_joints_json", "read_joints_json", "write_trc", "read_trc"]

JOINTS_FORMAT = "eigenbody-joints"


def _joints_dict(joints, what: str) -> dict[str, np.ndarray]:
    if not isinstance(joints, dict):
        raise EigenbodyError(f"{what}: expected a dict joint name -> (3,) position, found "
                             f"{type(joints).__name__}")
    out = {}
    for k, v in joints.items():
        a = np.asarray(v, np.float64).reshape(-1)
        if a.shape != (3,):
            raise EigenbodyError(f"{what}: joint {k!r} must be 3 numbers (metres), found shape {a.shape}")
        out[str(k)] = a
    return out


def _ordered(names) -> list[str]:
    names = set(names)
    return [j for j in JOINTS if j in names] + sorted(names - set(JOINTS))


def write_joints_json(path: str | os.PathLike, registration_or_joints) -> None:
    """Write joints to a JSON file (world frame, metres), atomically.

    Parameters
    ----------
    path : path
    registration_or_joints : Registration or dict name -> (3,) float
        A registration also writes its stature, left/right confidence,
        missing parts and message.
    """
    doc: dict = {"format": JOINTS_FORMAT, "version": 1, "units": "m", "frame": "world (+z up)"}
    if isinstance(registration_or_joints, Registration):
        r = registration_or_joints
        joints = _joints_dict(r.joints_world, f"{path}")
        doc.update(ok=bool(r.ok), stature_m=None if not math.isfinite(r.stature_m) else r.stature_m,
                   left_right_confident=bool(r.left_right_confident),
                   missing_parts=list(r.missing_parts), message=r.message)
    else:
        joints = _joints_dict(registration_or_joints, f"{path}")
    doc["joints"] = {k: [float(x) for x in joints[k]] for k in _ordered(joints)}
    atomic_write_text(path, json.dumps(doc, indent=2) + "\n")


def read_joints_json(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read joints written by :func:`write_joints_json` (name -> (3,) float64 metres)."""
    doc = read_json(path, "joints JSON file")
    if not isinstance(doc, dict) or doc.get("format") != JOINTS_FORMAT or "joints" not in doc:
        raise EigenbodyError(f"{path}: expected a {JOINTS_FORMAT!r} JSON file with a 'joints' object")
    return _joints_dict(doc["joints"], f"{path}")


def write_trc(path: str | os.PathLike, joints_per_frame: list[dict], rate_hz: float,
              y_up: bool = False) -> None:
    """Write joints per frame as a TRC marker file (millimetres), atomically.

    Parameters
    ----------
    path : path
        Destination ``.trc`` file.
    joints_per_frame : list of dict name -> (3,) float
        World positions in metres, one dict per frame (a Registration's
        ``joints_world``); markers are the union of the names, in
        ``capture.JOINTS`` order first.
    rate_hz : float
        Frame rate; frame ``f`` (1-based) is at time ``(f - 1) / rate_hz``.
    y_up : bool
        Rotate into OpenSim's y-up frame.
    """
    rate = float(rate_hz)
    if not (math.isfinite(rate) and rate > 0):
        raise EigenbodyError(f"write_trc: rate_hz must be a positive number, found {rate_hz!r}")
    if not isinstance(joints_per_frame, (list, tuple)) or not joints_per_frame:
        raise EigenbodyError("write_trc: joints_per_frame must be a non-empty list of dicts")
    frames = [_joints_dict(f, f"write_trc: frame {i}") for i, f in enumerate(joints_per_frame)]
    names = _ordered(set().union(*[f.keys() for f in frames]))
    if not names:
        raise EigenbodyError("write_trc: no joints in any frame")
    n = len(frames)
    lines = [
        f"PathFileType\t4\t(X/Y/Z)\t{Path(path).name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
        f"{rate:.6g}\t{rate:.6g}\t{n}\t{len(names)}\tmm\t{rate:.6g}\t1\t{n}",
        "Frame#\tTime\t" + "\t".join(f"{m}\t\t" for m in names).rstrip("\t"),
        "\t\t" + "\t".join(f"X{i + 1}\tY{i + 1}\tZ{i + 1}" for i in range(len(names))),
        "",
    ]
    for f_i, fr in enumerate(frames):
        row = [str(f_i + 1), f"{f_i / rate:.6f}"]
        for m in names:
            if m in fr and np.all(np.isfinite(fr[m])):
                x, y, z = fr[m] * 1000.0
                if y_up:
                    x, y, z = x, z, -y
                row += [f"{x:.4f}", f"{y:.4f}", f"{z:.4f}"]
            else:
                row += ["", "", ""]
        lines.append("\t".join(row))
    atomic_write_text(path, "\n".join(lines) + "\n")


def read_trc(path: str | os.PathLike):
    """Read a TRC marker file.

    Returns
    -------
    names : list of str
    times_s : (f,) float64
    points_m : (f, m, 3) float64
        Marker positions converted to metres (from the file's ``Units``), NaN
        where a marker is missing; in the file's own frame.
    """
    p = Path(path)
    if not p.is_file():
        raise EigenbodyError(f"{p}: TRC file not found")
    lines = p.read_text(encoding="utf-8").splitlines()
    if len(lines) < 5 or not lines[0].startswith("PathFileType"):
        raise EigenbodyError(f"{p}: not a TRC file (expected 'PathFileType' on line 1)")
    keys = lines[1].split("\t")
    vals = lines[2].split("\t")
    head = dict(zip(keys, vals, strict=False))
    scale = {"mm": 1e-3, "m": 1.0, "cm": 1e-2}.get(head.get("Units", "mm").strip())
    if scale is None:
        raise EigenbodyError(f"{p}: unknown Units {head.get('Units')!r} (expected mm, cm or m)")
    labels = lines[3].split("\t")
    names = [x for x in labels[2:] if x.strip()]
    rows = [ln for ln in lines[5:] if ln.strip()]
    times, pts = [], []
    for i, ln in enumerate(rows):
        f = ln.split("\t")
        f += [""] * (2 + 3 * len(names) - len(f))
        try:
            times.append(float(f[1]))
            pts.append([float(x) if x.strip() else np.nan for x in f[2:2 + 3 * len(names)]])
        except ValueError as exc:
            raise EigenbodyError(f"{p}: data row {i + 1} is not numeric ({exc})") from exc
    arr = np.asarray(pts, np.float64).reshape(len(rows), len(names), 3) * scale
    try:
        n_frames = int(head.get("NumFrames", len(rows)))
    except ValueError:
        n_frames = len(rows)
    if n_frames != len(rows):
        raise EigenbodyError(f"{p}: header says NumFrames {n_frames}, found {len(rows)} data rows")
    return names, np.asarray(times, np.float64), arr
