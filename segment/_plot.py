"""Pictures of a segmentation (PNG, matplotlib Agg)."""

from __future__ import annotations

import itertools
import os

import numpy as np

__all__ = ["plot_eigenspace", "plot_segments_3d", "segment_colors"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def segment_colors(n_segments: int) -> np.ndarray:
    """(n_segments + 1, 4) RGBA: row 0 for unassigned (grey), then one colour per segment."""
    plt = _plt()
    cmap = plt.get_cmap("tab10" if n_segments <= 10 else "tab20")
    cols = [cmap(i % cmap.N) for i in range(n_segments)]
    return np.array([(0.75, 0.75, 0.75, 1.0), *cols])


def _labels(seg, labels):
    if labels is not None:
        lab = np.asarray(labels).astype(np.int64)
        return lab, int(lab.max()) if lab.size else 0, "label"
    return seg.segment_id + 1, len(seg.segments), "segment"


def plot_eigenspace(seg, path, dims=None, labels=None, max_points: int = 20000, title: str | None = None,
                    dpi: int = 90) -> str:
    """Scatter plots of pairs of eigen-dimensions coloured by segment (paper Figs. 2-4).

    Parameters
    ----------
    seg : Segmentation
    path : str or PathLike
        PNG to write.
    dims : sequence of int, optional
        Eigen-dimensions to pair (default: all d, at most 6).
    labels : (n,) int, optional
        Colour by these labels (for example ground-truth parts) instead of segments.
    max_points : int
        Subsample larger node sets (seeded) for speed.
    title : str, optional
    dpi : int

    Returns
    -------
    str
        The path written.
    """
    plt = _plt()
    Z = np.asarray(seg.embedding) * np.sqrt(max(seg.n_nodes, 1))
    d = Z.shape[1]
    dims = list(range(min(d, 6))) if dims is None else list(dims)
    pairs = list(itertools.combinations(dims, 2)) or [(0, 0)]
    lab, nlab, kind = _labels(seg, labels)
    cols = segment_colors(max(nlab, 1))
    idx = np.arange(seg.n_nodes)
    if idx.size > max_points:
        idx = np.sort(np.random.default_rng(0).choice(idx.size, max_points, replace=False))
    ncol = min(5, len(pairs))
    nrow = int(np.ceil(len(pairs) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.2 * ncol, 3.0 * nrow), squeeze=False)
    for ax, (a, b) in zip(axes.flat, pairs, strict=False):
        ax.scatter(Z[idx, a], Z[idx, b], c=cols[np.clip(lab[idx], 0, len(cols) - 1)], s=2, linewidths=0)
        ax.set_title(f"dims {a} & {b}", fontsize=9)
        ax.tick_params(labelsize=7)
    for ax in axes.flat[len(pairs) :]:
        ax.axis("off")
    fig.suptitle(title or f"Laplacian eigenspace (scaled by sqrt(n)), coloured by {kind}", fontsize=10)
    fig.tight_layout()
    path = os.fspath(path)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def _join_points(seg, conn):
    """(2, k) the two points an end-graph join links: end to end, or an end to the touched point of a side."""
    a = np.asarray(seg.segments[conn.a.segment_id].ends_world[conn.a.end], np.float64)
    B = seg.segments[conn.b.segment_id]
    b = np.asarray(B.ends_world[conn.b.end], np.float64)
    arc = getattr(conn, "side_arc_m", np.nan)
    if np.isfinite(arc):
        c = np.asarray(B.curve_world, np.float64)
        c = c if conn.b.end == 0 else c[::-1]
        L = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(c, axis=0), axis=1))])
        b = np.array([np.interp(arc, L, c[:, k]) for k in range(c.shape[1])])
    return np.stack([a, b])


def plot_segments_3d(seg, path, labels=None, max_points: int = 30000, title: str | None = None,
                     views=((15, -90), (15, 0), (70, -60)), dpi: int = 80) -> str:
    """Voxels (or pixels) coloured by segment, with each segment's skeleton curve.

    Parameters
    ----------
    seg : Segmentation
    path : str or PathLike
        PNG to write.
    labels : (n,) int, optional
        Colour by these labels instead of segments (curves still drawn).
    views : sequence of (elev_deg, azim_deg)
        One panel per view (3-D nodes); 2-D nodes give a single panel.
    title : str, optional
    dpi : int

    Returns
    -------
    str
        The path written.
    """
    plt = _plt()
    P = np.asarray(seg.points_world, dtype=np.float64)
    lab, nlab, kind = _labels(seg, labels)
    cols = segment_colors(max(nlab, len(seg.segments), 1))
    idx = np.arange(seg.n_nodes)
    if idx.size > max_points:
        idx = np.sort(np.random.default_rng(0).choice(idx.size, max_points, replace=False))
    c = cols[np.clip(lab[idx], 0, len(cols) - 1)]
    segcols = segment_colors(len(seg.segments))
    if P.shape[1] == 2:
        fig, ax = plt.subplots(figsize=(6, 6))
        ax.scatter(P[idx, 0], P[idx, 1], c=c, s=6, marker="s", linewidths=0)
        for s in seg.segments:
            ax.plot(s.curve_world[:, 0], s.curve_world[:, 1], "k-", lw=2)
            ax.plot(*s.ends_world[:, :2].T, "ko", ms=4)
            m = s.curve_world[len(s.curve_world) // 2]
            ax.text(m[0], m[1], str(s.segment_id), fontsize=9, color="k",
                    bbox=dict(fc=segcols[s.segment_id + 1], alpha=0.7, lw=0))
        for conn in seg.end_graph.connections:
            ax.plot(*_join_points(seg, conn).T, "r--", lw=1.5, alpha=max(0.2, conn.probability))
        ax.set_aspect("equal")
        axes = [ax]
    else:
        fig = plt.figure(figsize=(5 * len(views), 5.5))
        axes = []
        span = (P.max(axis=0) - P.min(axis=0)).max() / 2 if P.size else 1.0
        mid = (P.max(axis=0) + P.min(axis=0)) / 2 if P.size else np.zeros(3)
        for k, (el, az) in enumerate(views):
            ax = fig.add_subplot(1, len(views), k + 1, projection="3d")
            ax.scatter(P[idx, 0], P[idx, 1], P[idx, 2], c=c, s=2.5, alpha=0.6, linewidths=0)
            for s in seg.segments:
                ax.plot(*s.curve_world.T, "k-", lw=2)
                ax.scatter(*s.ends_world.T, c="k", s=12)
            for conn in seg.end_graph.connections:
                ax.plot(*_join_points(seg, conn).T, "r--", lw=1, alpha=max(0.2, conn.probability))
            ax.view_init(elev=el, azim=az)
            for f, m in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid, strict=True):
                f(m - span, m + span)
            ax.set_box_aspect((1, 1, 1), zoom=1.25)
            ax.set_xlabel("x (m)", fontsize=7)
            ax.set_ylabel("y (m)", fontsize=7)
            ax.set_zlabel("z (m)", fontsize=7)
            ax.tick_params(labelsize=6)
            axes.append(ax)
    fig.suptitle(title or f"{kind}s ({len(seg.segments)} segments; grey = unassigned); black: skeleton curves,"
                 " red dashes: end-graph joins", fontsize=10)
    if P.shape[1] == 3:
        fig.subplots_adjust(left=0.0, right=1.0, bottom=0.02, top=0.92, wspace=0.0)
    path = os.fspath(path)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
