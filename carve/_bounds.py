"""Automatic bounds: the box around the intersection of the silhouette cones."""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping

import numpy as np

from capture import Camera, EigenbodyError, Rig

from ._params import CarveParams
from ._project import check_silhouettes

__all__ = ["compute_bounds", "bounds_or_reason", "empty_cameras"]

_MAX_SUBSETS = 64
_EDGE_SAMPLE_PX = 2.0


def empty_cameras(rig: Rig, masks: Mapping[str, np.ndarray]) -> list[str]:
    """Names of the cameras whose silhouette has no foreground pixel."""
    return [c.name for c in rig if not masks[c.name].any()]


def _touches_border(mask: np.ndarray) -> bool:
    return bool(mask[0].any() or mask[-1].any() or mask[:, 0].any() or mask[:, -1].any())


def _cone_halfspaces(cam: Camera, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """World half-spaces ``A x <= b`` holding every point that projects onto ``mask``.

    None when the distortion model cannot be inverted along the silhouette's
    outline (a lens polynomial that folds over before the image border).

    The convex hull of the silhouette's pixel squares, taken in normalised
    (undistorted) coordinates, back-projects to a convex cone from the camera
    centre; with distortion the hull's edges are sampled every 2 pixels,
    undistorted, and the hull is widened by 2 pixels to cover the curvature
    between samples.
    """
    import cv2
    from scipy.spatial import ConvexHull

    pts = cv2.findNonZero(mask.view(np.uint8))
    hull_px = cv2.convexHull(pts).reshape(-1, 2).astype(np.float64)
    corners = (hull_px[:, None, :] + np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])).reshape(-1, 2)
    K = cam.K
    f_min = float(min(K[0, 0], K[1, 1]))
    if cam.has_distortion:
        poly = cv2.convexHull(corners.astype(np.float32)).reshape(-1, 2).astype(np.float64)
        samples = []
        for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
            n = max(1, math.ceil(np.linalg.norm(b - a) / _EDGE_SAMPLE_PX))
            samples.append(a + (b - a) * (np.arange(n)[:, None] / n))
        samples = np.concatenate(samples)
        normalised = cam.undistort_pixels(samples)
        with np.errstate(over="ignore", invalid="ignore"):
            xd, yd = cam.distort_normalized(normalised).T
            back = np.stack([K[0, 0] * xd + K[0, 1] * yd + K[0, 2], K[1, 1] * yd + K[1, 2]], axis=1)
            residual = np.linalg.norm(back - samples, axis=1)
        if not np.all(residual < 0.5):
            return None  # the lens model has no inverse at (part of) the outline
        widen = _EDGE_SAMPLE_PX / f_min
    else:
        yn = (corners[:, 1] - K[1, 2]) / K[1, 1]
        xn = (corners[:, 0] - K[0, 2] - K[0, 1] * yn) / K[0, 0]
        normalised = np.stack([xn, yn], axis=1)
        widen = 1e-6
    # A silhouette of one pixel row or column still has 4 distinct corners.
    eq = ConvexHull(normalised).equations  # n . x + d <= 0 inside, |n| = 1
    n, d = eq[:, :2], eq[:, 2] - widen
    # n0 X/Z + n1 Y/Z + d <= 0 with Z > 0  <=>  n0 X + n1 Y + d Z <= 0 (camera frame)
    rows = n[:, :1] * cam.R[0] + n[:, 1:] * cam.R[1] + d[:, None] * cam.R[2]
    rhs = -(n[:, 0] * cam.t[0] + n[:, 1] * cam.t[1] + d * cam.t[2])
    A = np.vstack([rows, -cam.R[2]])  # and in front: Z >= 0
    b = np.concatenate([rhs, [cam.t[2]]])
    return A, b


def _box_of(A: np.ndarray, b: np.ndarray) -> tuple[str, np.ndarray | None, np.ndarray | None]:
    from scipy.optimize import linprog

    lo, hi = np.empty(3), np.empty(3)
    for axis in range(3):
        for sign, out in ((1.0, lo), (-1.0, hi)):
            c = np.zeros(3)
            c[axis] = sign
            res = linprog(c, A_ub=A, b_ub=b, bounds=[(None, None)] * 3, method="highs")
            if res.status == 2:
                return "infeasible", None, None
            if res.status != 0:
                return "unbounded", None, None
            out[axis] = res.x[axis]
    return "ok", lo, hi


