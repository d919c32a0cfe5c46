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

``--junctions`` instead measures the junction label refinement
(``RegisterParams.junction_region_ratio``) on and off in the same run: open
poses (t_pose, a_pose, star, walk, run, reach_up) and contact poses
(hands_on_hips, hand_on_head, hand_on_knee) x the default subject and
``random_subject(1, 2)`` x headings 30 and 200 deg at 2 cm, both on
``synth.voxelize_body`` grids and on carves of synth renders (8 cameras,
320x240, whiskers pruned as the pipeline does); per pose class it prints the
registrations right (``eigenbody.scoring.registration_correct``), label
accuracy on those and on all frames, the joint error median, and register's
time. ``--figure PATH`` also draws one carve before/after.

    python benchmarks/bench_register.py --junctions [--figure docs/register/junction_refine.png]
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


JUNCTION_POSES = ("t_pose", "a_pose", "star", "walk", "run", "reach_up",
                  "hands_on_hips", "hand_on_head", "hand_on_knee")


def _junction_frames(source: str, subjects, headings):
    """Yield (pose, subject index, heading, grid, segmentation, pruned, truth labels, truth joints)."""
    from eigenbody.pipeline import default_config, prune_spurs

    min_nb = default_config()["pipeline"].min_voxel_neighbours
    for pose in JUNCTION_POSES:
        for si, subj in enumerate(subjects):
            for h in headings:
                body = synth.pose_body(subj, pose, (0.1, -0.1, 0.0), h)
                pruned = None
                if source == "voxelized":
                    origin, occ, _lab = synth.voxelize_body(body, 0.02)
                    grid = seg_grid = carve.VoxelGrid(origin, 0.02, occ)
                else:
                    cap = synth.synthesize(pose=pose, subject=subj, rig=synth.ring_rig(8, 320, 240),
                                           frames=1, heading_deg=h, position_m=(0.1, -0.1, 0.0))
                    fr = next(iter(cap.frames()))
                    grid = carve.carve_frame(cap.rig, fr.silhouettes,
                                             carve.CarveParams(voxel_size_m=0.02)).grid
                    kept = prune_spurs(grid.occupancy, min_nb)
                    pruned = grid.occupancy & ~kept
                    seg_grid = carve.VoxelGrid(grid.origin_m, grid.voxel_size_m, kept)
                seg = segment.segment_grid(seg_grid)
                truth = body.label_points(grid.occupied_centers())
                yield pose, si, h, grid, seg, pruned, truth, dict(body.joints_world)


