"""segment: voxel neighbourhood graph, Laplacian eigenmap, spline growing, chain-end graph.

The method is Section 2 of Sundaresan & Chellappa; ``docs/segment.md`` describes
it as implemented, every parameter, and each departure from the paper.
"""

from ._eigen import eigen_residuals, laplacian, laplacian_eigenmap
from ._graph import build_graph, connected_components
from ._params import SegmentParams
from ._plot import plot_eigenspace, plot_segments_3d
from ._records import ChainEnd, EndConnection, EndGraph, Segment, Segmentation
from ._segment import build_end_graph, build_segment, local_thin_mask, segment_grid, segment_nodes

__all__ = [
    "SegmentParams",
    "build_graph",
    "connected_components",
    "laplacian",
    "laplacian_eigenmap",
    "eigen_residuals",
    "segment_grid",
    "segment_nodes",
    "build_end_graph",
    "build_segment",
    "local_thin_mask",
    "plot_eigenspace",
    "plot_segments_3d",
    "Segment",
    "ChainEnd",
    "EndConnection",
    "EndGraph",
    "Segmentation",
]
