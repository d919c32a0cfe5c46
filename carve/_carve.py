"""Carving: the dense per-voxel reference and the exact coarse-to-fine octree."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from capture import EigenbodyError, Rig

from ._params import CarveParams
from ._project import (
    BG,
    FG,
    UNKNOWN,
    UNSEEN,
    axis_coords,
    camera_model,
    cell_status,
    check_silhouettes,
    voxel_votes,
)

__all__ = ["carve_dense", "carve_octree", "grid_for_bounds"]

_DENSE_CHUNK_VOXELS = 1 << 16
_TOP_CELLS_PER_AXIS_LOG2 = 3  # the octree starts with about 8 cells along the longest axis


def grid_for_bounds(
    bounds_m: tuple[np.ndarray, np.ndarray], voxel_size_m: float
) -> tuple[np.ndarray, tuple[int, int, int]]:
    """The voxel grid covering a world box.

    Parameters
    ----------
    bounds_m : ((3,), (3,)) float
        ``(lo, hi)`` corners of the box, world frame, metres.
    voxel_size_m : float

    Returns
    -------
    origin_m : (3,) float64
        Centre of voxel (0, 0, 0): ``lo + voxel_size_m / 2``.
    shape : (nx, ny, nz)
        ``ceil((hi - lo) / voxel_size_m)`` voxels along each axis (at least 1),
        so the grid's outer faces start at ``lo`` and reach ``hi`` or just past it.
    """
    try:
        lo = np.asarray(bounds_m[0], dtype=np.float64).reshape(3)
        hi = np.asarray(bounds_m[1], dtype=np.float64).reshape(3)
    except (TypeError, ValueError, IndexError) as exc:
        raise EigenbodyError(f"bounds_m: expected (lo, hi), two sets of 3 numbers, got {bounds_m!r}") from exc
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi > lo)):
        raise EigenbodyError(
            f"bounds_m: expected finite lo < hi on every axis, got lo={lo.tolist()}, hi={hi.tolist()}"
        )
    n = np.maximum(1, np.ceil((hi - lo) / voxel_size_m - 1e-9)).astype(np.int64)
    if int(np.prod(n)) > 2**31:
        raise EigenbodyError(
            f"bounds_m / voxel_size_m: the grid would have {n.tolist()} voxels; "
            "use larger voxels or tighter bounds"
        )
    return lo + 0.5 * voxel_size_m, (int(n[0]), int(n[1]), int(n[2]))


def _check_grid(origin_m, voxel_size_m, shape):
    origin = np.asarray(origin_m, dtype=np.float64).reshape(3)
    shape = tuple(int(s) for s in shape)
    if len(shape) != 3 or min(shape) < 1:
        raise EigenbodyError(f"shape: expected 3 positive voxel counts, got {shape}")
    if not (np.isfinite(voxel_size_m) and voxel_size_m > 0):
        raise EigenbodyError(f"voxel_size_m: expected a positive number, got {voxel_size_m}")
    return origin, float(voxel_size_m), shape


def _keep(rejects: np.ndarray, views: np.ndarray, params: CarveParams) -> np.ndarray:
    return (rejects <= params.tolerance) & (views >= params.min_views)


def carve_dense(
    rig: Rig,
    silhouettes: Mapping[str, np.ndarray],
    origin_m: np.ndarray,
    voxel_size_m: float,
    shape: tuple[int, int, int],
    params: CarveParams | None = None,
) -> np.ndarray:
    """The reference: test every voxel centre in every camera.

    Parameters
    ----------
    rig : Rig
    silhouettes : mapping camera name -> (h, w) bool
    origin_m : (3,) float
        World centre of voxel (0, 0, 0), metres.
    voxel_size_m : float
    shape : (nx, ny, nz)
    params : CarveParams, optional
        Uses ``outside_image``, ``tolerance`` and ``min_views``.

    Returns
    -------
    (nx, ny, nz) bool
        True where at most ``tolerance`` cameras reject the voxel centre and
        at least ``min_views`` see it (see :func:`carve._project.voxel_votes`).
    """
    params = params or CarveParams()
    masks = check_silhouettes(rig, silhouettes)
    origin, size, shape = _check_grid(origin_m, voxel_size_m, shape)
    xs, ys, zs = (axis_coords(origin, size, shape[a], a) for a in range(3))
    carve_outside = params.outside_image == "carve"
    occ = np.empty(shape, dtype=bool)
    step = max(1, _DENSE_CHUNK_VOXELS // (shape[1] * shape[2]))
    for i0 in range(0, shape[0], step):
        x = xs[i0 : i0 + step, None, None]
        rejects = np.zeros((x.shape[0], shape[1], shape[2]), dtype=np.int16)
        views = np.zeros_like(rejects)
        for cam in rig:
            seen, on = voxel_votes(cam, masks[cam.name], x, ys[None, :, None], zs[None, None, :])
            rejects += ~on if carve_outside else seen & ~on
            views += seen
        occ[i0 : i0 + step] = _keep(rejects, views, params)
    return occ


def _upsample2(a: np.ndarray) -> np.ndarray:
    """(nx, ny, nz) bool -> (2nx, 2ny, 2nz) bool, each voxel copied into its 8 children."""
    nx, ny, nz = a.shape
    # Doubling along the last axis: 0/1 bytes times 0x0101 give two equal bytes.
    b = (a.view(np.uint8).astype(np.uint16) * np.uint16(0x0101)).view(np.uint8)
    b = b.reshape(nx, ny, 2 * nz)
    b = np.repeat(b, 2, axis=1)  # whole rows: contiguous copies
    b = np.repeat(b, 2, axis=0)
    return b.view(bool)


def _paint(out: np.ndarray, cells: np.ndarray, csize: int) -> None:
    """Set every voxel of the cubic cells ``cells`` (cell indices, edge ``csize``) in ``out``."""
    ny, nz = out.shape[1], out.shape[2]
    base = ((cells[:, 0] * csize) * ny + cells[:, 1] * csize) * nz + cells[:, 2] * csize
    o = np.arange(csize)
    offs = ((o[:, None, None] * ny + o[None, :, None]) * nz + o[None, None, :]).reshape(-1)
    out.reshape(-1)[(base[:, None] + offs[None]).reshape(-1)] = True


def _assemble(full_by_level: dict[int, np.ndarray], top: int, padded: tuple[int, int, int]) -> np.ndarray:
    """The occupancy at voxel resolution from the cells found full at each level.

    Coarse levels are upsampled level by level; once the filled cells are few
    compared with the grid, the rest is painted voxel by voxel instead (the
    last doublings of a mostly empty grid cost more than painting it).
    """
    total = int(np.prod(padded))
    grid = np.zeros(tuple(p >> top for p in padded), dtype=bool)
    for level in range(top, -1, -1):
        f = full_by_level.get(level)
        if f is not None and f.size:
            grid[f[:, 0], f[:, 1], f[:, 2]] = True
        if level == 0:
            return grid
        if level <= 3 and np.count_nonzero(grid) * (8**level) * 8 < total:
            out = np.zeros(padded, dtype=bool)
            _paint(out, np.argwhere(grid), 1 << level)
            for lower in range(level - 1, -1, -1):
                f = full_by_level.get(lower)
                if f is not None and f.size:
                    _paint(out, f, 1 << lower)
            return out
        grid = _upsample2(grid)
    return grid


_CHILD_OFFSETS = np.array(
    [[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=np.int64
)


def carve_octree(
    rig: Rig,
    silhouettes: Mapping[str, np.ndarray],
    origin_m: np.ndarray,
    voxel_size_m: float,
    shape: tuple[int, int, int],
    params: CarveParams | None = None,
    stats: dict | None = None,
) -> np.ndarray:
    """Coarse-to-fine carving, with exactly the occupancy of :func:`carve_dense`.

    The grid is covered by cubic cells of ``2**L`` voxels a side. Each camera
    gives each cell a conservative verdict (:func:`carve._project.cell_status`):
    every voxel centre in it is on the silhouette, off it, unseen, or
    undecided. A cell whose decided verdicts already settle the vote is filled
    or dropped whole; the rest split into 8 children, which inherit the
    decided verdicts and re-test only the undecided cameras. Single voxels are
    tested with the same per-voxel code as the dense reference.

    Parameters
    ----------
    Same as :func:`carve_dense`, plus
    stats : dict, optional
        Filled with the number of (cell, camera) tests per level.

    Returns
    -------
    (nx, ny, nz) bool
    """
    import cv2

    params = params or CarveParams()
    masks = check_silhouettes(rig, silhouettes)
    origin, size, shape = _check_grid(origin_m, voxel_size_m, shape)
    cams = list(rig)
    n_cams = len(cams)
    k = params.tolerance
    carve_outside = params.outside_image == "carve"
    shape_arr = np.asarray(shape, dtype=np.int64)
    top = max(0, math.ceil(math.log2(max(shape))) - _TOP_CELLS_PER_AXIS_LOG2)
    top_shape = -(-shape_arr // (1 << top))
    padded = top_shape << top
    integrals = [cv2.integral(masks[c.name].view(np.uint8)) for c in cams]
    models = [camera_model(c) for c in cams]

    def new_rejects(new: np.ndarray) -> np.ndarray:
        return (new == BG) | (new == UNSEEN) if carve_outside else new == BG

    cells = np.argwhere(np.ones(tuple(top_shape), dtype=bool)).astype(np.int64)
    status = np.zeros((cells.shape[0], n_cams), dtype=np.int8)
    # per cell: cameras that reject every centre / are undecided / see every centre
    rej = np.zeros(cells.shape[0], dtype=np.int16)
    unk = np.full(cells.shape[0], n_cams, dtype=np.int16)
    views = np.zeros(cells.shape[0], dtype=np.int16)
    full_by_level: dict[int, np.ndarray] = {}
    tests = {}
    for level in range(top, -1, -1):
        csize = 1 << level
        alive = rej <= k
        n_tests = 0
        if level > 0:
            centres = [
                origin[a] + size * (np.arange(top_shape[a] << (top - level)) * csize + 0.5 * (csize - 1))
                for a in range(3)
            ]
            radius = 0.5 * math.sqrt(3.0) * size * (csize - 1) * (1 + 1e-9)
        else:
            centres = [axis_coords(origin, size, int(padded[a]), a) for a in range(3)]
        for ci, cam in enumerate(cams):
            sel = np.flatnonzero(alive & (status[:, ci] == UNKNOWN))
            if sel.size == 0:
                continue
            n_tests += sel.size
            c = cells[sel]
            x, y, z = centres[0][c[:, 0]], centres[1][c[:, 1]], centres[2][c[:, 2]]
            if level > 0:
                R, t = cam.R, cam.t
                X, Y, Z = (((R[r, 0] * x + R[r, 1] * y) + R[r, 2] * z) + t[r] for r in range(3))
                new = cell_status(cam, models[ci], integrals[ci], X, Y, Z, radius)
            else:
                seen, on = voxel_votes(cam, masks[cam.name], x, y, z, models[ci].distorted)
                new = np.where(on, FG, np.where(seen, BG, UNSEEN)).astype(np.int8)
            status[sel, ci] = new
            r_sel = rej[sel] + new_rejects(new)
            rej[sel] = r_sel
            unk[sel] -= new != UNKNOWN
            views[sel] += (new == FG) | (new == BG)
            alive[sel] = r_sel <= k
        tests[level] = n_tests
        empty = (rej > k) | (views + unk < params.min_views)
        full = ~empty & (rej + unk <= k) & (views >= params.min_views)
        full_by_level[level] = cells[full]
        split = np.flatnonzero(~empty & ~full)
        if level == 0 or split.size == 0:
            break
        # children: 8 per split cell, inheriting its decided verdicts and counts
        cells = (2 * cells[split][:, None, :] + _CHILD_OFFSETS[None]).reshape(-1, 3)
        status = np.repeat(status[split], 8, axis=0)
        rej, unk, views = (np.repeat(a[split], 8) for a in (rej, unk, views))
        if np.any(padded > shape_arr):
            inside = np.all(cells * (csize // 2) < shape_arr, axis=1)
            cells, status = cells[inside], status[inside]
            rej, unk, views = rej[inside], unk[inside], views[inside]

    grid = _assemble(full_by_level, top, tuple(int(p) for p in padded))
    if stats is not None:
        stats["tests_per_level"] = tests
        stats["top_level"] = top
    if padded.tolist() == list(shape):
        return grid
    return np.ascontiguousarray(grid[: shape[0], : shape[1], : shape[2]])
