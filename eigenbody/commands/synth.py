"""``eigenbody synth``: render a synthetic capture folder with ground truth."""

from __future__ import annotations

import argparse
import re

NAME = "synth"
HELP = "render posed mannequins from a camera rig into a capture folder (with truth)"
DESCRIPTION = (
    "Render a posed mannequin (or a pose sequence) from a ring of cameras with pyrender on "
    "OSMesa, and write the canonical capture folder: silhouettes, rig, and per-frame truth "
    "(joints, solids, part-label images). See docs/synth.md."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from synth import DEFAULTS, POSES, SEQUENCES

    d = DEFAULTS
    p.add_argument("--out", required=True, help="output capture folder")
    p.add_argument("--pose", default=d.pose,
                   help=f"pose name, 'random', or a sequence ({', '.join(SEQUENCES)}); "
                        f"poses: {', '.join(POSES)} (default: {d.pose})")
    p.add_argument("--subject", default=None,
                   help="subject seed (random_subject(SEED, --kind)); default: the average adult")
    p.add_argument("--kind", default="any", choices=("adult", "child", "any"),
                   help="kind of random subject for --subject (default: any)")
    p.add_argument("--cameras", default=d.n_cameras, help=f"number of cameras (default: {d.n_cameras})")
    p.add_argument("--rings", default=1, help="camera rings (default: 1)")
    p.add_argument("--size", default=f"{d.width}x{d.height}",
                   help=f"image size WxH in pixels (default: {d.width}x{d.height})")
    p.add_argument("--fov", default=d.fov_deg, help=f"horizontal field of view, degrees (default: {d.fov_deg})")
    p.add_argument("--radius", default=d.radius_m, help=f"camera ring radius, metres (default: {d.radius_m})")
    p.add_argument("--frames", default=d.frames, help=f"number of frames (default: {d.frames})")
    p.add_argument("--seed", default=d.seed, help=f"seed of random poses and noise (default: {d.seed})")
    p.add_argument("--heading", default=0.0, help="subject heading, degrees (0 faces +y)")
    p.add_argument("--noise", default=None,
                   help="silhouette noise, e.g. 'erode=1,holes=5,speckle=0.001,drop=1,drop_mode=empty,corrupt=1'")
    p.add_argument("--distortion", default=None,
                   help="lens distortion k1,k2,p1,p2[,k3] given to every camera (OpenCV order)")
    p.add_argument("--perturb", default=0.0,
                   help="perturb the written calibration by this scale (robustness tests; default 0)")
    p.add_argument("--images", action="store_true", help="also write shaded colour images")
    p.add_argument("--preview", default=None, metavar="PNG",
                   help="also save a picture of frame 0 (silhouettes and part labels) to this PNG")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output folder")


def _num(value, name: str, kind=float, lo=None):
    from capture import EigenbodyError

    try:
        v = kind(value)
    except (TypeError, ValueError):
        raise EigenbodyError(f"--{name}: expected {'an integer' if kind is int else 'a number'}, got {value!r}") from None
    if lo is not None and v < lo:
        raise EigenbodyError(f"--{name}: must be >= {lo}, got {value!r}")
    return v


def run(args: argparse.Namespace) -> int:
    import os

    os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
    from tqdm import tqdm

    import synth
    from capture import EigenbodyError, write_capture

    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", str(args.size))
    if not m or int(m.group(1)) < 8 or int(m.group(2)) < 8:
        raise EigenbodyError(f"--size: expected WxH with W, H >= 8 pixels (e.g. 640x480), got {args.size!r}")
    width, height = int(m.group(1)), int(m.group(2))
    n_cameras = _num(args.cameras, "cameras", int, 1)
    frames = _num(args.frames, "frames", int, 1)
    rings = _num(args.rings, "rings", int, 1)
    seed = _num(args.seed, "seed", int, 0)
    pose = str(args.pose)
    if pose not in synth.POSES and pose not in synth.SEQUENCES and pose != "random":
        raise EigenbodyError(
            f"--pose: unknown pose {pose!r}; expected 'random', one of {', '.join(synth.POSES)}, "
            f"or a sequence: {', '.join(synth.SEQUENCES)}"
        )
    subject = None
    if args.subject is not None:
        subject = synth.random_subject(_num(args.subject, "subject", int, 0), args.kind)
    dist = ()
    if args.distortion:
        try:
            dist = tuple(float(v) for v in str(args.distortion).split(","))
        except ValueError:
            raise EigenbodyError(f"--distortion: expected comma-separated numbers, got {args.distortion!r}") from None
        if len(dist) not in (4, 5, 8):
            raise EigenbodyError(f"--distortion: expected 4, 5 or 8 coefficients, got {len(dist)}")
    rig = synth.ring_rig(n_cameras, width, height, fov_deg=_num(args.fov, "fov"),
                         radius_m=_num(args.radius, "radius"), rings=rings, dist=dist)
    noise = synth.Noise.parse(args.noise) if args.noise else None
    cap = synth.synthesize(pose, subject=subject, rig=rig, frames=frames, noise=noise, seed=seed,
                           heading_deg=_num(args.heading, "heading"), images=args.images,
                           perturb=_num(args.perturb, "perturb", float, 0.0), lazy=True)
    # Frames render one at a time as they are written: the bar tracks the real work.
    progress = None if args.no_progress else (lambda it: tqdm(it, total=len(cap), desc="synth", unit="frame"))
    out = write_capture(args.out, cap, overwrite=args.overwrite, progress=progress)
    if args.preview:
        synth.save_capture_preview(cap, args.preview)
        print(f"preview of frame 0: {args.preview}")
    s = cap.metadata["synth"]
    print(f"wrote {out}: {len(cap.rig)} cameras {width}x{height}, {len(cap)} frame(s), pose {s['pose']}, "
          f"subject {s['subject']['kind']} {s['subject']['stature_m']:.2f} m")
    return 0
