"""``eigenbody run CAPTURE --out DIR``: the whole pipeline on a capture folder."""

from __future__ import annotations

import argparse
import os

NAME = "run"
HELP = "carve, segment and register every frame of a capture into a results folder"
DESCRIPTION = (
    "Run carve -> segment -> register on every frame of a capture folder. Writes per frame "
    "the labels (.npz), joints and skeleton (JSON), a mesh (PLY), pictures, the registration "
    "report and a summary; and for the sequence a TRC of the joints and summary.json with "
    "timings per stage. Every stage parameter is an option below (defaults from the stage's "
    "parameters dataclass) or a key of a --config file."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from eigenbody.config import add_config_arguments

    p.add_argument("capture", nargs="?", help="canonical capture folder (see docs/capture-format.md)")
    p.add_argument("--out", help="results folder (written atomically)")
    p.add_argument("--frames", default=None,
                   help="frames to run: comma-separated frame ids, or a slice of positions START:STOP")
    p.add_argument("--workers", type=int, default=None,
                   help="processes running frames in parallel (default: the number of CPU cores)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing results folder")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_config_arguments(p)


def select_frames(frame_ids, spec: str | None) -> list[str] | None:
    """Frame ids from ``--frames`` (ids ``a,b,c`` or a positional slice ``START:STOP``)."""
    from capture import EigenbodyError

    if spec is None:
        return None
    spec = spec.strip()
    if ":" in spec and "," not in spec:
        a, _, b = spec.partition(":")
        try:
            sl = slice(int(a) if a else None, int(b) if b else None)
        except ValueError:
            raise EigenbodyError(f"--frames: expected START:STOP with integers, got {spec!r}") from None
        out = list(frame_ids)[sl]
    else:
        out = [f.strip() for f in spec.split(",") if f.strip()]
    if not out:
        raise EigenbodyError(f"--frames: {spec!r} selects no frame")
    return out


def run(args: argparse.Namespace) -> int:
    from capture import EigenbodyError, read_capture
    from eigenbody.config import config_from_args, dump_config
    from eigenbody.pipeline import run_capture

    config = config_from_args(args)
    if args.print_config:
        print(dump_config(config), end="")
        return 0
    if not args.capture:
        raise EigenbodyError("run: the capture folder argument is required (eigenbody run CAPTURE --out DIR)")
    if not args.out:
        raise EigenbodyError("run: --out DIR is required")
    cap = read_capture(args.capture)
    frames = select_frames(cap.frame_ids, args.frames)
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    s = run_capture(cap, args.out, config, workers=workers, frames=frames,
                    progress=not args.no_progress, overwrite=args.overwrite)
    print(f"{args.out}: {s['n_registered']}/{s['n_frames']} frames registered in {s['wall_s']:.1f} s")
    for stage, ids in s["stopped_at"].items():
        if ids:
            word = "failed with an error" if stage == "error" else f"stopped at {stage}"
            print(f"  {len(ids)} frame(s) {word}: {', '.join(ids[:10])}{' ...' if len(ids) > 10 else ''}")
    for f in s["frames"]:
        if not f["ok"]:
            print(f"  frame {f['frame']}: {f['message']}")
            break
    if "score" in s:
        sc = s["score"]
        print(f"  against the capture's truth: label accuracy {100 * sc['label_accuracy_strict']:.1f} % "
              f"strict, {100 * sc['label_accuracy_mirror_invariant']:.1f} % mirror-invariant; "
              f"registration correct {100 * sc['registration_correct_strict']:.0f} % / "
              f"{100 * sc['registration_correct_mirror_invariant']:.0f} %")
    return 1 if s["stopped_at"].get("error") else 0
