"""segment: voxel neighbourhood graph, Laplacian eigenmap, spline growing, chain-end graph."""

from ._records import ChainEnd, EndConnection, EndGraph, Segment, Segmentation

__all__ = ["Segment", "ChainEnd", "EndConnection", "EndGraph", "Segmentation"]
