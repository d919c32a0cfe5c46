"""Benchmark: the segment stage's graph and eigen solve against scipy eigsh and scikit-learn.

Bodies are ``synth`` mannequins (default subject, star pose) voxelised at the
voxel sizes that give about 20k, 60k and 200k voxels. Every method is held to
ONE residual measure: the largest ``||L y - lambda y|| / lambda_d`` on the
unnormalised ``L = D - W`` over the Rayleigh-Ritz pairs of ``L`` in the
subspace the method returns (``common_residual``; for ours it is exactly the
acceptance test ``<= residual_tol``). Per size, the targets of that measure:
1e-2 (the default ``residual_tol`` before 1e-6), ``SegmentParams.residual_tol``
(ours at its default) and ``--tight`` (1e-6), ours with ``residual_tol`` set
to each. Per size and target it prints:

* graph building (``segment.build_graph``, 26-connectivity) in ms;
* ``segment.laplacian_eigenmap`` (auto: LOBPCG + AMG, coarse-level start),
  its time, residual, solver and iterations; beside it, alternating with it,
  ours with the other LOBPCG (``own_lobpcg_below_tol`` flipped: scipy's
  ``lobpcg`` at the tight target, segment's own at ``residual_tol``), the
  before/after of that switch in the same run;
* scipy ``eigsh`` shift-invert on the same L (``sigma = -1e-3 max D_ii``), and
  scikit-learn's ``spectral_embedding(norm_laplacian=False)`` (ARPACK, the
  same L), each at the loosest ARPACK tolerance in ``TOLS`` whose result meets
  the target (the search reuses one factorisation; the time is a plain call at
  the tolerance found) and the residual that call reached;
* scikit-learn ``SpectralEmbedding`` (precomputed affinity, ARPACK), which
  solves the normalised Laplacian: its tolerance is chosen by the same measure
  on its own problem (``D^-1/2 L D^-1/2``, vectors ``D^1/2 v``), and the
  measure on L of its subspace is printed beside it (it is not L's eigenspace,
  so it stays ~0.2 at any tolerance);
* the speed-up of ours against each, and the load average at the start and
  end of the size (the machine is shared). Every timed call, every method, is
  the best of ``--best-of`` (3) below 100k voxels and one call at 200k.

One BLAS thread for every method. Then the whole segmentation
(``segment_nodes``) of bodies at 2 cm voxels, with its time split and the
purity of each chain against synth's labels.

    python benchmarks/bench_segment.py            # 20k, 60k, 200k and the 2 cm bodies (~25 min)
    python benchmarks/bench_segment.py --baseline-max 60000   # no 200k baselines (~5 min)
    python benchmarks/bench_segment.py --quick    # 20k and 60k only, fewer poses
    python benchmarks/bench_segment.py --open-cases [--set contact_edge_ratio=0 merge_broken_chains=False]
    python benchmarks/bench_segment.py --open-cases --offset-m 0.01 0.01 0.01   # the body off the lattice's mirror plane
    python benchmarks/bench_segment.py --lattices [--set ...]   # the open cases on seven lattices, a row each (~3 min)
    python benchmarks/bench_segment.py --resolutions [--set ...]   # the open cases at 1.44-2.5 cm, scaling off/on (~8 min)
    python benchmarks/bench_segment.py --no-baselines --sizes 20000
    python benchmarks/bench_segment.py --quick --sizes --body-voxel-m 0.0144   # bodies at 1.44 cm (~20k voxels), no eigen table
    python benchmarks/bench_segment.py --residual-plot docs/segment/lobpcg_residuals_60k.png   # LOBPCG residuals
    python benchmarks/bench_segment.py --tolerance-study   # section 2's tolerance table (~12 min)
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
from dataclasses import replace

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from scipy.sparse.csgraph import connected_components

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

import synth
from segment import (
    SegmentParams,
    build_graph,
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


def timed_best(repeats: int, fn, *a, **kw):
    """``timed`` best of ``repeats`` calls (the last call's result)."""
    best = np.inf
    for _ in range(max(1, repeats)):
        out, s = timed(fn, *a, **kw)
        best = min(best, s)
    return out, best


TOLS = (1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 0.0)  # ARPACK tol, loosest first (0: machine precision)


def common_residual(L, V: np.ndarray, null: np.ndarray, d: int) -> float:
    """The one residual measure of every method: max_j ||L y_j - lambda_j y_j|| / lambda_d.

    ``(y_j, lambda_j)`` are the Rayleigh-Ritz pairs of ``L`` in ``span(V)``
    with the unit null vector ``null`` (n,) projected out (and a column
    that was the null vector dropped), the ``d`` smallest kept; for ours this is exactly the acceptance test of
    ``laplacian_eigenmap`` (``residual_tol`` is this number's bound).
    """
    V = V - np.outer(null, null @ V)
    norms = np.linalg.norm(V, axis=0)
    V = V[:, norms > 1e-6 * norms.max()]  # a returned null vector leaves only rounding noise: drop it
    Q, _ = np.linalg.qr(V)
    H = Q.T @ (L @ Q)
    lam, U = np.linalg.eigh(0.5 * (H + H.T))
    lam, Y = lam[:d], Q @ U[:, :d]
    return float(np.linalg.norm(L @ Y - Y * lam, axis=0).max() / lam[-1])


class _SharedShiftInvert:
    """``eigsh`` that factorises ``A - sigma I`` once and reuses it on later calls.

    For the tolerance search only (the same ARPACK iterations as a plain
    ``eigsh``, without repeating a 2-minute ``splu`` per tolerance); every
    time reported comes from a plain call afterwards.
    """

    def __init__(self):
        self.lu = None

    def __call__(self, A, k=6, sigma=None, **kw):
        if self.lu is None:
            self.lu = sla.splu(sp.csc_matrix(A - sigma * sp.identity(A.shape[0], format="csr")))
        op = sla.LinearOperator(A.shape, matvec=self.lu.solve, dtype=np.float64)
        return sla.eigsh(A, k=k, sigma=sigma, OPinv=op, **kw)


@contextlib.contextmanager
def _sklearn_eigsh(fn):
    """Route scikit-learn's ARPACK call (``sklearn.manifold._spectral_embedding.eigsh``) to ``fn``."""
    import sklearn.manifold._spectral_embedding as skse

    old, skse.eigsh = skse.eigsh, fn
    try:
        yield
    finally:
        skse.eigsh = old


def _loosest(name, solve, residual, targets, patch=None, extra=None, repeats=1):
    """Per target, the loosest tol in TOLS whose result meets it, then a plain timed run at that tol.

    ``solve(tol, eigsh)`` returns vectors; ``residual(vectors)`` the measure.
    Returns {target: (tol, seconds, residual, met, extra(vectors) or None)};
    when no tol meets a target, the run at tol 0 is reported with ``met``
    False. The time is the best of ``repeats`` plain calls. Prints the
    residual each tol reached.
    """
    shared = _SharedShiftInvert()
    chosen, seen = {}, {}
    with patch(shared) if patch else contextlib.nullcontext():
        for tol in TOLS:
            seen[tol] = residual(solve(tol, shared))
            for t in targets:
                if t not in chosen and seen[tol] <= t:
                    chosen[t] = tol
            if len(chosen) == len(targets):
                break
    shared.lu = None
    print(f"    {name:>17} search: " + ", ".join(f"tol {k:.0e} -> {v:.1e}" for k, v in seen.items()), flush=True)
    out, runs = {}, {}
    for t in targets:
        tol = chosen.get(t, 0.0)
        if tol not in runs:
            V, s = timed_best(repeats, solve, tol, sla.eigsh)
            runs[tol] = (s, residual(V), extra(V) if extra else None)
            print(f"    {name:>17} timed:  tol {tol:.0e} {s:7.2f} s, residual {runs[tol][1]:.1e}"
                  + (f" (on L {runs[tol][2]:.1e})" if extra else ""), flush=True)
        s, r, x = runs[tol]
        out[t] = (tol, s, r, r <= t, x)
    return out


def bench_size(target: int, baselines: bool, d: int, tight: float, repeats: int):
    """Graph, ours and the baselines at ``residual_tol`` and at ``tight`` (both relative to lambda_d).

    Every timed call (every method) is the best of ``repeats``.
    """
    load0 = os.getloadavg()[0]
    vs = 0.02 * (VOXELS_AT_2CM / target) ** (1 / 3)
    idx, _, _ = body_nodes("star", vs)
    W, t_graph = timed_best(repeats, build_graph, idx, 26)
    nc, lab = connected_components(W, directed=False)
    if nc > 1:  # the baselines need one component (one null vector); keep the largest
        idx = idx[lab == np.argmax(np.bincount(lab))]
        W = build_graph(idx, 26)
    n = W.shape[0]
    L = laplacian(W)
    null = np.full(n, 1 / np.sqrt(n))
    # 1e-2: the default residual_tol before it was 1e-6 (scipy's lobpcg there), kept as the looser target
    loose = max(1e-2, SegmentParams().residual_tol)
    targets = tuple(sorted({loose, SegmentParams().residual_tol, tight}, reverse=True))
    row = {"n": n, "voxel_m": vs, "graph_s": t_graph, "targets": targets, "ours": {}, "repeats": repeats}
    row["other"] = {}
    for t in targets:
        p = SegmentParams(n_dims=d, residual_tol=t, lobpcg_maxiter=max(SegmentParams().lobpcg_maxiter, 1000)
                          if t < loose else SegmentParams().lobpcg_maxiter)
        # ours, and ours with the other LOBPCG (scipy's <-> segment's own, own_lobpcg_below_tol), alternating
        q = replace(p, own_lobpcg_below_tol=0.0 if t < p.own_lobpcg_below_tol else np.inf)
        best = {}
        for _ in range(max(1, repeats)):
            for key, par in (("ours", p), ("other", q)):
                (Y, lam, info), s = timed(laplacian_eigenmap, W, d, par)
                if key not in best or s < best[key][0]:
                    best[key] = (s, common_residual(L, Y, null, d), f"{info['solver']}/{info['lobpcg']}",
                                 info["iterations"], info["converged"])
        row["ours"][t], row["other"][t] = best["ours"], best["other"]
    if baselines:
        with blas_threads(SegmentParams()):  # the same BLAS threads as ours
            row.update(_baselines(W, L, null, d, targets, repeats))
    row["load"] = (load0, os.getloadavg()[0])
    return row


def _baselines(W, L, null, d, targets, repeats):
    from sklearn.manifold import SpectralEmbedding, spectral_embedding

    n = W.shape[0]
    sigma = -1e-3 * float(L.diagonal().max())  # the shift of our own ARPACK path
    v0 = np.random.default_rng(0).standard_normal(n)

    def eig(tol, eigsh):
        vals, vecs = eigsh(L, k=d + 1, sigma=sigma, which="LM", tol=tol, v0=v0)
        return vecs

    def on_l(V):
        return common_residual(L, V, null, d)

    def sk_l(tol, eigsh):  # scikit-learn's own function on the unnormalised L (the same problem as ours)
        return spectral_embedding(W, n_components=d, eigen_solver="arpack", eigen_tol=tol, norm_laplacian=False,
                                  random_state=0)

    def sk_se(tol, eigsh):  # the SpectralEmbedding class: normalised Laplacian, vectors D^-1/2 x
        se = SpectralEmbedding(n_components=d, affinity="precomputed", eigen_solver="arpack", eigen_tol=tol,
                               random_state=0)
        return se.fit_transform(W)

    deg = np.asarray(W.sum(axis=1)).ravel()
    dh = 1 / np.sqrt(deg)
    Lsym = (L.multiply(dh[:, None]).multiply(dh[None, :])).tocsr()
    null_sym = np.sqrt(deg) / np.linalg.norm(np.sqrt(deg))

    def on_lsym(V):  # the same measure on scikit-learn's own problem (x = D^1/2 v)
        return common_residual(Lsym, V * np.sqrt(deg)[:, None], null_sym, d)

    # SpectralEmbedding's vectors as eigenvectors of L (extra): Rayleigh-Ritz of L in their span
    return {"eigsh": _loosest("eigsh", eig, on_l, targets, repeats=repeats),
            "sk_l": _loosest("sklearn L", sk_l, on_l, targets, _sklearn_eigsh, repeats=repeats),
            "sk_se": _loosest("SpectralEmbedding", sk_se, on_lsym, targets, _sklearn_eigsh, extra=on_l,
                              repeats=repeats)}


def _warm_up(d: int) -> None:
    """Import and run every method once on a small body, so no timed run pays for imports."""
    from sklearn.manifold import SpectralEmbedding

    idx, _, _ = body_nodes("star", 0.04)
    W = build_graph(idx, 26)
    laplacian_eigenmap(W, d, SegmentParams(n_dims=d, solver="lobpcg"))
    laplacian_eigenmap(W, d, SegmentParams(n_dims=d, solver="lobpcg", residual_tol=1e-6))  # segment's own LOBPCG
    SpectralEmbedding(n_components=d, affinity="precomputed", eigen_solver="arpack", random_state=0).fit_transform(W)


def _speed_table(rows) -> None:
    """The eigen-solve table, markdown (as pasted into docs/segment.md)."""
    print("\n| voxels | graph ms | target | ours s (solver, iters) | ours residual | eigsh s (tol) | eigsh residual"
          " | sklearn L s (eigen_tol) | sklearn L residual | SpectralEmbedding s (eigen_tol) | its residual / on L"
          " | x eigsh | x sklearn L | x SpectralEmbedding | other LOBPCG s (solver, iters), residual | best of"
          " | load |")
    print("|" + "---|" * 17)

    def cell(b, t):
        tol, s, r, met, _ = b[t]
        return f"{s:.2f} ({tol:.0e})", f"{r:.1e}" + ("" if met else " (missed)")

    for r in rows:
        for t in r["targets"]:
            s, res, solver, it, ok = r["ours"][t]
            line = (f"| {r['n']} | {1e3 * r['graph_s']:.0f} | {t:.0e} | {s:.2f} ({solver}, {it}) | {res:.1e}"
                    + ("" if ok else " (missed)"))
            if "eigsh" in r:
                e, k, q = (cell(r[key], t) for key in ("eigsh", "sk_l", "sk_se"))
                line += (f" | {e[0]} | {e[1]} | {k[0]} | {k[1]} | {q[0]} | {q[1]} / {r['sk_se'][t][4]:.1e}"
                         + "".join(f" | {r[key][t][1] / s:.1f}" for key in ("eigsh", "sk_l", "sk_se")) + " |")
            else:
                line += " |" + " - |" * 9
            so, ro, solo, ito, oko = r["other"][t]
            line += f" {so:.2f} ({solo}, {ito}), {ro:.1e}" + ("" if oko else " (missed)") + " |"
            print(line + f" {r['repeats']} | {r['load'][0]:.1f}-{r['load'][1]:.1f} |", flush=True)


def bench_bodies(poses, repeats: int, voxel_size_m: float = 0.02):
    rows = []
    for pose in poses:
        idx, pts, lab = body_nodes(pose, voxel_size_m)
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
    fork_chains=False, junction_solids=False,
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


def open_cases(overrides: dict, voxel_size_m: float = 0.02, position_m=(0.0, 0.0, 0.0), heading_deg: float = 0.0,
               verbose: bool = True) -> dict:
    """Every open pose x (default subject, random_subject 1-3): chains, purity per part, time.

    The body is posed at ``position_m`` (metres) turned by ``heading_deg`` and voxelised at ``voxel_size_m``
    on ``synth.voxelize_body``'s lattice (aligned with multiples of the voxel size): at the default position
    the lattice is mirror-symmetric about the body's sagittal plane, which no real capture is. Returns the
    counts printed on the last lines (``"six"``, ``"passing"`` per trunk floor).
    """
    import synth

    p = SegmentParams(**overrides)
    poses = [k for k, v in synth.POSE_CLASS.items() if v == "open"]
    names = {1: "trunk", 2: "head", 3: "arm L", 4: "arm R", 5: "leg L", 6: "leg R"}
    per = {k: [] for k in names}
    n_six, times = 0, []
    floors = (0.87, 0.90, 0.93, 0.95)
    passing = dict.fromkeys(floors, 0)  # test_open_pose_gives_six_pure_chains' purity checks, trunk at each floor
    say = print if verbose else (lambda *a, **k: None)
    say(f"open poses x subjects at {100 * voxel_size_m:g} cm, body at {tuple(position_m)} m turned {heading_deg:g} deg,"
        f" overrides {overrides or 'none'}; label:purity(size) per chain")
    for sub in (None, 1, 2, 3):
        subj = synth.default_subject() if sub is None else synth.random_subject(sub)
        for pose in poses:
            body = synth.pose_body(subj, pose, position_m=tuple(position_m), heading_deg=heading_deg)
            origin, occ, lab = synth.voxelize_body(body, voxel_size_m)
            idx = np.argwhere(occ).astype(np.int64)
            seg, t = timed(segment_nodes, idx, origin + voxel_size_m * idx, p)
            times.append(t)
            pur = _purities(seg, lab[occ])
            six = sorted(q[0] for q in pur) == [1, 2, 3, 4, 5, 6]
            n_six += six
            limbs_pure = six and all(q[1] >= 0.95 for q in pur if q[0] != 1)
            for f in floors:
                passing[f] += limbs_pure and all(q[1] >= f for q in pur if q[0] == 1)
            for q in pur:
                per[q[0]].append(q[1])
            say(f"{pose:>9} {'default' if sub is None else sub:>7} {'six' if six else len(pur):>4} {t:5.2f}s  "
                + " ".join(f"{q[0]}:{q[1]:.2f}({q[2]})" for q in pur), flush=True)
    say(f"one chain per part: {n_six}/{len(times)}; whole segmentation {max(times):.2f} s at most")
    say("six chains, limbs >= 0.95 and the trunk >= " + " / ".join(f"{f:.2f}" for f in floors) + ": "
        + " / ".join(str(passing[f]) for f in floors) + f" of {len(times)}")
    say("  ".join(f"{names[k]} min {min(v):.3f} mean {np.mean(v):.3f}" for k, v in per.items() if v))
    return {"six": n_six, "passing": passing, "n": len(times),
            "trunk_mean": float(np.mean(per[1])) if per[1] else float("nan")}


# --lattices: the open cases on lattices other than the aligned one the defaults were measured on
LATTICES = (
    ("aligned, 2 cm", 0.02, (0.0, 0.0, 0.0), 0.0),
    ("shifted (1, 1, 1) cm", 0.02, (0.01, 0.01, 0.01), 0.0),
    ("shifted (0.5, 1.3, 0.7) cm", 0.02, (0.005, 0.013, 0.007), 0.0),
    ("shifted (1.7, 0.4, 1.1) cm", 0.02, (0.017, 0.004, 0.011), 0.0),
    ("turned 20 deg", 0.02, (0.0, 0.0, 0.0), 20.0),
    ("aligned, 1.44 cm", 0.0144, (0.0, 0.0, 0.0), 0.0),
    ("aligned, 2.5 cm", 0.025, (0.0, 0.0, 0.0), 0.0),
)


def lattice_study(overrides: dict) -> None:
    """``open_cases`` on every lattice of ``LATTICES``: one summary row each."""
    floors = (0.87, 0.90, 0.93, 0.95)
    print(f"open cases (6 poses x 4 subjects) per lattice, overrides {overrides or 'none'}")
    print("| lattice | one chain per part | passing at trunk " + " / ".join(f"{f:.2f}" for f in floors)
          + " | trunk mean |")
    print("|---|---|---|---|")
    for name, vs, pos, head in LATTICES:
        r = open_cases(overrides, vs, pos, head, verbose=False)
        print(f"| {name} | {r['six']} / {r['n']} | " + " / ".join(str(int(r["passing"][f])) for f in floors)
              + f" | {r['trunk_mean']:.3f} |", flush=True)


# --resolutions: the open cases at several voxel sizes, SegmentParams.reference_voxel_m off and on (the default)
RESOLUTIONS_M = (0.0144, 0.017, 0.02, 0.025)


def resolution_study(overrides: dict) -> None:
    """``open_cases`` on the aligned lattice at every voxel size of ``RESOLUTIONS_M``: a row with the
    resolution scaling off (``reference_voxel_m=0``: the thresholds as written, measured at 2 cm) and one with
    ``overrides`` (none: the defaults, where below 2 cm the stop threshold is proportional to the node spacing
    and O's and S's depth tolerances are held in metres), measured in the same run."""
    floors = (0.87, 0.90, 0.93, 0.95)
    print(f"open cases (6 poses x 4 subjects), aligned lattice; reference_voxel_m off vs {overrides or 'the defaults'}")
    print("| voxel | scaling | one chain per part | passing at trunk " + " / ".join(f"{f:.2f}" for f in floors)
          + " | trunk mean | time, 24 cases |")
    print("|---|---|---|---|---|---|")
    for vs in RESOLUTIONS_M:
        for name, kw in (("off", {**overrides, "reference_voxel_m": 0.0}), ("on", overrides)):
            t = time.perf_counter()
            r = open_cases(kw, vs, verbose=False)
            print(f"| {100 * vs:g} cm | {name} | {r['six']} / {r['n']} | "
                  + " / ".join(str(int(r["passing"][f])) for f in floors)
                  + f" | {r['trunk_mean']:.3f} | {time.perf_counter() - t:.0f} s |", flush=True)


# --tolerance-study: candidate (solver, residual_tol) settings, each written out in full (both
# switches), so the table does not move when SegmentParams' defaults do.
_INF = float("inf")
TOL_CANDIDATES = {
    "scipy 1e-2": dict(residual_tol=1e-2, own_lobpcg_below_tol=0.0),  # the default before 1e-6
    "own 1e-2": dict(residual_tol=1e-2, own_lobpcg_below_tol=_INF),
    "own 3e-3": dict(residual_tol=3e-3, own_lobpcg_below_tol=_INF),
    "own 1e-3": dict(residual_tol=1e-3, own_lobpcg_below_tol=_INF),
    "own 1e-4": dict(residual_tol=1e-4, own_lobpcg_below_tol=_INF),
    "own 1e-5": dict(residual_tol=1e-5, own_lobpcg_below_tol=_INF),
    "own 1e-6": dict(residual_tol=1e-6, own_lobpcg_below_tol=_INF),
}
TOL_CONVERGED = {  # the reference solutions: two solvers, two tight tolerances
    "own 1e-6": TOL_CANDIDATES["own 1e-6"],
    "own 1e-8": dict(residual_tol=1e-8, own_lobpcg_below_tol=_INF, lobpcg_maxiter=1000),
    "scipy 1e-6": dict(residual_tol=1e-6, own_lobpcg_below_tol=0.0, lobpcg_maxiter=1000),
    "scipy 1e-8": dict(residual_tol=1e-8, own_lobpcg_below_tol=0.0, lobpcg_maxiter=1000),
}


def _mirror_map(idx: np.ndarray):
    """(n,) int64 index of each node's mirror node when the node set is exactly mirror-symmetric along a grid
    axis (synth's default subject in a symmetric pose), else None."""
    key = idx[:, 0] * 10**8 + idx[:, 1] * 10**4 + idx[:, 2]
    order = np.argsort(key)
    ks = key[order]
    for ax in range(3):
        for s in (-1, 0, 1):
            r = idx.copy()
            r[:, ax] = idx[:, ax].max() + idx[:, ax].min() + s - idx[:, ax]
            kr = r[:, 0] * 10**8 + r[:, 1] * 10**4 + r[:, 2]
            pos = np.clip(np.searchsorted(ks, kr), 0, ks.size - 1)
            if np.all(ks[pos] == kr):
                return order[pos]
    return None


def _tolerance_bodies(carves: bool):
    """(name, group, node_index, points_world) of the study's bodies."""
    open_poses = [k for k, v in synth.POSE_CLASS.items() if v == "open"]
    out = []
    for sub in (None, 1, 2, 3):
        subj = synth.default_subject() if sub is None else synth.random_subject(sub)
        for pose in open_poses:
            origin, occ, _ = synth.voxelize_body(synth.pose_body(subj, pose), 0.02)
            idx = np.argwhere(occ).astype(np.int64)
            out.append((f"{pose} {'default' if sub is None else sub}", "2 cm", idx, origin + 0.02 * idx))
    for pose in ("hands_on_hips", "arms_at_sides", "arms_crossed", "hand_on_head", "sit", "kneel", "wave"):
        idx, pts, _ = body_nodes(pose, 0.02)
        out.append((pose, "2 cm", idx, pts))
    for pose in ("star", "t_pose", "hands_on_hips", "arms_at_sides"):
        idx, pts, _ = body_nodes(pose, 0.0144)
        out.append((pose, "1.44 cm", idx, pts))
    if carves:  # the segmentation input of three quick-suite carves (silhouettes, 2 cm), default pipeline
        from eigenbody import evaluation as ev
        from eigenbody.config import default_config
        from eigenbody.pipeline import load_model, run_frame

        suite = ev.load_suite("quick")
        cfg = ev.suite_config(suite, default_config())
        model = load_model(cfg["pipeline"].model)
        for case in suite.cases:
            if case.pose in ("t_pose", "hands_on_hips", "arms_at_sides"):
                cap, _ = ev._synth_case(case)
                seg = run_frame(cap.rig, cap.frame(0), cfg, model).segmentation
                out.append((f"carve {case.case_id}", "carve", seg.node_index, seg.points_world))
    return out


def tolerance_study(carves: bool = True, ab_repeats: int = 4) -> None:
    """Segmentations at candidate tolerances against converged ones (section 2's table), and their times.

    Each body is segmented (``segment_nodes``) with every candidate of ``TOL_CANDIDATES`` and every reference
    of ``TOL_CONVERGED``, in an order rotated from body to body, in one process. Agreement is the adjusted Rand
    index of the segment ids, made mirror-invariant on exactly symmetric bodies (the larger of the ARI against
    the reference and against the reference reflected: which of two mirror-image limbs takes contested nodes
    is a tie that any rounding decides). A candidate's score is its best agreement with any converged solution
    other than itself; "floor" is the lowest agreement between two converged solutions, i.e. what no tolerance
    can improve. Times: the whole ``segment_nodes`` and the sum of its ``laplacian_eigenmap`` calls (contact
    re-embeddings and sub-graph Fiedler vectors included), mean per body of each group; then an alternating
    A/B of the former default (scipy 1e-2) and ``SegmentParams()``, ``ab_repeats`` calls each per body.
    """
    from sklearn.metrics import adjusted_rand_score as ari

    import segment._contact as seg_contact
    import segment._segment as seg_segment

    eig_s = [0.0]
    orig = seg_segment.laplacian_eigenmap

    def eigen_timed(*a, **kw):
        t = time.perf_counter()
        try:
            return orig(*a, **kw)
        finally:
            eig_s[0] += time.perf_counter() - t

    runs = {**TOL_CANDIDATES, **TOL_CONVERGED}
    names = list(runs)
    print(f"tolerance study: {len(runs)} settings per body; load average at start "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
    bodies = _tolerance_bodies(carves)
    rows, times = [], {}
    seg_segment.laplacian_eigenmap = seg_contact.laplacian_eigenmap = eigen_timed
    try:
        for bi, (name, group, idx, pts) in enumerate(bodies):
            k = bi % len(names)
            ids = {}
            for sname in names[k:] + names[:k]:
                eig_s[0] = 0.0
                seg, t = timed(segment_nodes, idx, pts, SegmentParams(**runs[sname]))
                ids[sname] = seg.segment_id
                times.setdefault((group, sname), []).append((t, eig_s[0], seg.info["eigen"]["iterations"]))
            m = _mirror_map(idx)

            def agree(a, b, m=m):
                x = ari(a, b)
                return max(x, ari(a[m], b)) if m is not None else x

            conv = list(TOL_CONVERGED)
            floor = min(agree(ids[a], ids[b]) for i, a in enumerate(conv) for b in conv[i + 1:])
            score = {c: max(agree(ids[r], ids[c]) for r in conv if r != c) for c in TOL_CANDIDATES}
            plain = {c: ari(ids["own 1e-6"], ids[c]) for c in TOL_CANDIDATES}
            rows.append((name, group, idx.shape[0], m is not None, floor, score, plain))
            print(f"  {name:>26} {group:>7} {idx.shape[0]:6d} {'mirror' if m is not None else '':6} floor {floor:.4f}  "
                  + " ".join(f"{c}: {v:.4f}" for c, v in score.items()), flush=True)
    finally:
        seg_segment.laplacian_eigenmap = seg_contact.laplacian_eigenmap = orig
    cands = list(TOL_CANDIDATES)
    print("\nbest (mirror-invariant) ARI against a converged solution; bodies where any value is below 1.0000")
    print(f"| body | voxels | floor | {' | '.join(cands)} |")
    print("|---|---|---|" + "---|" * len(cands))
    for name, group, n, _, floor, score, _ in rows:
        if min([floor, *score.values()]) < 0.99995:
            print(f"| {name} ({group}) | {n} | {floor:.4f} | " + " | ".join(f"{score[c]:.4f}" for c in cands) + " |")
    for lab, fn in (("min", min), ("mean", np.mean), ("bodies < 0.998", lambda v: int(np.sum(np.array(v) < 0.998)))):
        f = fn([r[4] for r in rows])
        vals = [fn([r[5][c] for r in rows]) for c in cands]
        fmt = (lambda v: f"{v}") if lab.startswith("bodies") else (lambda v: f"{v:.4f}")
        print(f"| {lab} ({len(rows)} bodies) | | {fmt(f)} | " + " | ".join(fmt(v) for v in vals) + " |")
    vals = [min(r[6][c] for r in rows) for c in cands]
    print("| plain ARI against own 1e-6, min | | | " + " | ".join(f"{v:.4f}" for v in vals) + " |")
    print("\nmean time per body (s): whole segment_nodes / its eigen solves (main solve's iterations); "
          "+/- against scipy 1e-2")
    for group in dict.fromkeys(r[1] for r in rows):
        base = np.mean([x[0] for x in times[(group, "scipy 1e-2")]])
        line = []
        for sname in names:
            x = np.array(times[(group, sname)], dtype=float)
            tot, eig, it = x.mean(axis=0)
            line.append(f"{sname} {tot:.2f} ({100 * (tot / base - 1):+.0f} %) / {eig:.2f} ({it:.1f})")
        print(f"  {group} ({len(times[(group, names[0])])} bodies): " + "; ".join(line))
    # the study's times are one call per setting; the two that matter (the former and the current default), A/B
    ab = {"scipy 1e-2": TOL_CANDIDATES["scipy 1e-2"], "default": {}}
    print(f"\nA/B, alternating, {ab_repeats} calls each per body: scipy 1e-2 vs SegmentParams() "
          f"(residual_tol {SegmentParams().residual_tol:.0e}); mean (median) per call, s")
    seg_segment.laplacian_eigenmap = seg_contact.laplacian_eigenmap = eigen_timed
    try:
        for group in dict.fromkeys(r[1] for r in rows):
            got = {k: [] for k in ab}
            for _, g, idx, pts in bodies:
                if g != group:
                    continue
                for rep in range(ab_repeats):
                    for k in (list(ab) if rep % 2 == 0 else list(ab)[::-1]):
                        eig_s[0] = 0.0
                        _, t = timed(segment_nodes, idx, pts, SegmentParams(**ab[k]))
                        got[k].append((t, eig_s[0]))
            x = {k: np.array(v) for k, v in got.items()}
            print(f"  {group}: " + "; ".join(
                f"{k} total {v[:, 0].mean():.3f} ({np.median(v[:, 0]):.3f}) eigen {v[:, 1].mean():.3f} "
                f"({np.median(v[:, 1]):.3f})" for k, v in x.items())
                + f"; total {100 * (x['default'][:, 0].mean() / x['scipy 1e-2'][:, 0].mean() - 1):+.0f} %", flush=True)
    finally:
        seg_segment.laplacian_eigenmap = seg_contact.laplacian_eigenmap = orig
    print(f"load average at end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)


def residual_plot(path: str, target: int = 60000, tight: float = 1e-6, d: int = 6) -> None:
    """PNG of the LOBPCG residual histories to ``tight``: scipy's ``lobpcg`` against segment's own iteration.

    The same body, hierarchy and coarse-level start as ``laplacian_eigenmap``; ours is re-run with
    ``maxiter`` 0, 1, 2, ... (deterministic) to read its iterates.
    """
    import warnings

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import segment._eigen as E

    vs = 0.02 * (VOXELS_AT_2CM / target) ** (1 / 3)
    idx, _, _ = body_nodes("star", vs)
    W = build_graph(idx, 26)
    p = SegmentParams(n_dims=d, residual_tol=tight)
    m = d + p.extra_vectors
    with blas_threads(p):
        L, B = laplacian(W), E._null_basis(W)
        ml = E._amg_preconditioner(L, p.amg_shift * float(L.diagonal().max()), p.seed)
        mu, Xc = E._coarse_problem(L, ml, B, m, p.seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            hist = sla.lobpcg(L, Xc, M=ml.aspreconditioner(cycle="V"), Y=B, tol=0.3 * tight * mu[d - 1],
                              maxiter=1000, largest=False, retResidualNormsHistory=True)[2]
        h_scipy = np.array(hist) / mu[d - 1]
        M, h_own = E._block_vcycle(ml, p.seed), []
        for k in range(1000):
            th, X, it = E._lobpcg_wanted(L, Xc, M, B, d, tight, k)
            if it < k:
                break
            h_own.append(np.linalg.norm(L @ X - X * th, axis=0) / th[d - 1])
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, h, tol, title in ((axes[0], h_scipy, 0.3, f"scipy lobpcg (stops when all {m} converge)"),
                              (axes[1], np.array(h_own), 0.5, f"ours (stops when the {d} wanted converge)")):
        for j in range(h.shape[1]):
            ax.semilogy(h[:, j], "-o" if j < d else "--x", ms=3, color=f"C{j}",
                        label=f"pair {j + 1}" if j < d else f"extra {j + 1}")
        ax.axhline(tol * tight, color="k", lw=0.8, ls=":")
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("iteration")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("residual / lambda_d")
    axes[1].legend(fontsize=7, ncol=2)
    fig.suptitle(f"LOBPCG residuals to {tight:.0e}, star body, {W.shape[0]} voxels (coarse-level start; dotted: "
                 "stopping tolerance)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    print(f"{path}: scipy {h_scipy.shape[0]} residual rows, ours {len(h_own)}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="20k and 60k voxels, three poses")
    ap.add_argument("--sizes", type=int, nargs="*", default=None, help="target voxel counts")
    ap.add_argument("--no-baselines", action="store_true", help="skip scipy eigsh and scikit-learn")
    ap.add_argument("--baseline-max", type=int, default=None, metavar="VOXELS",
                    help="run the baselines only at target sizes up to this (e.g. 60000 skips the 200k ones, ~20 min)")
    ap.add_argument("--best-of", type=int, default=3,
                    help="every timed eigen solve (every method) is the best of this many calls below 100k voxels"
                         " (one call at 200k, where a baseline call takes 2-3 min)")
    ap.add_argument("--tight", type=float, default=1e-6,
                    help="the second target residual (relative to lambda_d), one the baselines reach")
    ap.add_argument("--repeats", type=int, default=2, help="repeats of the whole segmentation (best kept)")
    ap.add_argument("--dims", type=int, default=SegmentParams().n_dims)
    ap.add_argument("--body-voxel-m", type=float, default=0.02,
                    help="voxel size of the whole-segmentation bodies (0.0144 gives ~20k voxels)")
    ap.add_argument("--figures", metavar="DIR", help="write the docs/segment.md pictures and the before/after table")
    ap.add_argument("--contact", metavar="DIR", nargs="?", const="",
                    help="every synth pose with the thin-part split off and on (and its pictures into DIR)")
    ap.add_argument("--residual-plot", metavar="PNG",
                    help="LOBPCG residual histories at 60k voxels to --tight: scipy's lobpcg and ours, to this PNG")
    ap.add_argument("--open-cases", action="store_true",
                    help="every open pose x default and random subjects 1-3: chains and purity per part")
    ap.add_argument("--set", nargs="*", default=[], metavar="NAME=VALUE",
                    help="SegmentParams overrides for --open-cases and --lattices (e.g. contact_edge_ratio=0)")
    ap.add_argument("--voxel-m", type=float, default=0.02, help="--open-cases: voxel size, metres")
    ap.add_argument("--offset-m", type=float, nargs=3, default=(0.0, 0.0, 0.0), metavar=("X", "Y", "Z"),
                    help="--open-cases: the body's position, metres (0 0 0: the lattice is mirror-symmetric about it)")
    ap.add_argument("--heading-deg", type=float, default=0.0, help="--open-cases: the body's heading, degrees")
    ap.add_argument("--lattices", action="store_true",
                    help="the open cases on seven lattices (aligned, shifted, turned, 1.44 and 2.5 cm): a row each")
    ap.add_argument("--resolutions", action="store_true",
                    help="the open cases at 1.44, 1.7, 2 and 2.5 cm, reference_voxel_m off and on: a row each (~8 min)")
    ap.add_argument("--tolerance-study", action="store_true",
                    help="segmentations at candidate residual_tol / LOBPCG settings against converged ones, and"
                         " their times: 38 bodies, 10 settings each, then an A/B of the former and current default with"
                         " 2 x --repeats calls each (~12 min)")
    ap.add_argument("--no-carves", action="store_true", help="--tolerance-study without the three carved bodies")
    args = ap.parse_args(argv)
    if args.tolerance_study:
        tolerance_study(carves=not args.no_carves, ab_repeats=2 * args.repeats)
        return 0
    if args.residual_plot:
        residual_plot(args.residual_plot, tight=args.tight, d=args.dims)
        return 0
    if args.open_cases:
        import ast

        open_cases({k: ast.literal_eval(v) for k, v in (a.split("=", 1) for a in args.set)}, args.voxel_m,
                   tuple(args.offset_m), args.heading_deg)
        return 0
    if args.lattices:
        import ast

        lattice_study({k: ast.literal_eval(v) for k, v in (a.split("=", 1) for a in args.set)})
        return 0
    if args.resolutions:
        import ast

        resolution_study({k: ast.literal_eval(v) for k, v in (a.split("=", 1) for a in args.set)})
        return 0
    if args.contact is not None:
        contact_study(args.contact or None)
        return 0
    if args.figures:
        figures(args.figures)
        return 0
    sizes = args.sizes if args.sizes is not None else ([20000, 60000] if args.quick else [20000, 60000, 200000])
    print(f"segment benchmark: d = {args.dims}, 26-connectivity, one BLAS thread for every method; targets: "
          f"residual_tol = {SegmentParams().residual_tol:.0e} (ours' acceptance) and {args.tight:.0e}, both as "
          "max ||L y - lambda y|| / lambda_d on L = D - W")
    print(f"load average at start: {' '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
    _warm_up(args.dims)
    rows = []
    for target in sizes:
        base = not args.no_baselines and (args.baseline_max is None or target <= args.baseline_max)
        print(f"~{target} voxels{'' if base else ' (no baselines)'}:", flush=True)
        rows.append(bench_size(target, base, args.dims, args.tight, args.best_of if target < 100000 else 1))
        for key in ("ours", "other"):
            for t, (s, res, solver, it, ok) in rows[-1][key].items():
                print(f"    {key + (' LOBPCG' if key == 'other' else ''):>17} residual_tol {t:.0e}: {s:7.2f} s, "
                      f"residual {res:.1e} ({solver}, {it} iterations{'' if ok else ', NOT converged'})", flush=True)
    if rows:
        _speed_table(rows)
    print(f"load average at end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
    poses = ["t_pose", "star", "hands_on_hips"] if args.quick else [
        "t_pose", "a_pose", "star", "reach_up", "walk", "run", "hands_on_hips", "arms_at_sides", "arms_crossed"]
    print(f"\nwhole segmentation at {100 * args.body_voxel_m:g} cm voxels (best of repeats); purity = majority-label "
          "fraction per chain")
    print(f"{'pose':>14} {'voxels':>7} {'total s':>8} {'graph':>6} {'eigen':>6} {'grow':>6} {'seg s':>6} {'segs':>5}"
          "  chains (label:purity; 1 trunk 2 head 3/4 arms 5/6 legs)")
    for pose, n, t, tm, ns, pur in bench_bodies(poses, args.repeats, args.body_voxel_m):
        chains = " ".join(f"{lab}:{p:.3f}" for lab, p in pur)
        print(f"{pose:>14} {n:7d} {t:8.2f} {tm['graph']:6.2f} {tm['eigenmap']:6.2f} {tm['grow']:6.2f} "
              f"{tm['segments']:6.2f} {ns:5d}  {chains}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
