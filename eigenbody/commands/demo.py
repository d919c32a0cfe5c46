"""``eigenbody demo``: a synthetic contact pose through the whole pipeline, scored."""

from __future__ import annotations

import argparse

NAME = "demo"
HELP = "synthesise a rig and a contact pose, run the pipeline, print the scores, write pictures"
DESCRIPTION = (
    "Render a mannequin in a self-contact pose (hands on hips) from a ring of 8 cameras, carve, "
    "segment and register it, score the result against the exact truth, and write the capture, "
    "the results folder and two pictures (labelled voxels from three sides; the skeleton on two "
    "camera views) into --out."
)

#: The demo's scene (what it shows, not a parameter of any stage).
DEMO_POSE = "hands_on_hips"
DEMO_CAMERAS = 8
DEMO_SIZE = (480, 360)
DEMO_HEADING_DEG = 25.0


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="demo-output", help="output folder (default: demo-output)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output folder")
    p.add_argument("--pose", default=DEMO_POSE, help=f"library pose to show (default: {DEMO_POSE})")


def run(args: argparse.Namespace) -> int:
    import shutil
    import time

    import synth
    from capture import EigenbodyError, atomic_output_dir, read_capture, write_capture
    from eigenbody.config import default_config
    from eigenbody.pipeline import run_capture

    if args.pose not in synth.POSES:
        raise EigenbodyError(f"--pose: unknown pose {args.pose!r}; synth has {', '.join(synth.POSES)}")
    config = default_config()
    with atomic_output_dir(args.out, overwrite=args.overwrite) as tmp:
        t0 = time.perf_counter()
        rig = synth.ring_rig(n_cameras=DEMO_CAMERAS, width=DEMO_SIZE[0], height=DEMO_SIZE[1])
        cap = synth.synthesize(pose=args.pose, subject=synth.default_subject(), rig=rig, frames=1,
                               seed=0, heading_deg=DEMO_HEADING_DEG)
        t_synth = time.perf_counter() - t0
        write_capture(tmp / "capture", cap)
        run = run_capture(read_capture(tmp / "capture"), tmp / "results", config, workers=1,
                          progress=False)
        fdir = tmp / "results" / "frames" / cap.frame_ids[0]
        pictures = []
        for src, dst in (("labels.png", "demo_labels.png"), ("skeleton_cameras.png", "demo_skeleton.png"),
                         ("eigenspace.png", "demo_eigenspace.png")):
            if (fdir / src).is_file():
                shutil.copyfile(fdir / src, tmp / dst)
                pictures.append(dst)
    f = run["frames"][0]
    print(f"eigenbody demo: pose {args.pose!r} ({synth.POSE_CLASS[args.pose]}), {len(rig)} cameras "
          f"{DEMO_SIZE[0]}x{DEMO_SIZE[1]}, voxels of {config['carve'].voxel_size_m * 100:.0f} cm")
    if "carve" in f:
        print(f"  carve:    {f['carve']['n_voxels']} voxels, {f['carve']['volume_m3'] * 1000:.1f} litres")
    if "segment" in f:
        print(f"  segment:  {f['segment']['n_segments']} chains, types {f['segment']['segment_types']}")
    print(f"  register: {'ok' if f['ok'] else 'FAILED'}: {f['message']}")
    t = f["timings_s"]
    print(f"  time:     synth {t_synth:.1f} s, "
          + ", ".join(f"{k} {v:.2f} s" for k, v in t.items()))
    sc = f.get("score")
    if sc:
        for tag, key in (("strict", "strict"), ("mirror-invariant", "mirror_invariant")):
            s = sc[key]
            med = s["joint_median_mm"]
            p90 = s["joint_p90_mm"]
            print(f"  score ({tag}): label accuracy {100 * s['label_accuracy']:.1f} %, "
                  f"registration {'correct' if s['registration_correct'] else 'NOT correct'}, "
                  f"joint error median {med if med is None else round(med)} mm, "
                  f"p90 {p90 if p90 is None else round(p90)} mm")
        iou = sc["mirror_invariant"]["part_iou"]
        print("  IoU per part: " + ", ".join(
            f"{k} {v:.2f}" if v is not None else f"{k} -" for k, v in iou.items()))
    print(f"  wrote {args.out}/: capture/, results/, " + ", ".join(pictures))
    return 0
