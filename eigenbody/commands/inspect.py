"""``eigenbody inspect CAPTURE``: read a capture folder and describe it."""

from __future__ import annotations

import argparse

NAME = "inspect"
HELP = "read a capture folder, validate every frame, and describe it"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("capture", help="canonical capture folder")
    p.add_argument("--frames", type=int, default=None, help="validate only the first N frames")


def run(args: argparse.Namespace) -> int:
    from capture import read_capture

    cap = read_capture(args.capture)
    print(f"{cap.root}: {len(cap.rig)} cameras, {len(cap)} frames")
    for cam in cap.rig:
        c = cam.center_world
        print(
            f"  {cam.name:>12s}  {cam.width}x{cam.height}  f={cam.K[0, 0]:.1f}px  "
            f"centre=({c[0]:+.3f}, {c[1]:+.3f}, {c[2]:+.3f}) m  dist={len(cam.dist)}"
        )
    ids = cap.frame_ids if args.frames is None else cap.frame_ids[: args.frames]
    for fid in ids:
        f = cap.frame(fid)
        fg = sum(int(m.sum()) for m in f.silhouettes.values())
        print(f"  frame {fid}: {fg} foreground pixels, truth={'yes' if f.truth else 'no'}")
    return 0
