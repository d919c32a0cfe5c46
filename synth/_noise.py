"""Seeded silhouette noise: erosion/dilation, holes, speckle, dropped and corrupted cameras."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields

import numpy as np

from capture import EigenbodyError

__all__ = ["Noise", "apply_noise", "choose_cameras"]

_DROP_MODES = ("empty", "remove")
_ALIAS = {"erode": "erode_px", "dilate": "dilate_px", "hole_radius": "hole_radius_px",
          "corrupt_shift": "corrupt_shift_px"}


@dataclass(frozen=True)
class Noise:
    """What to do to rendered silhouettes (all random choices seeded by the capture's seed).

    Applied in this order, per frame and camera.

    Attributes
    ----------
    erode_px, dilate_px : int
        Erode, then dilate, each silhouette with a disc of this radius (pixels).
    holes : int
        Random discs of background punched into each silhouette (inside its
        bounding box), per camera and frame.
    hole_radius_px : float
        Radius of each hole, pixels.
    speckle : float
        Fraction of all pixels flipped at random (salt and pepper), 0..1.
    corrupt : int
        Number of cameras (chosen once per capture) whose silhouette is
        corrupted in every frame: shifted by ``corrupt_shift_px`` in a random
        direction and with a random half of it (cut by a line through its
        centre) erased - what a bad background subtraction or a moved camera gives.
    corrupt_shift_px : float
        Shift of a corrupted silhouette, pixels.
    drop : int
        Number of cameras (chosen once per capture) that are dropped.
    drop_mode : {"empty", "remove"}
        ``"empty"``: the camera stays in the rig with an all-background
        silhouette (a camera that saw nothing); ``"remove"``: the camera is
        removed from the capture's rig.
    """

    erode_px: int = 0
    dilate_px: int = 0
    holes: int = 0
    hole_radius_px: float = 3.0
    speckle: float = 0.0
    corrupt: int = 0
    corrupt_shift_px: float = 15.0
    drop: int = 0
    drop_mode: str = "empty"

    def __post_init__(self) -> None:
        for f in ("erode_px", "dilate_px", "holes", "corrupt", "drop"):
            v = getattr(self, f)
            if not isinstance(v, int | np.integer) or v < 0:
                raise EigenbodyError(f"noise: {f} must be a non-negative integer, got {v!r}")
        for f in ("hole_radius_px", "corrupt_shift_px"):
            if not float(getattr(self, f)) >= 0:
                raise EigenbodyError(f"noise: {f} must be >= 0, got {getattr(self, f)!r}")
        if not 0.0 <= float(self.speckle) <= 1.0:
            raise EigenbodyError(f"noise: speckle must be a fraction in [0, 1], got {self.speckle!r}")
        if self.drop_mode not in _DROP_MODES:
            raise EigenbodyError(f"noise: drop_mode must be 'empty' or 'remove', got {self.drop_mode!r}")

    @property
    def is_clean(self) -> bool:
        """True when nothing is done to the silhouettes."""
        return not (self.erode_px or self.dilate_px or self.holes or self.speckle
                    or self.corrupt or self.drop)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping, where: str = "noise") -> Noise:
        """From a dict of field names (or the short keys of :meth:`parse`)."""
        d = {_ALIAS.get(k, k): v for k, v in dict(d).items()}
        names = {f.name for f in fields(cls)}
        bad = sorted(set(d) - names)
        if bad:
            raise EigenbodyError(f"{where}: unknown noise field(s) {', '.join(bad)}; known: {', '.join(sorted(names))}")
        return cls(**d)

    @classmethod
    def parse(cls, text: str, where: str = "--noise") -> Noise:
        """Parse ``"erode=2,holes=5,speckle=0.001,drop=1,drop_mode=remove,corrupt=1"``.

        Short keys ``erode dilate holes hole_radius speckle corrupt corrupt_shift
        drop drop_mode`` are accepted beside the field names.
        """
        types = {f.name: f.type for f in fields(cls)}
        kw = {}
        for item in filter(None, (s.strip() for s in str(text).split(","))):
            if "=" not in item:
                raise EigenbodyError(f"{where}: expected KEY=VALUE items separated by commas, got {item!r}")
            k, v = (s.strip() for s in item.split("=", 1))
            k = _ALIAS.get(k, k)
            if k not in types:
                raise EigenbodyError(
                    f"{where}: unknown noise {k!r}; known: erode, dilate, holes, hole_radius, speckle, "
                    "corrupt, corrupt_shift, drop, drop_mode"
                )
            try:
                kw[k] = int(v) if types[k] == "int" else float(v) if types[k] == "float" else v
            except ValueError as exc:
                raise EigenbodyError(f"{where}: {k} must be a {types[k]}, got {v!r}") from exc
        return cls(**kw)


def choose_cameras(names: list[str], noise: Noise, rng: np.random.Generator) -> tuple[list[str], list[str]]:
    """(dropped, corrupted) camera names, disjoint, drawn once per capture."""
    if noise.drop + noise.corrupt > len(names):
        raise EigenbodyError(
            f"noise: cannot drop {noise.drop} and corrupt {noise.corrupt} cameras of a {len(names)}-camera rig"
        )
    order = [names[i] for i in rng.permutation(len(names))]
    dropped = sorted(order[: noise.drop])
    corrupted = sorted(order[noise.drop : noise.drop + noise.corrupt])
    return dropped, corrupted


def _disc(radius: float) -> np.ndarray:
    r = int(np.ceil(radius))
    y, x = np.mgrid[-r : r + 1, -r : r + 1]
    return ((x * x + y * y) <= radius * radius + 1e-9).astype(np.uint8)


def apply_noise(mask: np.ndarray, noise: Noise, rng: np.random.Generator, corrupted: bool = False,
                dropped: bool = False) -> np.ndarray:
    """Noisy copy of one (h, w) bool silhouette (``dropped`` gives an empty mask)."""
    import cv2

    m = np.asarray(mask, dtype=bool)
    h, w = m.shape
    if dropped:
        return np.zeros_like(m)
    img = m.astype(np.uint8)
    if noise.erode_px:
        img = cv2.erode(img, _disc(noise.erode_px))
    if noise.dilate_px:
        img = cv2.dilate(img, _disc(noise.dilate_px))
    if noise.holes and img.any():
        vv, uu = np.nonzero(img)
        for _ in range(noise.holes):
            k = rng.integers(vv.size)
            cv2.circle(img, (int(uu[k]), int(vv[k])), int(round(noise.hole_radius_px)), 0, -1)
    if noise.speckle > 0:
        flip = rng.random((h, w)) < noise.speckle
        img = np.where(flip, 1 - img, img).astype(np.uint8)
    if corrupted:
        ang = rng.uniform(0, 2 * np.pi)
        dx, dy = noise.corrupt_shift_px * np.cos(ang), noise.corrupt_shift_px * np.sin(ang)
        M = np.array([[1.0, 0.0, dx], [0.0, 1.0, dy]])
        img = cv2.warpAffine(img, M, (w, h), flags=cv2.INTER_NEAREST, borderValue=0)
        vv, uu = np.nonzero(img)
        if vv.size:
            cu, cv_ = uu.mean(), vv.mean()
            cut = rng.uniform(0, 2 * np.pi)
            yy, xx = np.mgrid[0:h, 0:w]
            half = (xx - cu) * np.cos(cut) + (yy - cv_) * np.sin(cut) > 0
            img[half] = 0
    return img.astype(bool)
