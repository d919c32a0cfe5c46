"""Benchmark: dense numpy reference vs coarse-to-fine (octree) carving.

8 cameras at 640x480 (half of them with lens distortion) around an ellipsoid
mannequin whose silhouettes are ray-cast exactly; grids of 64^3, 128^3 and
256^3 voxels over the same 2 m cube. Prints, per grid, milliseconds per frame
(median of repeats), voxels per second, peak traced memory and whether both
methods give identical occupancy; also the full ``carve_frame`` (bounds given,
clean-up and reprojection IoU included).

    python benchmarks/bench_carve.py [--repeats 7] [--sizes 64 128 256] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
import tracemalloc
from functools import partial

import numpy as np

from capture import Camera, Rig
from carve import CarveParams, carve_dense, carve_frame, carve_octree, grid_for_bounds

BOUNDS = (np.array([-1.0, -1.0, -1.0]), np.array([1.0, 1.0, 1.0]))
MANNEQUIN = (  # (centre, semi-axes) in metres: one connected body
    ((0.0, 0.0, 0.10), (0.17, 0.11, 0.32)),  # trunk
    ((0.0, 0.0, 0.52), (0.10, 0.10, 0.12)),  # head
    ((0.38, 0.0, 0.25), (0.26, 0.05, 0.05)),  # right arm, horizontal
    ((-0.20, 0.0, 0.02), (0.05, 0.05, 0.26)),  # left arm, down
    ((-0.09, 0.0, -0.45), (0.07, 0.07, 0.42)),  # legs
    ((0.09, 0.0, -0.45), (0.07, 0.07, 0.42)),
)


def make_scene():
    """8 cameras on two rings (3 m away), 640x480, f = 550 px; every other one distorts."""
    cams = []
    for i in range(8):
        a = 2 * np.pi * i / 8
        centre = np.array([3.0 * np.cos(a), 3.0 * np.sin(a), 1.2 if i % 2 else -0.4])
        z = -centre / np.linalg.norm(centre)
        x = np.cross(z, [0, 0, 1.0])
        x /= np.linalg.norm(x)
        R = np.stack([x, np.cross(z, x), z])
        dist = (-0.15, 0.04, 0.001, -0.001, 0.0) if i % 2 else ()
        cams.append(Camera(f"cam{i}", [[550, 0, 319.5], [0, 550, 239.5], [0, 0, 1]], dist,
                           640, 480, R, -R @ centre))
    rig = Rig(tuple(cams))
    sils = {}
    for cam in rig:
        vv, uu = np.mgrid[0:480, 0:640]
        o, d = cam.backproject(np.stack([uu.ravel(), vv.ravel()], 1).astype(float))
        m = np.zeros(o.shape[0], bool)
        for c, ax in MANNEQUIN:
            oo, dd = (o - c) / ax, d / np.asarray(ax)
            a_, b_ = (dd * dd).sum(1), 2 * (oo * dd).sum(1)
            disc = b_ * b_ - 4 * a_ * ((oo * oo).sum(1) - 1)
            m |= (disc >= 0) & (-b_ + np.sqrt(np.maximum(disc, 0)) > 0)
        sils[cam.name] = m.reshape(480, 640)
    return rig, sils


def timed(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def peak_mb(fn):
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[64, 128, 256])
    ap.add_argument("--repeats", type=int, default=7, help="octree runs per size (median)")
    ap.add_argument("--dense-repeats", type=int, default=1, help="dense runs per size (median)")
    ap.add_argument("--json", default=None, help="also write the figures to this file")
    args = ap.parse_args(argv)

    t = time.perf_counter()
    rig, sils = make_scene()
    print(f"scene: {len(rig)} cameras 640x480 ({sum(c.has_distortion for c in rig)} with distortion), "
          f"silhouettes ray-cast in {time.perf_counter() - t:.1f} s")
    params = CarveParams()
    rows = []
    first = True
    for n in args.sizes:
        size = float(BOUNDS[1][0] - BOUNDS[0][0]) / n
        origin, shape = grid_for_bounds(BOUNDS, size)
        assert shape == (n, n, n), shape
        if first:  # the per-calibration lens bound is cached after the first call
            t = time.perf_counter()
            carve_octree(rig, sils, origin, size, shape, params)
            print(f"first octree call (fills the per-camera lens cache): "
                  f"{(time.perf_counter() - t) * 1e3:.0f} ms")
            first = False
        octree = partial(carve_octree, rig, sils, origin, size, shape, params)
        dense = partial(carve_dense, rig, sils, origin, size, shape, params)
        frame = partial(carve_frame, rig, sils, CarveParams(voxel_size_m=size), BOUNDS)
        t_oct, occ_oct = timed(octree, args.repeats)
        t_den, occ_den = timed(dense, args.dense_repeats)
        t_frame, res = timed(frame, max(1, args.repeats // 2))
        mem_oct = peak_mb(octree)
        mem_den = peak_mb(dense)
        row = {
            "grid": n,
            "voxel_size_m": size,
            "octree_ms": t_oct * 1e3,
            "dense_ms": t_den * 1e3,
            "speedup": t_den / t_oct,
            "octree_voxels_per_s": n**3 / t_oct,
            "dense_voxels_per_s": n**3 / t_den,
            "octree_peak_mb": mem_oct,
            "dense_peak_mb": mem_den,
            "identical": bool(np.array_equal(occ_oct, occ_den)),
            "occupied": int(occ_oct.sum()),
            "carve_frame_ms": t_frame * 1e3,
            "carve_frame_steps_ms": {k: v * 1e3 for k, v in res.timings_s.items()},
        }
        rows.append(row)
        print(f"{n:>4}^3  octree {row['octree_ms']:8.1f} ms ({row['octree_voxels_per_s'] / 1e6:7.1f} Mvox/s, "
              f"peak {mem_oct:6.1f} MB) | dense {row['dense_ms']:8.1f} ms "
              f"({row['dense_voxels_per_s'] / 1e6:5.2f} Mvox/s, peak {mem_den:6.1f} MB) | "
              f"x{row['speedup']:5.1f} | identical={row['identical']} ({row['occupied']} voxels) | "
              f"carve_frame {row['carve_frame_ms']:.0f} ms "
              f"({', '.join(f'{k} {v:.0f}' for k, v in row['carve_frame_steps_ms'].items())})",
              flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)
    return 0 if all(r["identical"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