def _draw_before_after(path, grid, labels_off, labels_on, truth, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = grid.occupied_centers()
    colours = np.array([[0.8, 0.8, 0.8], [0.55, 0.55, 0.55], [0.95, 0.75, 0.1], [0.2, 0.45, 0.9],
                        [0.1, 0.75, 0.85], [0.85, 0.25, 0.2], [0.6, 0.3, 0.75]])
    fig, axes = plt.subplots(1, 2, figsize=(10, 6.5))
    # project onto the plane of the body's two widest principal axes (front view)
    c = pts - pts.mean(axis=0)
    _, _, vt = np.linalg.svd(c[:: max(1, len(c) // 5000)], full_matrices=False)
    up = np.array([0.0, 0.0, 1.0])
    side = np.cross(up, vt[2] if abs(vt[2] @ up) < 0.9 else vt[1])
    side /= np.linalg.norm(side)
    depth = np.cross(side, up)
    order = np.argsort(c @ depth)[::-1]  # far first, near drawn on top
    for ax, lab, name in ((axes[0], labels_off, "fill only (before)"),
                          (axes[1], labels_on, "junction refinement (after)")):
        o = order
        col = colours[lab[o]].copy()
        wrong = lab[o] != truth[o]
        col[wrong] = (0.0, 0.0, 0.0)
        ax.scatter(c[o] @ side, c[o] @ up, c=col, s=7, marker="s", linewidths=0)
        ax.set_title(f"{name}: accuracy {np.mean(lab == truth):.3f}\n(black = label differs from synth truth)",
                     fontsize=9)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def junctions(figure: str | None = None) -> None:
    from eigenbody import scoring
    from eigenbody.pipeline import labels_of_grid

    off = register.RegisterParams(junction_region_ratio=0.0)
    on = register.RegisterParams()
    subjects = (synth.default_subject(), synth.random_subject(1), synth.random_subject(2))
    print("junction refinement: off (fill only) -> on (default parameters); 2 cm voxels")
    print(f"{'source':10s} {'class':8s} {'frames':>6s} {'right':>7s} {'acc on right':>15s} "
          f"{'acc all':>15s} {'joint med mm':>12s} {'reg ms off/on':>13s}")
    drawn = False
    for source in ("voxelized", "carved"):
        rows: dict = {}
        for pose, si, h, grid, seg, pruned, truth, tj in _junction_frames(source, subjects, (30.0, 200.0)):
            cls = synth.POSE_CLASS[pose]
            r = rows.setdefault(cls, {"n": 0, "fail": 0, "right": [0, 0], "acc_r": ([], []),
                                      "acc": ([], []), "j": [], "t": ([], [])})
            r["n"] += 1
            if not seg.ok:
                r["fail"] += 1
                r["acc"][0].append(0.0)
                r["acc"][1].append(0.0)
                continue
            labs = []
            for k, prm in enumerate((off, on)):
                reg, t = _time(lambda prm=prm, seg=seg: register.register(seg, params=prm), 1)
                _, lab = labels_of_grid(grid, seg, reg, pruned)
                labs.append(lab)
                acc = scoring.label_accuracy(lab, truth)
                right = scoring.registration_correct(lab, truth, reg.ok)
                r["right"][k] += right
                r["acc"][k].append(acc)
                r["t"][k].append(t)
                if k == 0:
                    right0 = right
                if right0:
                    r["acc_r"][k].append(acc)
                    if k == 1:
                        r["j"] += list(scoring.joint_errors_mm(reg.joints_world, tj)[0].values())
            if figure and not drawn and source == "carved" and pose == "t_pose" and si == 1 and right0:
                _draw_before_after(figure, grid, labs[0], labs[1], truth,
                                   f"carve of a synth render (8 cameras 320x240, 2 cm): {pose}, "
                                   f"random_subject(1), heading {h:.0f} deg")
                drawn = True
        for cls, r in rows.items():
            def fmt(pair):
                return (f"{np.mean(pair[0]):.3f}->{np.mean(pair[1]):.3f}" if pair[0] else "-")
            print(f"{source:10s} {cls:8s} {r['n']:6d} {r['right'][0]:3d}->{r['right'][1]:<3d} "
                  f"{fmt(r['acc_r']):>15s} {fmt(r['acc']):>15s} "
                  f"{np.median(r['j']) if r['j'] else float('nan'):12.0f} "
                  f"{1000 * np.median(r['t'][0]):6.0f}/{1000 * np.median(r['t'][1]):<6.0f}"
                  + (f"  ({r['fail']} not segmented)" if r["fail"] else ""))
    print("acc on right = mean label accuracy on the frames registered right without the refinement;"
          " joint errors are the same either way (the refinement moves labels only)")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--junctions", action="store_true",
                    help="measure the junction label refinement on and off (see the module docstring)")
    ap.add_argument("--figure", default=None, help="with --junctions: before/after PNG of one carve")
    ap.add_argument("--voxel", type=float, default=0.03)
    default = sorted(p for p, c in synth.POSE_CLASS.items() if c == "open") + ["hands_on_hips"]
    ap.add_argument("--poses", default=",".join(default))
    ap.add_argument("--headings", default="0,130")
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args(argv)
    if a.junctions:
        junctions(a.figure)
        return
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
