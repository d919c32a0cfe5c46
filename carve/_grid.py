"""The voxel grid record.

Index order is ``(i, j, k)`` along world ``(x, y, z)``; arrays have shape
``(nx, ny, nz)``. The centre of voxel ``(i, j, k)`` is
``origin_m + voxel_size_m * (i, j, k)``: ``origin_m`` is the centre of voxel
``(0, 0, 0)``, not a corner.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from capture import EigenbodyError

__all__ = ["VoxelGrid"]


@dataclass(frozen=True, eq=False)
class VoxelGrid:
    """An occupancy grid in the world frame.

    Parameters
    ----------
    origin_m : (3,) float64
        World position (metres) of the centre of voxel (0, 0, 0).
    voxel_size_m : float
        Edge length of a voxel, metres.
    occupancy : (nx, ny, nz) bool
        True where the visual hull holds the voxel centre.
    """

    origin_m: np.ndarray
    voxel_size_m: float
    occupancy: np.ndarray

    def __post_init__(self) -> None:
        origin = np.asarray(self.origin_m, dtype=np.float64).reshape(-1)
        if origin.shape != (3,) or not np.all(np.isfinite(origin)):
            raise EigenbodyError(f"VoxelGrid: origin_m must be 3 finite numbers, got {self.origin_m}")
        size = float(self.voxel_size_m)
        if not np.isfinite(size) or size <= 0:
            raise EigenbodyError(f"VoxelGrid: voxel_size_m must be positive, got {self.voxel_size_m}")
        occ = np.asarray(self.occupancy)
        if occ.ndim != 3:
            raise EigenbodyError(f"VoxelGrid: occupancy must be 3-D, got shape {occ.shape}")
        occ = occ.astype(bool, copy=False)
        object.__setattr__(self, "origin_m", origin)
        object.__setattr__(self, "voxel_size_m", size)
        object.__setattr__(self, "occupancy", occ)

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(self.occupancy.shape)  # type: ignore[return-value]

    @property
    def count(self) -> int:
        """Number of occupied voxels."""
        return int(np.count_nonzero(self.occupancy))

    @property
    def volume_m3(self) -> float:
        return self.count * self.voxel_size_m**3

    @property
    def bounds_m(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi): world box covered by the grid's voxels (outer faces), metres."""
        lo = self.origin_m - 0.5 * self.voxel_size_m
        hi = lo + self.voxel_size_m * np.asarray(self.shape)
        return lo, hi

    def index_to_world(self, ijk: np.ndarray) -> np.ndarray:
        """(n, 3) int indices to (n, 3) float64 world centres (metres)."""
        return self.origin_m + self.voxel_size_m * np.asarray(ijk, dtype=np.float64)

    def world_to_index(self, points_world: np.ndarray) -> np.ndarray:
        """(n, 3) world points to (n, 3) int64 index of the voxel holding each (may be out of range)."""
        p = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
        return np.floor((p - self.origin_m) / self.voxel_size_m + 0.5).astype(np.int64)

    def occupied_indices(self) -> np.ndarray:
        """(n, 3) int64 indices of occupied voxels, in C order of the array."""
        return np.argwhere(self.occupancy).astype(np.int64)

    def occupied_centers(self) -> np.ndarray:
        """(n, 3) float64 world centres (metres) of occupied voxels, same order as ``occupied_indices``."""
        return self.index_to_world(self.occupied_indices())
