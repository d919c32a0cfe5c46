"""Part labels per node and per voxel.

Nodes of the chains the best candidate assigns take that part's label.
Nodes no chain holds (junction voxels, which segmentation leaves unassigned,
and small left-out pieces) take the label of the nearest labelled node
*through the voxel graph* (geodesic, multi-source Dijkstra over the 26- or
8-neighbourhood of the node grid indices), up to a geodesic distance of
``fill_max_distance_ratio * stature``. Going through the graph, not straight
lines, keeps a hand resting on the hip from claiming hip voxels. Long
left-out segments keep label 0: they are reported, not guessed.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from capture import EigenbodyError
from segment import Segmentation

from ._model import BodyModel
from ._params import RegisterParams
from ._records import Candidate, Registration

__all__ = ["fill_labels", "label_volume", "node_graph", "proximal_fill"]


def node_graph(node_index: np.ndarray, spacing_m: float = 1.0):
    """Sparse (n, n) graph joining nodes whose grid indices are neighbours (full neighbourhood).

    Edge weights are the centre-to-centre distances (``spacing_m`` times the
    index offset's length).
    """
    idx = np.asarray(node_index, np.int64)
    n, k = idx.shape
    lo = idx.min(axis=0)
    rel = idx - lo
    shape = rel.max(axis=0) + 3
    lut = np.full(tuple(shape), -1, np.int64)
    lut[tuple((rel + 1).T)] = np.arange(n)
    rows, cols, w = [], [], []
    for off in itertools.product((-1, 0, 1), repeat=k):
        off = np.array(off)
        # half of the offsets: the graph is made symmetric below
        nz = np.flatnonzero(off)
        if len(nz) == 0 or off[nz[0]] < 0:
            continue
        nb = lut[tuple((rel + 1 + off).T)]
        ok = nb >= 0
        rows.append(np.flatnonzero(ok))
        cols.append(nb[ok])
        w.append(np.full(int(ok.sum()), spacing_m * float(np.linalg.norm(off))))
    r = np.concatenate(rows) if rows else np.zeros(0, np.int64)
    c = np.concatenate(cols) if cols else np.zeros(0, np.int64)
    ww = np.concatenate(w) if w else np.zeros(0)
    g = coo_matrix((np.concatenate([ww, ww]), (np.concatenate([r, c]), np.concatenate([c, r]))),
                   shape=(n, n)).tocsr()
    return g


def _spacing(seg: Segmentation) -> float:
    idx = np.asarray(seg.node_index, np.float64)
    pts = np.asarray(seg.points_world, np.float64)
    if len(idx) < 2:
        return 1.0
    d_idx = idx - idx[0]
    j = int(np.argmax(np.linalg.norm(d_idx, axis=1)))
    n = np.linalg.norm(d_idx[j])
    if n == 0:
        return 1.0
    return float(np.linalg.norm(pts[j, : pts.shape[1]] - pts[0]) / n)


def fill_labels(seg: Segmentation, model: BodyModel, cand: Candidate, part_nodes: dict,
                stature_m: float, params: RegisterParams, split_from=None):
    """(n,) uint8 labels as *model part index + 1* (not yet renamed left/right), and fill info.

    ``split_from`` (segment id -> id of the input segment it was cut from, see
    ``register._split``) lets a left-out piece of a chain that register itself
    cut at a T-junction be filled whatever its length: the other piece of the
    same input segment plays a part, so the remainder is that part's
    neighbourhood (typically the pelvis below a leg's junction), not an
    unexplained structure.
    """
    n = seg.n_nodes
    lab = np.zeros(n, np.uint8)
    index = {name: i + 1 for i, name in enumerate(model.part_names)}
    for name, nodes in part_nodes.items():
        lab[nodes] = index[name]
    fillable = lab == 0
    leftover = cand.terms.get("leftover", {})
    absorbed = 0
    used_origins = set()
    if split_from is not None:
        for terms in cand.terms.get("parts", {}).values():
            used_origins.update(split_from[int(x)] for x in terms.get("segments", ()))
    status = {}
    for sid in leftover:
        s = seg.segments[sid]
        cut_piece = split_from is not None and split_from[int(sid)] in used_origins
        if s.length_m > params.absorb_max_length_ratio * stature_m and not cut_piece:
            fillable[np.asarray(s.nodes, np.int64)] = False
            status[int(sid)] = "unlabelled"
        else:
            absorbed += 1
            status[int(sid)] = "absorbed"
    info = {"filled_nodes": 0, "unlabelled_nodes": int(np.count_nonzero(lab == 0)),
            "absorbed_segments": absorbed, "leftover": status}
    if not fillable.any() or not (lab > 0).any():
        return lab, info
    spacing = _spacing(seg)
    g = node_graph(seg.node_index, spacing)
    sources = np.flatnonzero(lab > 0)
    limit = params.fill_max_distance_ratio * stature_m
    dist, _pred, src = dijkstra(g, directed=False, indices=sources, min_only=True,
                                return_predecessors=True, limit=limit)
    ok = fillable & np.isfinite(dist) & (src >= 0)
    lab[ok] = lab[src[ok]]
    info["filled_nodes"] = int(np.count_nonzero(ok))
    info["unlabelled_nodes"] = int(np.count_nonzero(lab == 0))
    names = model.part_names
    for sid, how in status.items():
        if how == "absorbed":  # into the part most of its nodes took (or none, beyond the reach)
            got = lab[np.asarray(seg.segments[sid].nodes, np.int64)]
            got = got[got > 0]
            status[sid] = f"absorbed into {names[int(np.bincount(got).argmax()) - 1]}" if len(got) \
                else "unlabelled (beyond the fill distance)"
    return lab, info


def label_volume(grid, segmentation: Segmentation, registration: Registration) -> np.ndarray:
    """Part label per voxel of ``grid``.

    Parameters
    ----------
    grid : carve.VoxelGrid
        The grid the segmentation was computed on.
    segmentation : segment.Segmentation
        Its nodes' ``node_index`` are (i, j, k) indices into ``grid``.
    registration : Registration

    Returns
    -------
    (nx, ny, nz) uint8
        ``capture.PART_IDS`` (or the model's label ids); 0 = background,
        unassigned, or a voxel the segmentation did not process (a dropped
        component).
    """
    shape = tuple(np.asarray(grid.occupancy).shape)
    idx = np.asarray(segmentation.node_index, np.int64)
    labels = np.asarray(registration.labels)
    if idx.ndim != 2 or idx.shape[1] != 3:
        raise EigenbodyError(f"label_volume: segmentation.node_index must be (n, 3) voxel indices, "
                             f"found shape {idx.shape}")
    if labels.shape != (idx.shape[0],):
        raise EigenbodyError(f"label_volume: registration.labels has shape {labels.shape}, expected "
                             f"({idx.shape[0]},) (one per segmentation node): wrong segmentation?")
    if len(idx) and (idx.min() < 0 or np.any(idx.max(axis=0) >= np.array(shape))):
        raise EigenbodyError(f"label_volume: node indices fall outside grid of shape {shape}: "
                             "was the segmentation computed on this grid?")
    vol = np.zeros(shape, np.uint8)
    vol[tuple(idx.T)] = labels.astype(np.uint8)
    return vol


def proximal_fill(seg: Segmentation, labels: np.ndarray, model: BodyModel, parts_terms: dict,
                  skeleton: dict, stature_m: float, params: RegisterParams) -> tuple[np.ndarray, dict]:
    """Folded-limb label fill (``RegisterParams.proximal_fill``).

    Parameters
    ----------
    seg : Segmentation
        The segmentation registered (its nodes are those ``labels`` refers to).
    labels : (n,) uint8
        Node labels (model label ids, 0 = unassigned) after the junction refinement.
    parts_terms : dict part name -> dict
        ``Candidate.terms["parts"]`` of the registration (``z_length``, ``z_thickness``).
    skeleton : dict part name -> (s, 3) float64
        Skeleton curves, proximal to distal, world metres.
    stature_m : float
        The registration's stature, metres.

    Returns
    -------
    labels : (n,) uint8
        A copy with, for each part that qualifies, the root-labelled nodes within
        ``PartSpec.proximal_fill_ratio * stature_m`` (through the voxel graph) of
        its skeleton's proximal end relabelled as the part.
    info : dict part name -> int
        Nodes relabelled per part (parts that qualified).
    """
    out = np.array(labels, np.uint8, copy=True)
    info: dict[str, int] = {}
    if not params.proximal_fill or not np.isfinite(stature_m) or stature_m <= 0:
        return out, info
    ids = model.label_ids
    root_id = ids[model.root.name]
    graph = None
    for spec in model.parts[1:]:
        t = parts_terms.get(spec.name)
        if spec.proximal_fill_ratio is None or t is None or spec.name not in skeleton:
            continue
        if not (t["z_length"] <= -params.proximal_fill_min_shortfall_z
                and t["z_thickness"] <= params.proximal_fill_max_z_thickness):
            continue
        if graph is None:
            graph = node_graph(seg.node_index, _spacing(seg))
        pts = np.asarray(seg.points_world, np.float64)
        src = int(np.argmin(np.linalg.norm(pts - np.asarray(skeleton[spec.name][0]), axis=1)))
        reach = spec.proximal_fill_ratio * stature_m
        d = dijkstra(graph, indices=src, limit=reach)
        take = (d <= reach) & (labels == root_id)
        out[take] = ids[spec.name]
        info[spec.name] = int(take.sum())
    return out, info
