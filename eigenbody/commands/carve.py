"""``eigenbody carve CAPTURE --out DIR``: carve every frame into a voxel grid."""

from __future__ import annotations

import argparse

NAME = "carve"
HELP = "carve the silhouettes of a capture into voxel grids (npz, PLY points, mesh) and figures"
DESCRIPTION = (
    "Space-carve each frame of a capture folder. Writes, into --out (atomically), per frame "
    "FRAME/grid.npz (carve.VoxelGrid), FRAME/points.ply (voxel centres), FRAME/mesh.ply or "
    ".obj (marching cubes) and FRAME/carve.png (a picture of the first frames), and "
    "figures.json: parameters, and per frame ok/message, voxel count, volume, reprojection "
    "IoU per camera, what the clean-up removed, and timings. Defaults come from "
    "carve.CarveParams."
)

# option -> CarveParams field; the defaults shown are read from the dataclass
_OPTIONS = (
    ("--voxel-size", "voxel_size_m", float),
    ("--margin", "margin_m", float),
    ("--outside-image", "outside_image", str),
    ("--tolerance", "tolerance", int),
    ("--min-views", "min_views", int),
    ("--method", "method", str),
    ("--keep-components", "keep_components", str),
    ("--min-component-voxels", "min_component_voxels", int),
    ("--connectivity", "connectivity", int),
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from dataclasses import fields

    from carve import CarveParams
    from carve._params import KEEP_CHOICES, METHOD_CHOICES, OUTSIDE_IMAGE_CHOICES
    from eigenbody.config import field_help

    p.add_argument("capture", help="canonical capture folder (see docs/capture-format.md)")
    p.add_argument("--out", required=True, help="output folder (written atomically)")
    p.add_argument("--frames", nargs="+", default=None, metavar="FRAME",
                   help="frames to carve: frame ids, positions, or START:STOP slices of positions "
                        "(default: all)")
    by_name = {f.name: f for f in fields(CarveParams)}
    choices = {"outside_image": OUTSIDE_IMAGE_CHOICES, "method": METHOD_CHOICES,
               "keep_components": KEEP_CHOICES, "connectivity": (1, 2, 3)}
    for opt, name, tp in _OPTIONS:
        f = by_name[name]
        p.add_argument(opt, dest=name, type=tp, default=None, choices=choices.get(name),
                       help=f"{field_help(CarveParams, f)} (default {f.default!r})".replace("%", "%%"))
    p.add_argument("--no-fill-holes", dest="fill_holes", action="store_false", default=None,
                   help="do not fill internal cavities")
    p.add_argument("--bounds", nargs=6, type=float, default=None,
                   metavar=("XMIN", "YMIN", "ZMIN", "XMAX", "YMAX", "ZMAX"),
                   help="world box to carve, metres (default: from the silhouette cones)")
    p.add_argument("--mesh-format", choices=("ply", "obj"), default="ply", help="mesh file format")
    p.add_argument("--pictures", type=int, default=3, metavar="N",
                   help="render a picture of the first N frames (0: none)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output folder")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def select_frames(frame_ids: tuple[str, ...], tokens: list[str] | None) -> list[str]:
    """Frame ids from ``--frames`` tokens: ids, positions or ``START:STOP`` slices."""
    from capture import EigenbodyError

    if not tokens:
        return list(frame_ids)
    out: list[str] = []
    for tok in tokens:
        for part in (t for t in tok.split(",") if t):
            if part in frame_ids:
                out.append(part)
                continue
            try:
                if ":" in part:
                    a, _, b = part.partition(":")
                    out.extend(frame_ids[slice(int(a) if a else None, int(b) if b else None)])
                else:
                    out.append(frame_ids[int(part)])
            except (ValueError, IndexError):
                raise EigenbodyError(
                    f"--frames: {part!r} is not a frame id, a position (0..{len(frame_ids) - 1}) "
                    f"or a START:STOP slice; frames are {', '.join(frame_ids[:8])}"
                    f"{' ...' if len(frame_ids) > 8 else ''}"
                ) from None
    if not out:
        raise EigenbodyError(f"--frames: {' '.join(tokens)!r} selects no frame")
    return list(dict.fromkeys(out))


def params_from_args(args: argparse.Namespace):
    """A CarveParams with the options that were given (the rest at their defaults)."""
    from carve import CarveParams

    given = {name: getattr(args, name) for _, name, _ in _OPTIONS if getattr(args, name) is not None}
    if args.fill_holes is not None:
        given["fill_holes"] = args.fill_holes
    return CarveParams(**given)


def run(args: argparse.Namespace) -> int:
    import json
    import time

    import numpy as np
    from tqdm import tqdm

    from capture import atomic_output_dir, read_capture
    from carve import carve_frame, render_grid_png

    params = params_from_args(args)
    cap = read_capture(args.capture)
    frames = select_frames(cap.frame_ids, args.frames)
    bounds = None
    if args.bounds is not None:
        bounds = (np.array(args.bounds[:3]), np.array(args.bounds[3:]))
    summary: dict = {
        "capture": str(cap.root),
        "params": params.to_dict(),
        "bounds_m": None if bounds is None else [b.tolist() for b in bounds],
        "frames": [],
    }
    t0 = time.perf_counter()
    with atomic_output_dir(args.out, overwrite=args.overwrite) as tmp:
        bar = tqdm(frames, desc="carve", unit="frame", disable=args.no_progress or None)
        for i, fid in enumerate(bar):
            frame = cap.frame(fid)
            res = carve_frame(cap.rig, frame.silhouettes, params, bounds)
            d = tmp / fid
            d.mkdir()
            res.grid.to_npz(d / "grid.npz")
            res.grid.write_ply_points(d / "points.ply")
            res.grid.write_mesh(d / f"mesh.{args.mesh_format}")
            if i < args.pictures and res.grid.count:
                render_grid_png(res.grid, d / "carve.png", title=f"{cap.root.name} frame {fid}")
            summary["frames"].append({"frame": fid, **res.figures()})
            bar.set_postfix(voxels=res.n_voxels)
        figs = summary["frames"]
        summary["n_frames"] = len(figs)
        summary["n_ok"] = sum(f["ok"] for f in figs)
        summary["wall_s"] = time.perf_counter() - t0
        (tmp / "figures.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(f"{args.out}: carved {summary['n_ok']}/{summary['n_frames']} frame(s) "
          f"in {summary['wall_s']:.1f} s")
    for f in figs:
        if not f["ok"]:
            print(f"  frame {f['frame']}: {f['message']}")
    return 0 if summary["n_ok"] == summary["n_frames"] else 1
