"""Records produced by the segment stage (the contract read by register and eigenbody).

All positions are in the world frame, metres, unless a name says otherwise
(``_eig`` = Laplacian eigenspace coordinates, unitless).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Segment", "ChainEnd", "EndConnection", "EndGraph", "Segmentation"]


@dataclass(frozen=True, eq=False)
class Segment:
    """One 1-D chain grown in eigenspace.

    Attributes
    ----------
    segment_id : int
        Index into ``Segmentation.segments``; nodes carry it in ``segment_id``.
    seg_type : int
        1 = one end free (grown from an end), 2 = both ends attached (grown both
        ways from the middle; a possible loop-back, breakable at either end).
    nodes : (m,) int64
        Indices into the segmentation's node arrays.
    site_t : (m,) float64
        Site value of each node along the chain, increasing from end 0 to end 1.
    curve_world : (s, 3) float64
        The 3-D skeleton curve sampled from end 0 to end 1 (metres).
    curve_t : (s,) float64
        Site values of ``curve_world`` samples.
    length_m : float
        Arc length of ``curve_world``.
    thickness_m : (s,) float64
        Thickness profile: median distance of the chain's voxels to the curve,
        per curve sample.
    mean_thickness_m : float
    ends_world : (2, 3) float64
        The curve's two end points (end 0 at min t, end 1 at max t).
    ends_eig : (2, d) float64
        The same ends in eigenspace (units of ``Segmentation.embedding``): the
        mean embedding of the 10 % of the chain's nodes at each end.
    """

    segment_id: int
    seg_type: int
    nodes: np.ndarray
    site_t: np.ndarray
    curve_world: np.ndarray
    curve_t: np.ndarray
    length_m: float
    thickness_m: np.ndarray
    mean_thickness_m: float
    ends_world: np.ndarray
    ends_eig: np.ndarray


@dataclass(frozen=True)
class ChainEnd:
    """End ``end`` (0 or 1) of segment ``segment_id``."""

    segment_id: int
    end: int


@dataclass(frozen=True)
class EndConnection:
    """A possible joint between two chain ends, with its probability in [0, 1].

    ``distance_world_m`` and ``distance_eig`` are the distances between the two
    ends in 3-D and in eigenspace (the latter scaled by sqrt(n), see
    ``docs/segment.md``); ``gap_world_m`` is the 3-D distance less the two
    chains' thicknesses at those ends (the gap between the end caps; 0 when
    they overlap), from which the probability is computed.

    ``side_arc_m`` is NaN for a join of two end caps. For a side join (``a``'s
    end cap touches ``b``'s nodes away from ``b``'s curve end: an arm meeting
    the trunk at its side) it is the arc length (metres) along ``b``'s curve
    from ``b``'s end ``b.end`` to the curve point nearest ``a``'s end;
    ``gap_world_m`` is then the distance from ``a``'s end to ``b``'s nearest
    node less ``a``'s end thickness.
    """

    a: ChainEnd
    b: ChainEnd
    probability: float
    distance_world_m: float
    distance_eig: float
    gap_world_m: float = float("nan")
    side_arc_m: float = float("nan")


@dataclass(frozen=True, eq=False)
class EndGraph:
    """The graph of chain ends (paper Section 2.3).

    Attributes
    ----------
    connections : tuple of EndConnection
        Every pair of ends closer than the threshold, with its probability.
    breakable : tuple of bool
        Per segment: True for Type 2 segments, which may be broken at either end.
    """

    connections: tuple[EndConnection, ...]
    breakable: tuple[bool, ...]

    def probability(self, a: ChainEnd, b: ChainEnd) -> float:
        """Connection probability of two ends (0 if they are not joined)."""
        for c in self.connections:
            if (c.a == a and c.b == b) or (c.a == b and c.b == a):
                return c.probability
        return 0.0


@dataclass(frozen=True, eq=False)
class Segmentation:
    """The result of :func:`segment.segment_grid`.

    Attributes
    ----------
    ok : bool
        False when no 1-D structure was found; ``message`` says why.
    message : str
        Human-readable summary (counts, components dropped, why it stopped).
    node_index : (n, k) int64
        Grid index of each node (k = 3 for voxels, 2 for pixels). Only the
        largest connected component is processed and held here.
    points_world : (n, k) float64
        Node positions (voxel centres, metres).
    embedding : (n, d) float64
        Laplacian eigenmap, ``Y^T Y = I``.
    eigenvalues : (d,) float64
        The d smallest non-zero eigenvalues of L = D - W.
    segment_id : (n,) int64
        Segment of each node, -1 = unassigned.
    site_t : (n,) float64
        Site value of each node along its segment (NaN when unassigned).
    segments : tuple of Segment
    end_graph : EndGraph
    dropped_components : tuple of int
        Node counts of the connected components that were not processed.
    info : dict
        Solver used, residuals, timings (seconds), parameters.
    core : Segmentation or None
        The chains as grown, before the junction re-decision moved voxels
        between limb chains and the trunk (``SegmentParams.fork_chains``,
        ``junction_solids``): the same nodes, embedding and segment ids, with
        the node assignment, site values, segments (curves, lengths,
        thicknesses) and end graph of the chains before it. None when nothing
        was moved. Register fits its geometry on it (``register.register``).
    """

    ok: bool
    message: str
    node_index: np.ndarray
    points_world: np.ndarray
    embedding: np.ndarray
    eigenvalues: np.ndarray
    segment_id: np.ndarray
    site_t: np.ndarray
    segments: tuple[Segment, ...]
    end_graph: EndGraph
    dropped_components: tuple[int, ...] = ()
    info: dict = field(default_factory=dict)
    core: Segmentation | None = None

    @property
    def n_nodes(self) -> int:
        return int(self.node_index.shape[0])

    def segment_type(self) -> np.ndarray:
        """(n,) int8: the type (1 or 2) of each node's segment, 0 when unassigned."""
        out = np.zeros(self.n_nodes, np.int8)
        for s in self.segments:
            out[s.nodes] = s.seg_type
        return out
