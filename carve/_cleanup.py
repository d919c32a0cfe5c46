"""Clean-up of a carved occupancy, and its reprojection into the cameras."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from capture import Rig

from ._params import CarveParams

__all__ = ["clean_masks", "clean_occupancy", "reprojection_iou", "surface_mask"]

# Background connectivity complementary to the foreground's (6 <-> 26, 18 -> 6).
_BACKGROUND_CONNECTIVITY = {1: 3, 2: 1, 3: 1}
# A surface voxel is drawn as a disc of this radius, in voxel edges: just over
# s / sqrt(2), so that the discs of a face of voxels leave no pinholes.
_SPLAT_RADIUS_VOXELS = 0.75
_MAX_SPLAT_PX = 12


def clean_masks(masks: Mapping[str, np.ndarray], params: CarveParams) -> tuple[dict[str, np.ndarray], dict]:
    """Drop specks from, and fill pinholes in, each silhouette before carving.

    Parameters
    ----------
    masks : mapping camera name -> (h, w) bool
    params : CarveParams
        ``mask_speck_px``: foreground components (8-connected) of fewer
        pixels than this are dropped, unless a mask has nothing else;
        ``mask_pinhole_px``: background components (4-connected) not touching
        the image border, of at most this many pixels and at least
        ``mask_pinhole_depth_px`` deep, are filled. 0 disables each.

    Returns
    -------
    masks : dict camera name -> (h, w) bool
        New arrays where something changed, the inputs otherwise (never modified).
    report : dict
        ``mask_specks_removed``, ``mask_speck_px_removed``,
        ``mask_pinholes_filled``, ``mask_pinhole_px_filled`` (sums over the cameras).
    """
    import cv2

    out: dict[str, np.ndarray] = {}
    rep = {"mask_specks_removed": 0, "mask_speck_px_removed": 0,
           "mask_pinholes_filled": 0, "mask_pinhole_px_filled": 0}
    for name, m in masks.items():
        m = np.asarray(m, dtype=bool)
        if params.mask_speck_px and m.any():
            n, lab, st, _ = cv2.connectedComponentsWithStats(m.view(np.uint8), connectivity=8)
            area = st[:, cv2.CC_STAT_AREA]
            small = np.flatnonzero(area[1:] < params.mask_speck_px) + 1
            if 0 < small.size < n - 1:  # something is left
                drop = np.zeros(n, bool)
                drop[small] = True
                m = m & ~drop[lab]
                rep["mask_specks_removed"] += int(small.size)
                rep["mask_speck_px_removed"] += int(area[small].sum())
        if params.mask_pinhole_px and m.any():
            # enclosed holes lie inside the subject's bounding box: label the background of the
            # box, framed by a one-pixel ring of background that stands for everything outside it
            vv, uu = np.nonzero(m)
            box = np.s_[vv.min() : vv.max() + 1, uu.min() : uu.max() + 1]
            bg = np.pad(~m[box], 1, constant_values=True).view(np.uint8)
            n, lab, st, _ = cv2.connectedComponentsWithStats(bg, connectivity=4)
            area = st[:, cv2.CC_STAT_AREA]
            inner = area <= params.mask_pinhole_px
            inner[lab[0, 0]] = False  # the frame: the outside
            inner[0] = False  # label 0 is the foreground
            if inner.any() and params.mask_pinhole_depth_px > 0:
                # depth: the largest distance (pixel centres) from a hole pixel to the subject
                dist = cv2.distanceTransform(bg, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
                for k in np.flatnonzero(inner):
                    if dist[lab == k].max() < params.mask_pinhole_depth_px:
                        inner[k] = False
            if inner.any():
                m = m.copy()
                m[box] |= inner[lab[1:-1, 1:-1]]
                rep["mask_pinholes_filled"] += int(inner.sum())
                rep["mask_pinhole_px_filled"] += int(area[inner].sum())
        out[name] = m
    return out, rep


def clean_occupancy(occupancy: np.ndarray, params: CarveParams) -> tuple[np.ndarray, dict]:
    """Remove small components and fill internal holes.

    Parameters
    ----------
    occupancy : (nx, ny, nz) bool
    params : CarveParams
        ``keep_components``, ``min_component_voxels``, ``connectivity`` and
        ``fill_holes``.

    Returns
    -------
    occupancy : (nx, ny, nz) bool
    report : dict
        ``components`` (found), ``components_removed``, ``voxels_removed``,
        ``removed_component_sizes`` (largest first, at most 20),
        ``holes_filled`` (cavities) and ``voxels_filled``.
    """
    from scipy import ndimage

    occ = np.asarray(occupancy, dtype=bool)
    report = {
        "components": 0,
        "components_removed": 0,
        "voxels_removed": 0,
        "removed_component_sizes": [],
        "holes_filled": 0,
        "voxels_filled": 0,
    }
    if not occ.any():
        return occ.copy(), report
    # Work inside the occupied box (plus one voxel, so the outside is connected).
    nz = [np.flatnonzero(occ.any(axis=tuple(b for b in range(3) if b != a))) for a in range(3)]
    lo = [max(0, int(n[0]) - 1) for n in nz]
    hi = [min(occ.shape[a], int(nz[a][-1]) + 2) for a in range(3)]
    box = tuple(slice(lo[a], hi[a]) for a in range(3))
    sub = occ[box].copy()
    structure = ndimage.generate_binary_structure(3, params.connectivity)
    labels, n = ndimage.label(sub, structure)
    sizes = np.bincount(labels.ravel(), minlength=n + 1)[1:]
    report["components"] = int(n)
    if params.keep_components == "largest":
        keep = np.zeros(n, dtype=bool)
        keep[int(np.argmax(sizes))] = True
    elif params.keep_components == "min_size":
        keep = sizes >= params.min_component_voxels
    else:
        keep = np.ones(n, dtype=bool)
    if not keep.all():
        sub = np.concatenate([[False], keep])[labels]
        removed = np.sort(sizes[~keep])[::-1]
        report["components_removed"] = int(removed.size)
        report["voxels_removed"] = int(removed.sum())
        report["removed_component_sizes"] = [int(s) for s in removed[:20]]
    if params.fill_holes and sub.any():
        bg_structure = ndimage.generate_binary_structure(3, _BACKGROUND_CONNECTIVITY[params.connectivity])
        padded = np.pad(~sub, 1, constant_values=True)
        bg_labels, n_bg = ndimage.label(padded, bg_structure)
        outside = bg_labels[0, 0, 0]
        holes = (bg_labels != outside) & (bg_labels > 0)
        holes = holes[1:-1, 1:-1, 1:-1]
        report["holes_filled"] = int(n_bg - 1)
        report["voxels_filled"] = int(np.count_nonzero(holes))
        sub |= holes
    out = np.zeros_like(occ)
    out[box] = sub
    return out, report


def surface_mask(occupancy: np.ndarray) -> np.ndarray:
    """(nx, ny, nz) bool: occupied voxels with at least one empty face neighbour.

    The cubes of these voxels hold every face of the occupied volume's
    boundary, so they alone decide its silhouette in any view.
    """
    occ = np.asarray(occupancy, dtype=bool)
    padded = np.pad(occ, 1, constant_values=False)
    interior = padded[1:-1, 1:-1, 1:-1].copy()
    for a in range(3):
        for s in (0, 2):
            sl = [slice(1, -1)] * 3
            sl[a] = slice(s, s + occ.shape[a])
            interior &= padded[tuple(sl)]
    return occ & ~interior


def reprojection_iou(
    rig: Rig,
    silhouettes: Mapping[str, np.ndarray],
    centres_world: np.ndarray,
    voxel_size_m: float,
) -> tuple[dict[str, float], dict[str, np.ndarray]]:
    """Project voxels into each camera and compare with its silhouette.

    Each voxel (in practice the surface voxels) is drawn as a disc centred on
    the projection of its centre, of radius ``0.75 * voxel_size_m`` at its
    depth (in pixels, at most 12): just over the half-diagonal of a face, so
    that a wall of voxels projects without pinholes.

    Parameters
    ----------
    rig : Rig
    silhouettes : mapping camera name -> (h, w) bool
    centres_world : (n, 3) float64
        Voxel centres, world frame, metres.
    voxel_size_m : float

    Returns
    -------
    iou : dict camera name -> float
        ``|projection & silhouette| / |projection | silhouette|``; 1.0 when both are empty.
    projections : dict camera name -> (h, w) bool
    """
    iou, proj = {}, {}
    pts = np.asarray(centres_world, dtype=np.float64).reshape(-1, 3)
    for cam in rig:
        sil = np.asarray(silhouettes[cam.name], dtype=bool)
        img = np.zeros((cam.height, cam.width), dtype=bool)
        if pts.shape[0]:
            pix, z = cam.project(pts, return_depth=True)
            front = z > 1e-9
            pix, z = pix[front], z[front]
            f = float(np.sqrt(abs(np.linalg.det(cam.K[:2, :2]))))
            r = np.minimum(_SPLAT_RADIUS_VOXELS * voxel_size_m * f / z, _MAX_SPLAT_PX)
            r_max = float(r.max()) if r.size else 0.0
            b = int(np.floor(r_max + 0.5))
            off = np.arange(-b, b + 1)
            ou, ov = np.meshgrid(off, off)
            ou, ov = ou.ravel(), ov.ravel()
            # a point lies within half a pixel of its pixel's centre: skip offsets out of reach
            reach = np.maximum(np.abs(ou) - 0.5, 0) ** 2 + np.maximum(np.abs(ov) - 0.5, 0) ** 2
            ou, ov = ou[reach <= r_max * r_max], ov[reach <= r_max * r_max]
            cu = np.floor(pix[:, 0] + 0.5).astype(np.int64)
            cv = np.floor(pix[:, 1] + 0.5).astype(np.int64)
            for du, dv in zip(ou, ov, strict=True):
                qu, qv = cu + du, cv + dv
                hit = (qu - pix[:, 0]) ** 2 + (qv - pix[:, 1]) ** 2 <= r * r
                hit &= (qu >= 0) & (qu < cam.width) & (qv >= 0) & (qv < cam.height)
                img[qv[hit], qu[hit]] = True
        union = np.count_nonzero(img | sil)
        iou[cam.name] = float(np.count_nonzero(img & sil) / union) if union else 1.0
        proj[cam.name] = img
    return iou, proj
