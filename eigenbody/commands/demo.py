"""``eigenbody demo``: placeholder until the pipeline exists (issue 7 replaces it)."""

from __future__ import annotations

import argparse

NAME = "demo"
HELP = "run the pipeline on an embedded synthetic default"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="demo-output", help="output folder (default: demo-output)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output folder")


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from capture import Camera, Capture, Frame, Rig, read_capture, write_capture

    cams = []
    for i, ang in enumerate(np.linspace(0, 2 * np.pi, 4, endpoint=False)):
        c = np.array([3 * np.cos(ang), 3 * np.sin(ang), 1.0])
        z = -c / np.linalg.norm(c)
        x = np.cross(z, [0, 0, 1.0])
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        R = np.stack([x, y, z])
        cams.append(Camera(f"cam{i:02d}", [[500, 0, 320], [0, 500, 240], [0, 0, 1]], [], 640, 480, R, -R @ c))
    rig = Rig(tuple(cams))
    masks = {c.name: np.zeros((480, 640), bool) for c in cams}
    cap = Capture.from_frames(rig, [Frame("000000", masks)], {"provenance": "eigenbody demo"})
    out = write_capture(args.out, cap, overwrite=args.overwrite)
    back = read_capture(out)
    print(f"wrote and read back {out}: {len(back.rig)} cameras, {len(back)} frame(s)")
    return 0
