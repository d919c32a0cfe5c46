"""carve: space carving of calibrated silhouettes into a voxel grid.

``carve_frame(rig, silhouettes, params)`` gives a :class:`CarveResult` holding a
:class:`VoxelGrid`. The octree method gives exactly the occupancy of the dense
per-voxel reference, only faster. Imports no rendering code.
"""

from ._bounds import compute_bounds
from ._carve import carve_dense, carve_octree, grid_for_bounds
from ._cleanup import clean_masks, clean_occupancy, reprojection_iou, surface_mask
from ._frame import CarveResult, carve_frame
from ._grid import VoxelGrid
from ._params import CarveParams
from ._phases import grid_phase_bounds, grid_phase_params, grid_phase_shift_m
from ._plot import render_grid_png

__all__ = [
    "VoxelGrid",
    "CarveParams",
    "CarveResult",
    "carve_frame",
    "compute_bounds",
    "grid_for_bounds",
    "carve_dense",
    "carve_octree",
    "clean_masks",
    "clean_occupancy",
    "reprojection_iou",
    "surface_mask",
    "render_grid_png",
    "grid_phase_shift_m",
    "grid_phase_params",
    "grid_phase_bounds",
]
