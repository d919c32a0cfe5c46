"""A picture of a voxel grid (matplotlib, Agg backend; imported lazily)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ._cleanup import surface_mask
from ._grid import VoxelGrid

__all__ = ["render_grid_png"]

_MAX_POINTS = 40000


def render_grid_png(grid: VoxelGrid, path: str | os.PathLike, title: str = "") -> Path:
    """Draw the surface voxels in 3-D and the occupancy seen along x, y and z.

    Parameters
    ----------
    grid : VoxelGrid
    path : path
        PNG file to write.
    title : str
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    surf = np.argwhere(surface_mask(grid.occupancy))
    if surf.shape[0] > _MAX_POINTS:
        surf = surf[np.random.default_rng(0).choice(surf.shape[0], _MAX_POINTS, replace=False)]
    pts = grid.index_to_world(surf)
    fig = plt.figure(figsize=(14, 5))
    gs = fig.add_gridspec(1, 4, width_ratios=(1.6, 1, 1, 1))
    ax = fig.add_subplot(gs[0, 0], projection="3d")
    if pts.shape[0]:
        ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], c=pts[:, 2], s=1.5, cmap="viridis",
                   depthshade=True, linewidths=0)
        lo, hi = pts.min(0), pts.max(0)
        mid, half = (lo + hi) / 2, (hi - lo).max() / 2 + grid.voxel_size_m
        ax.set_xlim(mid[0] - half, mid[0] + half)
        ax.set_ylim(mid[1] - half, mid[1] + half)
        ax.set_zlim(mid[2] - half, mid[2] + half)
        ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(f"{grid.count} voxels of {grid.voxel_size_m * 100:.3g} cm")
    lo_m, hi_m = grid.bounds_m
    for i, (axis, (a, b)) in enumerate(((0, (1, 2)), (1, (0, 2)), (2, (0, 1)))):
        sub = fig.add_subplot(gs[0, i + 1])
        depth = grid.occupancy.sum(axis=axis).T  # rows: second remaining axis
        sub.imshow(depth, origin="lower", cmap="magma",
                   extent=(lo_m[a], hi_m[a], lo_m[b], hi_m[b]), interpolation="nearest")
        names = "xyz"
        sub.set_xlabel(f"{names[a]} (m)")
        sub.set_ylabel(f"{names[b]} (m)")
        sub.set_title(f"voxels along {names[axis]}")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
