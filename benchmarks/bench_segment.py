"""Benchmark: the segment stage's graph and eigen solve against scipy eigsh and scikit-learn.

Bodies are ``synth`` mannequins (default subject, star pose) voxelised at the
voxel sizes that give about 20k, 60k and 200k voxels. Per size it prints:

* graph building (``segment.build_graph``, 26-connectivity) in ms;
* ``segment.laplacian_eigenmap`` (auto: LOBPCG + AMG with a coarse-level start
  above ``arpack_max_nodes``), its max residual ``||L y - lambda y||`` and the
  acceptance tolerance ``residual_tol * lambda_d``;
* scipy ``eigsh`` shift-invert on the same L (the ARPACK path), at ARPACK
  ``tol`` 1e-3 (loosest that still meets the tolerance; the residual is
  printed);
* scikit-learn ``SpectralEmbedding`` (precomputed affinity, ARPACK) on the
  same adjacency; it solves the normalised Laplacian, so its residual is the
  one of that problem, printed beside it;
* the speed-up of ours against both.

Then the whole segmentation (``segment_nodes``) of bodies at 2 cm voxels, with
its time split and the purity of each chain against synth's labels.

    python benchmarks/bench_segment.py            # 20k, 60k, 200k and the 2 cm bodies
    python benchmarks/bench_segment.py --quick    # 20k and 60k only, fewer poses
    python benchmarks/bench_segment.py --open-cases [--set contact_edge_ratio=0 merge_broken_chains=False]
    python benchmarks/bench_segment.py --no-baselines --sizes 20000
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
import scipy.sparse.linalg as sla

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

import synth
from segment import (
    SegmentParams,
    build_graph,
    eigen_residuals,
    laplacian,
    laplacian_eigenmap,
    segment_nodes,
)
from segment._eigen import blas_threads

VOXELS_AT_2CM = 7400  # about, for the default subject


def body_nodes(pose: str, voxel_size_m: float):
    body = synth.pose_body(synth.default_subject(), pose)
    origin, occ, lab = synth.voxelize_body(body, voxel_size_m)
    idx = np.argwhere(occ).astype(np.int64)
    return idx, origin + voxel_size_m * idx, lab[occ]


def timed(fn, *a, **kw):
    t = time.perf_counter()
    out = fn(*a, **kw)
    return out, time.perf_counter() - t


def bench_size(target: int, baselines: bool, d: int):
    vs = 0.02 * (VOXELS_AT_2CM / target) ** (1 / 3)
    idx, _, _ = body_nodes("star", vs)
    n = idx.shape[0]
    W, t_graph = timed(build_graph, idx, 26)
    p = SegmentParams(n_dims=d)
    (Y, lam, info), t_ours = timed(laplacian_eigenmap, W, d, p)
    L = laplacian(W)
    row = {"n": n, "voxel_m": vs, "graph_s": t_graph, "ours_s": t_ours, "ours_res": float(info["residuals"].max()),
           "tol_abs": float(info["tol_abs"]), "solver": info["solver"], "iters": info.get("iterations")}
    if baselines:
        with blas_threads(p):  # the same BLAS threads as ours
            row.update(_baselines(W, L, d, p))
    return row


def _baselines(W, L, d, p):
    n = W.shape[0]
    row = {}
    if True:
        sigma = -1e-3 * float(L.diagonal().max())
        (vals, vecs), t_arp = timed(sla.eigsh, L, k=d + 1, sigma=sigma, which="LM", tol=1e-3,
                                    v0=np.random.default_rng(0).standard_normal(n))
        order = np.argsort(vals)[1:]
        res = eigen_residuals(L, vecs[:, order], vals[order])
        row.update(eigsh_s=t_arp, eigsh_res=float(res.max()))
        from sklearn.manifold import SpectralEmbedding

        se = SpectralEmbedding(n_components=d, affinity="precomputed", eigen_solver="arpack", random_state=0)
        emb, t_sk = timed(se.fit_transform, W)
        deg = np.asarray(W.sum(axis=1)).ravel()
        dh = 1 / np.sqrt(deg)
        Lsym = (laplacian(W).multiply(dh[:, None]).multiply(dh[None, :])).tocsr()
        V = emb * np.sqrt(deg)[:, None]  # undo sklearn's D^-1/2 scaling
        V /= np.linalg.norm(V, axis=0)
        mu = np.sum(V * (Lsym @ V), axis=0)
        row.update(sklearn_s=t_sk, sklearn_res=float(np.linalg.norm(Lsym @ V - V * mu, axis=0).max()),
                   sklearn_tol=float(p.residual_tol * mu.max()))
    return row


def bench_bodies(poses, repeats: int):
    rows = []
    for pose in poses:
        idx, pts, lab = body_nodes(pose, 0.02)
        best = None
        for _ in range(repeats):
            seg, t = timed(segment_nodes, idx, pts)
            if best is None or t < best[1]:
                best = (seg, t)
        seg, t = best
        pur = []
        for s in seg.segments:
            c = np.bincount(lab[s.nodes], minlength=7)
            pur.append((int(np.argmax(c)), c.max() / c.sum()))
        rows.append((pose, idx.shape[0], t, seg.info["timings_s"], len(seg.segments), pur))
    return rows


PAPER_AS_WRITTEN = dict(  # the departures switched off (docs/segment.md)
    grow_on_graph=False, end_error_relative_threshold=0.0, end_trim_fraction=1e9, max_chain_spread=np.inf,
    min_segment_fraction=0.0, remainder_segments=False, start_norm_fraction=0.0, max_segments=12,
)
VARIANTS = {
    "paper": PAPER_AS_WRITTEN,
    "no_graph_frontier": dict(grow_on_graph=False),
    "absolute_end_test_only": dict(end_error_relative_threshold=0.0, end_trim_fraction=1e9),
    "no_1d_acceptance": dict(max_chain_spread=np.inf, min_segment_fraction=0.0, max_segments=12),
    "ours": {},
}


def _purities(seg, lab):
    out = []
    for s in seg.segments:
        c = np.bincount(lab[s.nodes], minlength=7)
        out.append((int(np.argmax(c)), c.max() / c.sum(), s.nodes.size))
    return out


def figures(folder: str) -> None:
    """The pictures of docs/segment.md, and the before/after table of each departure."""
    from segment import plot_eigenspace, plot_segments_3d

    os.makedirs(folder, exist_ok=True)
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests", "segment"))
    from conftest import paper_2d_example

    idx, lab2 = paper_2d_example()
    seg = segment_nodes(idx, idx.astype(float))
    plot_segments_3d(seg, os.path.join(folder, "2d_segments.png"), title="2-D example: segments and skeleton curves")
    plot_eigenspace(seg, os.path.join(folder, "2d_eigenspace.png"), dpi=60, title="2-D example: eigenspace by segment")
    print("2-D example:", seg.message)
    print("   ", " ".join(f"{lab}:{p:.3f}({m})" for lab, p, m in _purities(seg, lab2)))
    print("\nbefore/after per departure (label:purity(size) per chain; 1 trunk 2 head 3/4 arms 5/6 legs)")
    for pose in ("t_pose", "star", "hands_on_hips", "arms_at_sides"):
        idx, pts, lab = body_nodes(pose, 0.02)
        for name, kw in VARIANTS.items():
            if pose == "arms_at_sides" and name != "ours":
                continue
            seg = segment_nodes(idx, pts, SegmentParams(**kw))
            pur = _purities(seg, lab)
            print(f"{pose:>14} {name:>24}: {len(seg.segments):2d} segs  "
                  + " ".join(f"{lb}:{p:.2f}({m})" for lb, p, m in pur), flush=True)
            if (pose == "t_pose" and name != "no_1d_acceptance") or (pose == "hands_on_hips" and name == "ours"):
                plot_segments_3d(seg, os.path.join(folder, f"{pose}_{name}_3d.png"), dpi=60,
                                 title=f"{pose}, {name}: {len(seg.segments)} segments")
            if name == "ours" and pose == "t_pose":
                plot_eigenspace(seg, os.path.join(folder, f"{pose}_eigenspace.png"), dpi=60,
                                title=f"{pose}: eigenspace coloured by segment")
            if name == "ours" and pose != "star":
                plot_eigenspace(seg, os.path.join(folder, f"{pose}_eigenspace_truth.png"), labels=lab, dpi=60,
                                title=f"{pose}: eigenspace coloured by truth (1 trunk 2 head 3/4 arms 5/6 legs)")
        if pose == "arms_at_sides":
            big = max(seg.segments, key=lambda s: s.nodes.size)
            rest = segment_nodes(idx[big.nodes], pts[big.nodes])
            plot_eigenspace(rest, os.path.join(folder, "arms_at_sides_remainder_eigenspace_truth.png"), dpi=60,
                            labels=lab[big.nodes],
                            title="arms_at_sides: the remainder re-embedded (own eigenmap), truth colours")


THIN = dict(thin_part_radius_m=0.07)  # departure F at a fixed radius (the thin-mask study below)
OFF = dict(thin_part_radius_fraction=0.0)  # departure F off (it is on by default, radius from the body)


def contact_study(folder: str | None) -> None:
    """Every synth pose with the thin-part split off and on (the default; departure F); pictures into ``folder``."""
    import synth
    from segment import local_thin_mask, plot_segments_3d

    print("thin-part split (departure F): label:purity(size) per segment, off -> on; 2 cm voxelize_body")
    for pose in synth.POSES:
        idx, pts, lab = body_nodes(pose, 0.02)
        row = []
        for kw in (OFF, {}):
            seg, t = timed(segment_nodes, idx, pts, SegmentParams(**kw))
            row.append(f"{len(seg.segments)} segs {t:.2f} s: "
                       + " ".join(f"{lb}:{p:.2f}({m})" for lb, p, m in _purities(seg, lab)))
            if folder and not kw and pose in ("arms_at_sides", "walk"):
                plot_segments_3d(seg, os.path.join(folder, f"{pose}_thin_parts_3d.png"), dpi=80,
                                 views=((10, -90), (10, 0)), title=f"{pose}, thin parts on: {len(seg.segments)} segments")
            if folder and kw and pose == "arms_at_sides":
                plot_segments_3d(seg, os.path.join(folder, f"{pose}_ours_3d.png"), dpi=80,
                                 views=((10, -90), (10, 0)), title=f"{pose}, default: {len(seg.segments)} segments")
        print(f"{pose:>14} off {row[0]}\n{'':>14} on  {row[1]}", flush=True)
    print("other subjects (synth.random_subject), chains off -> on")
    for sub in (1, 2, 3):
        for pose in ("arms_at_sides", "walk", "sit", "hand_on_knee"):
            body = synth.pose_body(synth.random_subject(sub), synth.POSES[pose])
            origin, occ, lab_g = synth.voxelize_body(body, 0.02)
            idx = np.argwhere(occ).astype(np.int64)
            pts, lab = origin + 0.02 * idx, lab_g[occ]
            row = [" ".join(f"{lb}:{p:.2f}({m})" for lb, p, m in _purities(segment_nodes(idx, pts, SegmentParams(**kw)),
                                                                           lab)) for kw in (OFF, {})]
            print(f"  subject {sub} {pose:>14}: " + ("same" if row[0] == row[1] else f"{row[0]}\n{'':>27}-> {row[1]}"),
                  flush=True)
    # the thin mask on the exact voxelisation and on a visual hull of the same body (8-camera ring)
    import carve

    body = synth.pose_body(synth.default_subject(), "arms_at_sides")
    rig = synth.ring_rig(8)
    sil, _ = synth.render(body, rig, labels=True)
    res = carve.carve_frame(rig, sil, carve.CarveParams(voxel_size_m=0.02))
    idx, pts, lab = body_nodes("arms_at_sides", 0.02)
    for name, (i, x, lb) in {"voxelised": (idx, pts, lab),
                             "carved": (res.grid.occupied_indices(), None, None)}.items():
        if x is None:
            x = res.grid.index_to_world(i)
            lb = body.label_points(x)
        seg = segment_nodes(i, x)
        thin = local_thin_mask(seg.node_index, THIN["thin_part_radius_m"] / 0.02)
        arm = np.isin(lb[np.searchsorted(np.ravel_multi_index(i.T, i.max(0) + 1),
                                         np.ravel_multi_index(seg.node_index.T, i.max(0) + 1))], (3, 4))
        print(f"arms_at_sides {name}: {thin[arm].mean():.2f} of arm voxels thin, {thin[~arm].mean():.2f} of others;"
              f" {seg.n_nodes} voxels", flush=True)
        if folder:
            plot_segments_3d(seg, os.path.join(folder, f"arms_at_sides_{name}_thin_mask.png"), labels=thin.astype(int),
                             dpi=80, views=((10, -90), (10, 0)),
                             title=f"arms_at_sides, {name}: thin voxels (radius 7 cm) in colour, others grey")


def open_cases(overrides: dict) -> None:
    """Every open pose x (default subject, random_subject 1-3) at 2 cm: chains, purity per part, time."""
    import synth

    p = SegmentParams(**overrides)
    poses = [k for k, v in synth.POSE_CLASS.items() if v == "open"]
    names = {1: "trunk", 2: "head", 3: "arm L", 4: "arm R", 5: "leg L", 6: "leg R"}
    per = {k: [] for k in names}
    n_six, times = 0, []
    print(f"open poses x subjects at 2 cm, overrides {overrides or 'none'}; label:purity(size) per chain")
    for sub in (None, 1, 2, 3):
        subj = synth.default_subject() if sub is None else synth.random_subject(sub)
        for pose in poses:
            origin, occ, lab = synth.voxelize_body(synth.pose_body(subj, pose), 0.02)
            idx = np.argwhere(occ).astype(np.int64)
            seg, t = timed(segment_nodes, idx, origin + 0.02 * idx, p)
            times.append(t)
            pur = _purities(seg, lab[occ])
            six = sorted(q[0] for q in pur) == [1, 2, 3, 4, 5, 6]
            n_six += six
            for q in pur:
                per[q[0]].append(q[1])
            print(f"{pose:>9} {'default' if sub is None else sub:>7} {'six' if six else len(pur):>4} {t:5.2f}s  "
                  + " ".join(f"{q[0]}:{q[1]:.2f}({q[2]})" for q in pur), flush=True)
    print(f"one chain per part: {n_six}/{len(times)}; whole segmentation {max(times):.2f} s at most")
    print("  ".join(f"{names[k]} min {min(v):.3f} mean {np.mean(v):.3f}" for k, v in per.items() if v))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="20k and 60k voxels, three poses")
    ap.add_argument("--sizes", type=int, nargs="*", default=None, help="target voxel counts")
    ap.add_argument("--no-baselines", action="store_true", help="skip scipy eigsh and scikit-learn")
    ap.add_argument("--repeats", type=int, default=2, help="repeats of the whole segmentation (best kept)")
    ap.add_argument("--dims", type=int, default=SegmentParams().n_dims)
    ap.add_argument("--figures", metavar="DIR", help="write the docs/segment.md pictures and the before/after table")
    ap.add_argument("--contact", metavar="DIR", nargs="?", const="",
                    help="every synth pose with the thin-part split off and on (and its pictures into DIR)")
    ap.add_argument("--open-cases", action="store_true",
                    help="every open pose x default and random subjects 1-3: chains and purity per part")
    ap.add_argument("--set", nargs="*", default=[], metavar="NAME=VALUE",
                    help="SegmentParams overrides for --open-cases (e.g. contact_edge_ratio=0)")
    args = ap.parse_args(argv)
    if args.open_cases:
        import ast

        open_cases({k: ast.literal_eval(v) for k, v in (a.split("=", 1) for a in args.set)})
        return 0
    if args.contact is not None:
        contact_study(args.contact or None)
        return 0
    if args.figures:
        figures(args.figures)
        return 0
    sizes = args.sizes if args.sizes is not None else ([20000, 60000] if args.quick else [20000, 60000, 200000])
    print(f"segment benchmark: d = {args.dims}, 26-connectivity, residual_tol = {SegmentParams().residual_tol}")
    print(f"{'voxels':>8} {'graph ms':>9} {'ours s':>8} {'solver':>7} {'resid':>9} {'tol':>9} "
          f"{'eigsh s':>8} {'resid':>9} {'sklearn s':>9} {'resid':>9} {'tol':>9} {'x eigsh':>8} {'x sklearn':>9}")
    for target in sizes:
        r = bench_size(target, not args.no_baselines, args.dims)
        line = (f"{r['n']:8d} {1e3 * r['graph_s']:9.1f} {r['ours_s']:8.2f} {r['solver']:>7} {r['ours_res']:9.2e} "
                f"{r['tol_abs']:9.2e}")
        if "eigsh_s" in r:
            line += (f" {r['eigsh_s']:8.2f} {r['eigsh_res']:9.2e} {r['sklearn_s']:9.2f} {r['sklearn_res']:9.2e}"
                     f" {r['sklearn_tol']:9.2e} {r['eigsh_s'] / r['ours_s']:8.1f} {r['sklearn_s'] / r['ours_s']:9.1f}")
        print(line, flush=True)
    poses = ["t_pose", "star", "hands_on_hips"] if args.quick else [
        "t_pose", "a_pose", "star", "reach_up", "walk", "run", "hands_on_hips", "arms_at_sides", "arms_crossed"]
    print("\nwhole segmentation at 2 cm voxels (best of repeats); purity = majority-label fraction per chain")
    print(f"{'pose':>14} {'voxels':>7} {'total s':>8} {'graph':>6} {'eigen':>6} {'grow':>6} {'segs':>6} {'segs':>5}"
          "  chains (label:purity; 1 trunk 2 head 3/4 arms 5/6 legs)")
    for pose, n, t, tm, ns, pur in bench_bodies(poses, args.repeats):
        chains = " ".join(f"{lab}:{p:.3f}" for lab, p in pur)
        print(f"{pose:>14} {n:7d} {t:8.2f} {tm['graph']:6.2f} {tm['eigenmap']:6.2f} {tm['grow']:6.2f} "
              f"{tm['segments']:6.2f} {ns:5d}  {chains}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
