"""``eigenbody import SRC --out CAPTURE``: a calibrated image/video folder to a capture folder."""

from __future__ import annotations

import argparse

NAME = "import"
HELP = "convert a folder of images/videos with a calibration into a canonical capture folder"
DESCRIPTION = (
    "Read a calibration (COLMAP, EasyMocap intri/extri.yml, per-camera OpenCV config.xml, "
    "Middlebury _par.txt, 3x4 .pa projection matrices, THU CalibParams*.txt; detected "
    "automatically), find each camera's images, video, background plate or masks, extract "
    "the silhouettes and write the canonical capture folder (atomically). Known datasets "
    "(capture.DATASET_RECIPES) are recognised and need no options. Silhouette defaults come "
    "from capture.SilhouetteParams (or the dataset's recipe); see docs/real-data.md."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from capture import DATASET_RECIPES, SILHOUETTE_METHODS
    from capture.formats import FORMATS, UNITS_TO_M

    p.add_argument("src", help="folder of images and/or videos with a calibration (never modified)")
    p.add_argument("--out", required=True, help="capture folder to write (atomically)")
    p.add_argument("--frames", default=None,
                   help="source frames: 'all', an index, a list '0,5,9' or 'start:stop:step' "
                        "(default: the recipe's, else all)")
    p.add_argument("--silhouette-method", choices=SILHOUETTE_METHODS, default=None,
                   help="silhouette method (default: the recipe's; 'mask' where masks are given)")
    p.add_argument("--silhouette-param", action="append", default=[], metavar="NAME=VALUE",
                   help="override one capture.SilhouetteParams field, e.g. diff_threshold=30 "
                        "(repeatable)")
    p.add_argument("--recipe", default="auto", choices=["auto", "none", *DATASET_RECIPES],
                   help="dataset recipe (default: detected from the folder's files)")
    p.add_argument("--calibration", default=None,
                   help="calibration file or folder (default: the recipe's, else detected in SRC)")
    p.add_argument("--calibration-format", choices=sorted(FORMATS), default=None,
                   help="calibration format (default: detected)")
    p.add_argument("--units", choices=[*sorted(UNITS_TO_M), "infer"], default=None,
                   help="length unit of the calibration, or 'infer' from the camera distances "
                        "(default: the format's or the recipe's)")
    p.add_argument("--scale-to-m", type=float, default=None,
                   help="metres per calibration unit (instead of --units)")
    p.add_argument("--up", default=None,
                   help="up axis of the calibration's world: +x -x +y -y +z -z or 'infer'")
    p.add_argument("--ignore-distortion", action="store_true",
                   help="drop lens distortion coefficients")
    p.add_argument("--no-images", action="store_true", help="do not copy colour images")
    p.add_argument("--preview", default=None, metavar="PNG",
                   help="also write a contact sheet of the first frame: each camera's image with "
                        "its silhouette outlined (default: CAPTURE/../<name>-preview.png; 'none' "
                        "to skip)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output folder")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _param_overrides(items: list[str]) -> dict:
    import json
    from dataclasses import fields

    from capture import EigenbodyError, SilhouetteParams

    known = {f.name: f for f in fields(SilhouetteParams)}
    out = {}
    for item in items:
        name, eq, value = item.partition("=")
        name = name.strip()
        if not eq or name not in known:
            raise EigenbodyError(
                f"--silhouette-param: expected NAME=VALUE with NAME one of {', '.join(known)}, got {item!r}"
            )
        try:
            out[name] = json.loads(value)
        except json.JSONDecodeError:
            out[name] = value
    return out


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from capture import EigenbodyError, open_image_folder, write_capture
    from capture.formats import read_calibration

    opts = {}
    if args.units is not None:
        opts["units"] = args.units
    if args.scale_to_m is not None:
        opts["scale_to_m"] = args.scale_to_m
    if args.up is not None:
        opts["up"] = args.up
    if args.ignore_distortion:
        opts["ignore_distortion"] = True
    silhouette = _param_overrides(args.silhouette_param)
    if args.silhouette_method:
        silhouette["method"] = args.silhouette_method
    recipe = None if args.recipe == "none" else args.recipe
    calibration = args.calibration
    if args.calibration_format is not None:
        if calibration is None:
            raise EigenbodyError("--calibration-format needs --calibration FILE")
        calibration = read_calibration(calibration, args.calibration_format, **opts)
    cap = open_image_folder(
        args.src, calibration=calibration, recipe=recipe, silhouette=silhouette or None,
        frames=args.frames, calibration_options=opts, with_images=not args.no_images,
    )
    meta = cap.metadata
    cal = meta["calibration"]
    print(f"{args.src}: {len(cap.rig)} cameras ({cal['format']}, {cal['units_how']}, "
          f"up {cal['up_how']}), {len(cap)} frame(s), silhouettes by "
          f"{meta['silhouette_params']['method']}"
          + (f", recipe {meta['provenance']['recipe']}" if meta["provenance"]["recipe"] else ""))

    def progress(it):
        return it if args.no_progress else tqdm(it, total=len(cap), desc="import", unit="frame")

    out = write_capture(args.out, cap, overwrite=args.overwrite, progress=progress)
    hint = meta.get("suggested_voxel_size_m")
    print(f"wrote {out}" + (f"; suggested carving voxel {hint} m (--voxel-size {hint})" if hint else ""))
    if (args.preview or "").lower() != "none":
        from pathlib import Path

        target = Path(args.preview) if args.preview else out.parent / f"{out.name}-preview.png"
        write_preview(target, cap.frame(0), cap.rig.names)
        print(f"wrote {target} (silhouettes of frame {cap.frame_ids[0]} outlined in green)")
    return 0


def write_preview(path, frame, names, max_cameras: int = 12, tile_width: int = 320) -> None:
    """A contact sheet PNG: per camera, its image (or mask) with the silhouette outlined.

    Parameters
    ----------
    path : path
        PNG to write (atomically).
    frame : capture.Frame
    names : list of str
        Camera names, in order; at most ``max_cameras`` are shown.
    """
    import os
    import tempfile
    from pathlib import Path

    import cv2
    import numpy as np

    tiles = []
    for name in list(names)[:max_cameras]:
        mask = np.asarray(frame.silhouettes[name], dtype=bool)
        img = frame.images.get(name)
        if img is None:
            img = np.where(mask[..., None], 160, 40).astype(np.uint8).repeat(3, axis=2)
        img = np.ascontiguousarray(img[..., :3]).copy()
        contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL,
                                       cv2.CHAIN_APPROX_NONE)
        thick = max(1, round(img.shape[1] / tile_width))
        cv2.drawContours(img, contours, -1, (0, 255, 0), thick)
        scale = tile_width / img.shape[1]
        img = cv2.resize(img, (tile_width, max(1, round(img.shape[0] * scale))),
                         interpolation=cv2.INTER_AREA)
        cv2.putText(img, name, (6, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 2)
        tiles.append(img)
    cols = min(4, len(tiles))
    th = max(t.shape[0] for t in tiles)
    tiles = [np.pad(t, ((0, th - t.shape[0]), (0, 0), (0, 0))) for t in tiles]
    tiles += [np.zeros_like(tiles[0])] * (-len(tiles) % cols)
    rows = [np.hstack(tiles[i : i + cols]) for i in range(0, len(tiles), cols)]
    sheet = np.vstack(rows)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".png", dir=path.parent)
    os.close(fd)
    try:
        if not cv2.imwrite(tmp, sheet):
            raise OSError(f"{path}: could not write the preview")
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
