"""Silhouette extraction: given masks, background plates, OpenCV subtractors, thresholds.

All parameters live in :class:`SilhouetteParams`; its defaults are the only
place they are written. Every method ends with the same clean-up
(:func:`clean_mask`): opening, closing, an optional dilate-then-erode, keeping
the largest connected component and filling holes.

Images are ``(h, w, 3)`` uint8 BGR (OpenCV order) or ``(h, w)`` uint8 grey;
masks are ``(h, w)`` bool, True = subject.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields

import numpy as np

from ._errors import EigenbodyError

__all__ = [
    "SILHOUETTE_METHODS",
    "SilhouetteParams",
    "extract_silhouettes",
    "median_background",
    "clean_mask",
    "mask_from_image",
]

#: Methods of :func:`extract_silhouettes`.
SILHOUETTE_METHODS = ("mask", "threshold", "plate", "mog2", "knn")


@dataclass(frozen=True)
class SilhouetteParams:
    """Every parameter of silhouette extraction.

    Parameters
    ----------
    method : str
        ``'mask'`` (the inputs are masks already), ``'threshold'`` (subject
        brighter than a dark background), ``'plate'`` (difference from a median
        background), ``'mog2'`` or ``'knn'`` (OpenCV background subtractors).
    mask_threshold : float
        ``'mask'``: foreground where the brightest channel is above this fraction
        of full scale. Masks whose maximum is 1 (0/1 masks) are scaled to 0/255 first.
    threshold : float
        ``'threshold'``: foreground where the channel named by ``threshold_on`` is
        above this fraction of 255.
    threshold_on : str
        ``'grey'`` (luminance) or ``'max'`` (brightest of B, G, R).
    colour_space : str
        ``'plate'``: ``'hsv'``, ``'lab'`` or ``'bgr'``.
    diff_threshold : float
        ``'plate'``: foreground where the colour distance to the background exceeds
        this (0-255 scale of the space's channels; hue in OpenCV's 0-180 units is
        rescaled to 0-255 and taken on the circle, weighted by saturation).
    shadow_suppression : bool
        ``'plate'``: pixels darker than the background by a factor within
        ``shadow_value_ratio`` with nearly its hue/chroma are shadows (background).
    shadow_value_ratio : (float, float)
        Brightness ratio (image / background) range of a shadow.
    shadow_chroma_tol : float
        Largest chroma difference of a shadow (HSV: saturation and weighted hue;
        Lab: a, b), 0-255 scale.
    background_frames : int
        Frames sampled (evenly) for a median background, from the plate or the sequence.
    history : int
        ``'mog2'``/``'knn'``: the subtractor's history length.
    var_threshold : float
        ``'mog2'``: ``varThreshold``; ``'knn'``: ``dist2Threshold`` is this times 25.
    detect_shadows : bool
        ``'mog2'``/``'knn'``: let OpenCV mark shadows, which count as background.
    open_px, close_px : int
        Radius (pixels) of the morphological opening (removes specks) and closing
        (fills gaps) applied to every mask; 0 disables.
    dilate_px, erode_px : int
        An extra dilate-then-erode (e.g. the Middlebury recipe: dilate 10, erode 7).
    keep_largest : bool
        Keep only the largest 8-connected component.
    min_component_px : int
        With ``keep_largest`` off: drop components smaller than this.
    fill_holes : bool
        Fill background regions not connected to the image border.
    """

    method: str = "plate"
    mask_threshold: float = 0.5
    threshold: float = 0.45
    threshold_on: str = "grey"
    colour_space: str = "hsv"
    diff_threshold: float = 40.0
    shadow_suppression: bool = True
    shadow_value_ratio: tuple[float, float] = (0.45, 0.97)
    shadow_chroma_tol: float = 30.0
    background_frames: int = 25
    history: int = 200
    var_threshold: float = 16.0
    detect_shadows: bool = True
    open_px: int = 1
    close_px: int = 2
    dilate_px: int = 0
    erode_px: int = 0
    keep_largest: bool = True
    min_component_px: int = 0
    fill_holes: bool = False

    def __post_init__(self) -> None:
        if self.method not in SILHOUETTE_METHODS:
            raise EigenbodyError(
                f"silhouette method must be one of {', '.join(SILHOUETTE_METHODS)}, got {self.method!r}"
            )
        if self.threshold_on not in ("grey", "max"):
            raise EigenbodyError(f"threshold_on must be 'grey' or 'max', got {self.threshold_on!r}")
        if self.colour_space not in ("hsv", "lab", "bgr"):
            raise EigenbodyError(
                f"colour_space must be 'hsv', 'lab' or 'bgr', got {self.colour_space!r}"
            )
        for name in ("mask_threshold", "threshold"):
            v = getattr(self, name)
            if not 0 <= v < 1:
                raise EigenbodyError(f"{name} must be in [0, 1), got {v}")
        for name in ("open_px", "close_px", "dilate_px", "erode_px", "min_component_px",
                     "background_frames", "history"):
            v = getattr(self, name)
            if int(v) != v or v < 0:
                raise EigenbodyError(f"{name} must be a non-negative integer, got {v}")
        lo, hi = self.shadow_value_ratio
        if not 0 <= lo < hi <= 1:
            raise EigenbodyError(f"shadow_value_ratio must satisfy 0 <= lo < hi <= 1, got {(lo, hi)}")
        object.__setattr__(self, "shadow_value_ratio", (float(lo), float(hi)))

    def to_dict(self) -> dict:
        d = asdict(self)
        d["shadow_value_ratio"] = list(self.shadow_value_ratio)
        return d

    @classmethod
    def from_dict(cls, d: dict, where: str = "silhouette parameters") -> SilhouetteParams:
        known = {f.name for f in fields(cls)}
        extra = sorted(set(d) - known)
        if extra:
            raise EigenbodyError(f"{where}: unknown silhouette parameter(s) {', '.join(extra)}")
        d = dict(d)
        if "shadow_value_ratio" in d:
            d["shadow_value_ratio"] = tuple(d["shadow_value_ratio"])
        return cls(**d)


# ------------------------------------------------------------------ helpers
def _disk(r: int) -> np.ndarray:
    import cv2

    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))


def _grey(img: np.ndarray) -> np.ndarray:
    import cv2

    if img.ndim == 2:
        return img
    return cv2.cvtColor(np.ascontiguousarray(img[..., :3]), cv2.COLOR_BGR2GRAY)


def _check_image(img, where: str) -> np.ndarray:
    a = np.asarray(img)
    if a.ndim not in (2, 3) or (a.ndim == 3 and a.shape[2] not in (1, 3, 4)):
        raise EigenbodyError(f"{where}: expected an (h, w) or (h, w, 3) image, got shape {a.shape}")
    if a.ndim == 3 and a.shape[2] == 1:
        a = a[..., 0]
    if a.dtype == bool:
        a = a.astype(np.uint8) * 255
    if a.dtype != np.uint8:
        if np.issubdtype(a.dtype, np.integer) and a.max(initial=0) <= 255 and a.min(initial=0) >= 0:
            a = a.astype(np.uint8)
        elif np.issubdtype(a.dtype, np.floating) and a.max(initial=0) <= 1.0 and a.min(initial=0) >= 0:
            a = np.round(a * 255).astype(np.uint8)
        else:
            raise EigenbodyError(f"{where}: expected uint8 pixels (or floats in [0, 1]), got {a.dtype}")
    return a


def mask_from_image(img: np.ndarray, threshold: float = SilhouetteParams.mask_threshold,
                    where: str = "mask") -> np.ndarray:
    """A mask image (0/255 or 0/1; grey, RGB or RGBA) to an (h, w) bool mask.

    Foreground where the brightest colour channel exceeds ``threshold`` of full
    scale; full scale is 1 when the image's maximum is 1, else 255.
    """
    a = _check_image(img, where)
    if a.ndim == 3:
        a = a[..., :3].max(axis=2)
    scale = 1.0 if a.max(initial=0) <= 1 else 255.0
    return a > threshold * scale


def median_background(frames: Sequence[np.ndarray], count: int = SilhouetteParams.background_frames
                      ) -> np.ndarray:
    """Per-pixel median of ``count`` evenly spaced frames (same shape and dtype as a frame)."""
    frames = list(frames)
    if not frames:
        raise EigenbodyError("median background: no frames given")
    idx = np.unique(np.linspace(0, len(frames) - 1, min(count, len(frames))).round().astype(int))
    stack = np.stack([np.asarray(frames[i]) for i in idx])
    return np.median(stack, axis=0).astype(np.uint8)


def clean_mask(mask: np.ndarray, params: SilhouetteParams = SilhouetteParams()) -> np.ndarray:
    """Morphological clean-up: open, close, dilate-then-erode, largest component, holes.

    Parameters
    ----------
    mask : (h, w) bool
    params : SilhouetteParams

    Returns
    -------
    (h, w) bool
    """
    import cv2

    m = np.asarray(mask, dtype=bool).astype(np.uint8)
    if params.open_px:
        m = cv2.morphologyEx(m, cv2.MORPH_OPEN, _disk(params.open_px))
    if params.close_px:
        m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, _disk(params.close_px))
    if params.dilate_px:
        m = cv2.dilate(m, _disk(params.dilate_px))
    if params.erode_px:
        m = cv2.erode(m, _disk(params.erode_px))
    if params.keep_largest or params.min_component_px:
        n, lab, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
        if n > 1:
            areas = stats[1:, cv2.CC_STAT_AREA]
            if params.keep_largest:
                m = (lab == 1 + int(np.argmax(areas))).astype(np.uint8)
            else:
                keep = np.concatenate([[False], areas >= params.min_component_px])
                m = keep[lab].astype(np.uint8)
    if params.fill_holes:
        h, w = m.shape
        flood = np.pad(1 - m, 1, constant_values=1).astype(np.uint8)
        ff = np.zeros((h + 4, w + 4), np.uint8)
        cv2.floodFill(flood, ff, (0, 0), 2)
        m = np.where(flood[1:-1, 1:-1] == 2, 0, 1).astype(np.uint8)
    return m.astype(bool)


def _to_space(img: np.ndarray, space: str) -> np.ndarray:
    import cv2

    img = np.ascontiguousarray(img[..., :3])
    if space == "hsv":
        return cv2.cvtColor(img, cv2.COLOR_BGR2HSV).astype(np.float32)
    if space == "lab":
        return cv2.cvtColor(img, cv2.COLOR_BGR2LAB).astype(np.float32)
    return img.astype(np.float32)


def _plate_difference(img: np.ndarray, bg: np.ndarray, p: SilhouetteParams) -> np.ndarray:
    """Foreground by colour distance to the background, shadows removed."""
    if img.ndim == 2 or bg.ndim == 2:
        d = np.abs(_grey(img).astype(np.float32) - _grey(bg).astype(np.float32))
        return d > p.diff_threshold
    a, b = _to_space(img, p.colour_space), _to_space(bg, p.colour_space)
    if p.colour_space == "hsv":
        dh = np.abs(a[..., 0] - b[..., 0])
        dh = np.minimum(dh, 180 - dh) * (255.0 / 90.0)  # 0..255 around the circle
        sat = np.minimum(a[..., 1], b[..., 1]) / 255.0  # hue means little when grey
        chroma = np.maximum(dh * sat, np.abs(a[..., 1] - b[..., 1]))
        dv = a[..., 2] - b[..., 2]
        dist = np.maximum(chroma, np.abs(dv))
        value, value_bg = a[..., 2], b[..., 2]
    elif p.colour_space == "lab":
        chroma = np.hypot(a[..., 1] - b[..., 1], a[..., 2] - b[..., 2])
        dist = np.sqrt(chroma**2 + (a[..., 0] - b[..., 0]) ** 2)
        value, value_bg = a[..., 0], b[..., 0]
    else:
        dist = np.linalg.norm(a - b, axis=2)
        value, value_bg = a.sum(axis=2), b.sum(axis=2)
        chroma = np.linalg.norm(a / np.maximum(value, 1)[..., None] * value_bg[..., None] - b, axis=2)
    fg = dist > p.diff_threshold
    if p.shadow_suppression:
        ratio = value / np.maximum(value_bg, 1.0)
        lo, hi = p.shadow_value_ratio
        shadow = (ratio >= lo) & (ratio <= hi) & (chroma <= p.shadow_chroma_tol)
        fg &= ~shadow
    return fg


def _subtractor(p: SilhouetteParams):
    import cv2

    if p.method == "mog2":
        return cv2.createBackgroundSubtractorMOG2(
            history=p.history, varThreshold=p.var_threshold, detectShadows=p.detect_shadows
        )
    return cv2.createBackgroundSubtractorKNN(
        history=p.history, dist2Threshold=25.0 * p.var_threshold, detectShadows=p.detect_shadows
    )


def extract_silhouettes(
    images: Sequence[np.ndarray],
    params: SilhouetteParams = SilhouetteParams(),
    *,
    background: np.ndarray | None = None,
    training: Sequence[np.ndarray] | None = None,
    where: str = "images",
) -> list[np.ndarray]:
    """Silhouettes of one camera's images.

    Parameters
    ----------
    images : sequence of (h, w, 3) uint8 BGR or (h, w) uint8
        One camera's frames (for ``'mask'``: its mask images).
    params : SilhouetteParams
    background : (h, w, 3) uint8, optional
        ``'plate'``: the empty-scene background. Default: the median of
        ``training`` (a plate take) or, without it, of ``images`` (the sequence).
    training : sequence of images, optional
        Empty-scene frames: the plate's median for ``'plate'``; for ``'mog2'``
        and ``'knn'`` the subtractor learns from them and is then applied to each
        image without learning. Without them it learns online from ``images``.
    where : str
        Named in error messages (a file or camera).

    Returns
    -------
    list of (h, w) bool
        One clean mask per image.

    Raises
    ------
    EigenbodyError
        Images of different sizes, or a background of another size.
    """
    imgs = [_check_image(im, f"{where} [{i}]") for i, im in enumerate(images)]
    if not imgs:
        return []
    shape = imgs[0].shape[:2]
    for i, im in enumerate(imgs):
        if im.shape[:2] != shape:
            raise EigenbodyError(
                f"{where} [{i}]: image is {im.shape[1]}x{im.shape[0]}, expected {shape[1]}x{shape[0]}"
            )
    p = params
    if p.method == "mask":
        raw = [mask_from_image(im, p.mask_threshold, where) for im in imgs]
    elif p.method == "threshold":
        level = 255.0 * p.threshold
        raw = [(_grey(im) if p.threshold_on == "grey" or im.ndim == 2 else im[..., :3].max(axis=2))
               > level for im in imgs]
    elif p.method == "plate":
        if background is None:
            src = [_check_image(t, f"{where} background") for t in training] if training else imgs
            background = median_background(src, p.background_frames)
        bg = _check_image(background, f"{where} background")
        if bg.shape[:2] != shape:
            raise EigenbodyError(
                f"{where}: background is {bg.shape[1]}x{bg.shape[0]}, images are {shape[1]}x{shape[0]}"
            )
        raw = [_plate_difference(im, bg, p) for im in imgs]
    else:
        sub = _subtractor(p)
        if training:
            for t in training:
                sub.apply(_check_image(t, f"{where} background"), learningRate=-1)
            out = [sub.apply(im, learningRate=0) for im in imgs]
        else:
            out = [sub.apply(im, learningRate=-1) for im in imgs]
        raw = [o == 255 for o in out]  # 127 = shadow -> background
    return [clean_mask(m, p) for m in raw]