def bounds_or_reason(
    rig: Rig, masks: Mapping[str, np.ndarray], margin_m: float, params: CarveParams
) -> tuple[tuple[np.ndarray, np.ndarray] | None, str]:
    """Like :func:`compute_bounds` on checked masks, but returns ``(None, reason)`` on failure.

    On success the second item is a note for the user, or ``""``.
    """
    empty = empty_cameras(rig, masks)
    spare = params.tolerance - len(empty)
    if spare < 0:
        return None, (
            f"the silhouette of camera(s) {', '.join(empty)} is empty, so "
            f"{'it removes' if len(empty) == 1 else 'they remove'} every voxel "
            f"(tolerance {params.tolerance} allows {params.tolerance} rejecting camera(s))"
        )
    skipped, no_inverse = [], []
    cones = []
    for cam in rig:
        m = masks[cam.name]
        if cam.name in empty:
            continue
        if params.outside_image == "no_vote" and _touches_border(m):
            skipped.append(cam.name)  # the subject may go on outside this image
            continue
        cone = _cone_halfspaces(cam, m)
        if cone is None:
            no_inverse.append(cam.name)
            continue
        cones.append(cone)
    notes = []
    if no_inverse:
        notes.append(
            f"camera(s) {', '.join(no_inverse)} do not bound the volume: their distortion "
            "model has no inverse along the silhouette's outline"
        )
    if len(cones) - spare < 2 and skipped:
        # Too few cameras see the whole subject: bound with the clipped views
        # too, and say that the volume may be cut where it leaves them.
        extra = [(n, _cone_halfspaces(rig[n], masks[n])) for n in skipped]
        cones += [c for _, c in extra if c is not None]
        notes.append(
            f"bounds use camera(s) {', '.join(n for n, c in extra if c is not None)} whose "
            "silhouette touches the image border: the volume may be cut where the subject "
            "leaves their view (give explicit bounds to avoid this)"
        )
    note = "; ".join(notes)
    size = len(cones) - spare
    hint = "; pass explicit bounds (bounds_m / --bounds)"
    if size < 2:
        return None, (
            f"only {len(cones)} camera(s) can bound the volume with tolerance "
            f"{params.tolerance}{' (' + note + ')' if note else ''}{hint}"
        )
    if math.comb(len(cones), size) > _MAX_SUBSETS:
        size = 2 if math.comb(len(cones), 2) <= 4 * _MAX_SUBSETS else None
        if size is None:
            return None, f"too many camera subsets to bound with tolerance {params.tolerance}{hint}"
    # Voxels that at most `spare` cameras reject lie in the intersection of the
    # cones of some `size` cameras: take the union of those boxes.
    los, his = [], []
    for subset in itertools.combinations(range(len(cones)), size):
        A = np.vstack([cones[i][0] for i in subset])
        b = np.concatenate([cones[i][1] for i in subset])
        state, lo, hi = _box_of(A, b)
        if state == "unbounded":
            return None, f"the silhouette cones do not bound a finite volume{hint}"
        if state == "ok":
            los.append(lo)
            his.append(hi)
    if not los:
        return None, (
            "the silhouette cones of the cameras do not intersect: no point projects into "
            "every silhouette (check the calibration and the masks)"
        )
    lo = np.min(los, axis=0) - margin_m
    hi = np.max(his, axis=0) + margin_m
    return (lo, hi), note


def compute_bounds(
    rig: Rig,
    silhouettes: Mapping[str, np.ndarray],
    margin_m: float,
    *,
    params: CarveParams | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """World box around every point that survives carving, plus a margin.

    Each camera's silhouette back-projects to a cone (the convex hull of its
    pixels, distortion included); the box is the bounding box of the
    intersection of the cones, found by linear programming, grown by
    ``margin_m`` on every side. With a tolerance of ``k`` it is the union of
    the boxes of every intersection that leaves out ``k`` cameras (for many
    cameras, of every pair). With ``outside_image="no_vote"`` a camera whose
    silhouette touches its image border does not bound the box (the subject may
    go on beyond the image).

    Parameters
    ----------
    rig : Rig
    silhouettes : mapping camera name -> (h, w) bool
    margin_m : float
        Added on every side, metres.
    params : CarveParams, optional
        Its ``tolerance`` and ``outside_image`` are used.

    Returns
    -------
    lo_m, hi_m : (3,) float64
        Opposite corners of the box, world frame, metres.

    Raises
    ------
    EigenbodyError
        The cones do not bound a finite volume, do not intersect, or a
        camera's silhouette is empty (beyond the tolerance).
    """
    params = params or CarveParams()
    masks = check_silhouettes(rig, silhouettes)
    if not (np.isfinite(margin_m) and margin_m >= 0):
        raise EigenbodyError(f"margin_m: expected a finite number of metres >= 0, got {margin_m}")
    bounds, reason = bounds_or_reason(rig, masks, float(margin_m), params)
    if bounds is None:
        raise EigenbodyError(f"compute_bounds: {reason}")
    return bounds
