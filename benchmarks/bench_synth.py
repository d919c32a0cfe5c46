"""Benchmark: synth render time per view and per frame (pyrender on OSMesa, CPU).

8 ring cameras around the default adult in the ``walk`` pose, at 640x480 and
1280x960. For each size it times, per frame (all 8 views) and per view:

- ``baseline``: pyrender's plain usage - a new ``OffscreenRenderer`` for every
  view (created, rendered, deleted), the scene rebuilt with ``Mesh.from_trimesh``;
- ``synth.render``: silhouettes + part-label images (one segmentation pass a
  view, the renderer reused per image size);
- ``synth.render(labels=False)``: silhouettes only (depth pass);
- ``synth.render`` with lens distortion (2x supersampled virtual view + remap);
- ``synthesize``: a whole frame (posing, rendering, truth).

Prints the median and the best of ``--repeats`` runs (after one warm-up); on a
shared machine the best is the steadier figure.

    PYOPENGL_PLATFORM=osmesa python benchmarks/bench_synth.py [--repeats 5] [--sizes 640x480 1280x960]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

import numpy as np

import synth


def _times_s(fn, repeats: int) -> tuple[float, float]:
    """(median, best) seconds over ``repeats`` calls after one warm-up call."""
    fn()  # warm-up (renderer creation, shader compilation, map caches)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), min(times)


def baseline_render(body, rig):
    """Plain pyrender: a fresh renderer and trimesh-built meshes for every view."""
    import pyrender
    import trimesh

    out = {}
    for cam in rig:
        scene = pyrender.Scene(bg_color=[0, 0, 0, 0])
        for s in body.solids:
            v, f = s.mesh(n_around=synth.DEFAULTS.mesh_segments)
            scene.add(pyrender.Mesh.from_trimesh(trimesh.Trimesh(v, f, process=False)))
        K = cam.K
        scene.add(pyrender.IntrinsicsCamera(K[0, 0], K[1, 1], K[0, 2] + 0.5, K[1, 2] + 0.5),
                  pose=cam.world_from_camera @ np.diag([1.0, -1.0, -1.0, 1.0]))
        r = pyrender.OffscreenRenderer(cam.width, cam.height)
        depth = r.render(scene, flags=pyrender.RenderFlags.DEPTH_ONLY)
        r.delete()
        out[cam.name] = depth > 0
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--sizes", nargs="+", default=["640x480", "1280x960"])
    ap.add_argument("--cameras", type=int, default=8)
    args = ap.parse_args(argv)

    body = synth.pose_body(synth.default_subject(), "walk")
    print(f"synth render benchmark: {args.cameras} cameras, pose 'walk', median of {args.repeats} "
          f"(after a warm-up), PYOPENGL_PLATFORM={os.environ['PYOPENGL_PLATFORM']}")
    print(f"{'size':>10s}  {'method':<34s} {'ms/frame':>9s} {'ms/view':>8s} {'best ms/view':>12s} "
          f"{'vs baseline':>11s}")
    for size in args.sizes:
        w, h = (int(v) for v in size.lower().split("x"))
        rig = synth.ring_rig(args.cameras, w, h)
        rig_d = synth.ring_rig(args.cameras, w, h, dist=(-0.2, 0.05, 0.0, 0.0, 0.0))
        sil_ref = baseline_render(body, rig)
        sil, _ = synth.render(body, rig)
        agree = np.mean([(sil[n] == sil_ref[n]).mean() for n in rig.names])
        rows = [
            ("baseline (new renderer per view)", lambda rig=rig: baseline_render(body, rig)),
            ("synth.render (silhouette+labels)", lambda rig=rig: synth.render(body, rig)),
            ("synth.render(labels=False)", lambda rig=rig: synth.render(body, rig, labels=False)),
            ("synth.render, distorted lens", lambda rig=rig_d: synth.render(body, rig)),
            ("synthesize (pose+render+truth)",
             lambda rig=rig: synth.synthesize("walk", rig=rig, label_arrays=True)),
        ]
        base = None
        for name, fn in rows:
            t, best = _times_s(fn, args.repeats)
            base = base or t
            print(f"{size:>10s}  {name:<34s} {1e3 * t:9.1f} {1e3 * t / args.cameras:8.1f} "
                  f"{1e3 * best / args.cameras:12.1f} {base / t:10.2f}x")
        print(f"{size:>10s}  (silhouettes of baseline and synth.render agree on {100 * agree:.3f} % of pixels)")
    from synth._body import _fit_contacts_cached

    def fit():
        _fit_contacts_cached.cache_clear()  # time the fit itself, not the memo
        return synth.pose_body(synth.default_subject(), "hands_on_hips")

    near = body.bounds()
    pts = np.random.default_rng(0).uniform(near[0] - 0.05, near[1] + 0.05, (100_000, 3))
    for name, fn in (("pose_body, open pose", lambda: synth.pose_body(synth.default_subject(), "walk")),
                     ("pose_body, contact pose (fit)", fit),
                     ("voxelize_body at 1 cm", lambda: synth.voxelize_body(body, 0.01)),
                     ("label_points, 100k points in box", lambda: body.label_points(pts))):
        t, best = _times_s(fn, args.repeats)
        print(f"{'':>10s}  {name:<34s} {1e3 * t:9.1f} ms (best {1e3 * best:.1f} ms)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
