"""One frame: bounds, carving, clean-up and quality figures."""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from capture import Rig

from ._bounds import bounds_or_reason, empty_cameras
from ._carve import carve_dense, carve_octree, grid_for_bounds
from ._cleanup import clean_masks, clean_occupancy, reprojection_iou, surface_mask
from ._grid import VoxelGrid
from ._params import CarveParams
from ._project import check_silhouettes

__all__ = ["CarveResult", "carve_frame"]


@dataclass(frozen=True, eq=False)
class CarveResult:
    """The visual hull of one frame and its quality figures.

    Attributes
    ----------
    grid : VoxelGrid
        The carved (and cleaned) occupancy. Empty, never missing, when carving
        found nothing.
    ok : bool
        False when the grid is empty; ``message`` says why.
    message : str
        What happened, e.g. which camera's empty silhouette emptied the grid.
    reprojection_iou : mapping camera name -> float
        IoU of the projected voxels with each silhouette (empty when not computed).
    volume_m3 : float
    n_voxels : int
    cleanup : mapping
        What the clean-up removed and filled (see :func:`carve._cleanup.clean_occupancy`);
        also ``voxels_carved``, the count before clean-up.
    timings_s : mapping
        Seconds per step: ``bounds``, ``carve``, ``cleanup``, ``iou``, ``total``.
    bounds_m : ((3,), (3,)) float64
        The world box that was carved.
    params : CarveParams
    """

    grid: VoxelGrid
    ok: bool
    message: str
    reprojection_iou: Mapping[str, float]
    volume_m3: float
    n_voxels: int
    cleanup: Mapping
    timings_s: Mapping[str, float]
    bounds_m: tuple[np.ndarray, np.ndarray]
    params: CarveParams

    def figures(self) -> dict:
        """The quality figures as a JSON-ready dict."""
        iou = dict(self.reprojection_iou)
        return {
            "ok": self.ok,
            "message": self.message,
            "n_voxels": self.n_voxels,
            "volume_m3": self.volume_m3,
            "voxel_size_m": self.grid.voxel_size_m,
            "shape": list(self.grid.shape),
            "origin_m": self.grid.origin_m.tolist(),
            "bounds_m": [np.asarray(b).tolist() for b in self.bounds_m],
            "reprojection_iou": iou,
            "reprojection_iou_mean": float(np.mean(list(iou.values()))) if iou else None,
            "reprojection_iou_min": float(min(iou.values())) if iou else None,
            "cleanup": dict(self.cleanup),
            "timings_s": dict(self.timings_s),
        }


def _empty_result(bounds, params, message, timings) -> CarveResult:
    if bounds is None:
        origin, shape = np.zeros(3), (1, 1, 1)
        bounds = (origin - params.voxel_size_m / 2, origin + params.voxel_size_m / 2)
    else:
        origin, shape = grid_for_bounds(bounds, params.voxel_size_m)
    grid = VoxelGrid(origin, params.voxel_size_m, np.zeros(shape, dtype=bool))
    return CarveResult(
        grid, False, message, MappingProxyType({}), 0.0, 0,
        MappingProxyType({"voxels_carved": 0}), MappingProxyType(timings),
        (np.asarray(bounds[0], float), np.asarray(bounds[1], float)), params,
    )


def carve_frame(
    rig: Rig,
    silhouettes: Mapping[str, np.ndarray],
    params: CarveParams | None = None,
    bounds_m: tuple[np.ndarray, np.ndarray] | None = None,
) -> CarveResult:
    """Carve one frame's silhouettes into a voxel grid.

    A voxel is kept when its centre projects onto the silhouette in every
    camera that sees it (at most ``params.tolerance`` cameras may reject it,
    and at least ``params.min_views`` must see it), using the full
    calibration, distortion included.

    Parameters
    ----------
    rig : Rig
    silhouettes : mapping camera name -> (h, w) bool
        One mask per camera, of its image size.
    params : CarveParams, optional
    bounds_m : ((3,), (3,)) float, optional
        World box to carve (metres); default :func:`compute_bounds` with
        ``params.margin_m``.

    Returns
    -------
    CarveResult
        ``ok=False`` with an empty grid and a message when nothing survives
        (an empty silhouette, cones that do not meet); never raises for that.

    Raises
    ------
    EigenbodyError
        A missing mask, a mask of the wrong size, invalid bounds.
    """
    params = params or CarveParams()
    t0 = time.perf_counter()
    timings: dict[str, float] = {}
    masks = check_silhouettes(rig, silhouettes)
    mask_report: dict = {}
    if params.mask_speck_px or params.mask_pinhole_px:
        masks, mask_report = clean_masks(masks, params)
    empty = empty_cameras(rig, masks)
    note = ""
    if bounds_m is None:
        bounds, reason = bounds_or_reason(rig, masks, params.margin_m, params)
        if bounds is not None:
            note = reason
        if bounds is None and len(empty) > params.tolerance:
            # a grid the size of what the other cameras see, for the record
            others = {n: m for n, m in masks.items() if n not in empty}
            if len(others) >= 2:
                sub = rig.subset(others)
                bounds = bounds_or_reason(sub, others, params.margin_m, CarveParams(
                    outside_image=params.outside_image))[0]
            timings["bounds"] = time.perf_counter() - t0
            timings["total"] = timings["bounds"]
            return _empty_result(bounds, params, reason, timings)
        if bounds is None:
            timings["bounds"] = timings["total"] = time.perf_counter() - t0
            return _empty_result(None, params, reason, timings)
    else:
        origin, _ = grid_for_bounds(bounds_m, params.voxel_size_m)  # validates
        bounds = (np.asarray(bounds_m[0], float).reshape(3), np.asarray(bounds_m[1], float).reshape(3))
    timings["bounds"] = time.perf_counter() - t0

    t = time.perf_counter()
    origin, shape = grid_for_bounds(bounds, params.voxel_size_m)
    carve = carve_octree if params.method == "octree" else carve_dense
    occ = carve(rig, masks, origin, params.voxel_size_m, shape, params)
    timings["carve"] = time.perf_counter() - t
    n_carved = int(np.count_nonzero(occ))

    t = time.perf_counter()
    occ, report = clean_occupancy(occ, params)
    report["voxels_carved"] = n_carved
    report.update(mask_report)
    timings["cleanup"] = time.perf_counter() - t
    grid = VoxelGrid(origin, params.voxel_size_m, occ)

    t = time.perf_counter()
    iou: dict[str, float] = {}
    if params.reprojection_iou:
        surf = grid.index_to_world(np.argwhere(surface_mask(occ)))
        iou, _ = reprojection_iou(rig, masks, surf, params.voxel_size_m)
    timings["iou"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t0

    n = grid.count
    if n:
        ok, message = True, f"carved {n} voxels ({grid.volume_m3:.4g} m^3)"
    else:
        ok = False
        if len(empty) > params.tolerance:
            message = (
                f"the silhouette of camera(s) {', '.join(empty)} is empty, so "
                "every voxel it sees is removed; the grid is empty"
            )
        else:
            message = (
                "no voxel centre projects into every silhouette: the grid is empty "
                "(check the calibration, the masks and the bounds)"
            )
    if note:
        message = f"{message}; {note}"
    return CarveResult(
        grid, ok, message, MappingProxyType(iou), grid.volume_m3, n,
        MappingProxyType(report), MappingProxyType(timings), bounds, params,
    )
