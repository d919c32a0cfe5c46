"""Benchmark: register on segment's output for synth poses (time, accuracy, joint errors).

For every pose asked for (default: synth's open poses and hands_on_hips), the
default subject is posed at a few headings, voxelized (``synth.voxelize_body``),
segmented (``segment.segment_grid``) and registered. Prints per run: segments,
candidates, register milliseconds (median of repeats) beside the baseline
measured in the same run (the same enumeration without branch and bound:
``prune_log10_ratio`` and ``prune_part_slack`` set huge), whether every chain
got its right part, label accuracy against synth's truth, left/right
confidence, and the joint errors (median / worst, mm). Then totals.

    python benchmarks/bench_register.py [--voxel 0.03] [--poses t_pose,walk] [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

import carve
import register
import segment
import synth
from capture import PARTS


def _time(fn, repeats):
    out, ts = None, []
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return out, statistics.median(ts)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--voxel", type=float, default=0.03)
    default = sorted(p for p, c in synth.POSE_CLASS.items() if c == "open") + ["hands_on_hips"]
    ap.add_argument("--poses", default=",".join(default))
    ap.add_argument("--headings", default="0,130")
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args(argv)
    brute = register.RegisterParams(prune_log10_ratio=300.0, prune_part_slack=1e9)
    subj = synth.default_subject()
    all_err, ok_err, times, base_times, n_ok, n_runs = [], [], [], [], 0, 0
    print(f"voxel {a.voxel} m; register ms = median of {a.repeats}; baseline = no branch and bound")
    print(f"{'pose':14s} {'hdg':>4s} {'segs':>4s} {'cands':>5s} {'reg ms':>7s} {'base ms':>8s} "
          f"{'parts':>5s} {'label acc':>9s} {'L/R':>4s} {'joint med/worst mm':>19s}  missing")
    for pose in a.poses.split(","):
        for h in (float(x) for x in a.headings.split(",")):
            body = synth.pose_body(subj, pose, (0.2, -0.1, 0.0), h)
            origin, occ, lab = synth.voxelize_body(body, a.voxel)
            seg = segment.segment_grid(carve.VoxelGrid(origin, a.voxel, occ))
            tl = lab[tuple(seg.node_index.T)].astype(np.int64)
            reg, t_reg = _time(lambda seg=seg: register.register(seg), a.repeats)
            base, t_base = _time(lambda seg=seg: register.register(seg, params=brute), 1)
            used = reg.info.get("split_segmentation", seg)  # chains cut at T-junctions
            owners = [int(np.argmax(np.bincount(tl[s.nodes], minlength=7))) for s in used.segments]
            parts_ok = reg.ok and all(
                {PARTS[owners[s] - 1] for s in t["segments"]} == {name}
                for name, t in reg.best.terms["parts"].items()) and not reg.missing_parts
            acc = float(np.mean(reg.labels == tl))
            errs = [1000 * np.linalg.norm(reg.joints_world[j] - body.joints_world[j])
                    for j in reg.joints_world]
            same = base.best is not None and reg.best is not None and \
                base.best.assignment == reg.best.assignment
            n_runs += 1
            n_ok += parts_ok
            times.append(t_reg)
            base_times.append(t_base)
            if synth.POSE_CLASS.get(pose) == "open":
                all_err += errs
                if parts_ok:
                    ok_err += errs
            jm = f"{np.median(errs):.0f}/{np.max(errs):.0f}" if errs else "-"
            print(f"{pose:14s} {h:4.0f} {len(seg.segments):4d} {len(reg.candidates):5d} "
                  f"{1000 * t_reg:7.1f} {1000 * t_base:8.1f} {'ok' if parts_ok else 'WRONG':>5s} "
                  f"{acc:9.3f} {'yes' if reg.left_right_confident else 'no':>4s} {jm:>19s}  "
                  f"{','.join(reg.missing_parts)}{'' if same else '  (baseline differs)'}")
    print(f"\nall parts right: {n_ok}/{n_runs}; register median {1000 * statistics.median(times):.1f} ms, "
          f"max {1000 * max(times):.1f} ms; baseline median {1000 * statistics.median(base_times):.1f} ms")
    if all_err:
        print(f"joint error on open poses: median {np.median(all_err):.0f} mm, worst {np.max(all_err):.0f} mm "
              f"({len(all_err)} joints; 2 voxels = {2000 * a.voxel:.0f} mm)")
    if ok_err:
        print(f"  of which on runs with every part right: median {np.median(ok_err):.0f} mm, "
              f"worst {np.max(ok_err):.0f} mm, {np.mean(np.array(ok_err) < 2000 * a.voxel):.0%} "
              f"within 2 voxels ({len(ok_err)} joints)")


if __name__ == "__main__":
    main()
