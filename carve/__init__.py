"""carve: space carving of calibrated silhouettes into a voxel grid."""

from ._grid import VoxelGrid

__all__ = ["VoxelGrid"]
