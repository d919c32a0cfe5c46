"""Captures: a rig plus silhouettes per camera per frame, and the canonical folder.

The folder layout (format version 1) is documented in ``docs/capture-format.md``::

    capture.json              format, version, units, up axis, cameras, frames, provenance
    rig.json                  {"cameras": [{name, width, height, K, dist, R, t}, ...]}
    silhouettes/<cam>/<frame>.png   8-bit, 0 = background, >0 = foreground
    images/<cam>/<frame>.(png|jpg)  optional
    truth/<frame>.json        optional, written by synth (joints, solids, ...)
    truth/<frame>.npz         optional arrays of the truth

Frames load lazily: :meth:`Capture.frame` reads one frame's files when asked.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ._atomic import atomic_output_dir, read_json
from ._camera import Rig
from ._errors import EigenbodyError

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "Frame",
    "Capture",
    "read_capture",
    "write_capture",
    "read_mask",
    "read_image",
]

FORMAT_NAME = "eigenbody-capture"
FORMAT_VERSION = 1
_IMAGE_EXTS = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


def read_image(path: str | os.PathLike, flags: int | None = None) -> np.ndarray:
    """Read an image with OpenCV, raising a clear error naming the file."""
    import cv2

    path = Path(path)
    if not path.is_file():
        raise EigenbodyError(f"{path}: image not found")
    data = np.fromfile(str(path), dtype=np.uint8)
    img = cv2.imdecode(data, cv2.IMREAD_UNCHANGED if flags is None else flags) if data.size else None
    if img is None:
        raise EigenbodyError(f"{path}: cannot decode image (corrupt or not an image file)")
    return img


def read_mask(path: str | os.PathLike, threshold: int = 0) -> np.ndarray:
    """Read a silhouette image as an (h, w) bool mask: any channel above ``threshold``."""
    img = read_image(path)
    if img.ndim == 3:
        img = img[..., :3].max(axis=2)
    return img > threshold


@dataclass(frozen=True, eq=False)
class Frame:
    """One time step of a capture.

    Parameters
    ----------
    frame_id : str
    silhouettes : mapping camera name -> (height, width) bool
        One mask per camera of the rig (True = subject).
    images : mapping camera name -> (height, width, 3) uint8 BGR, optional
    truth : dict, optional
        Ground truth as written by ``synth`` (joints in metres, solids, ...).
    """

    frame_id: str
    silhouettes: Mapping[str, np.ndarray]
    images: Mapping[str, np.ndarray] = field(default_factory=dict)
    truth: Mapping | None = None

    def validate(self, rig: Rig, source: str = "") -> None:
        """Check one mask per camera, each of its camera's image size."""
        where = source or f"frame {self.frame_id}"
        missing = [n for n in rig.names if n not in self.silhouettes]
        if missing:
            raise EigenbodyError(f"{where}: no silhouette for camera(s) {', '.join(missing)}")
        extra = [n for n in self.silhouettes if n not in rig.names]
        if extra:
            raise EigenbodyError(f"{where}: silhouette for unknown camera(s) {', '.join(extra)}")
        for cam in rig:
            m = self.silhouettes[cam.name]
            if m.shape[:2] != (cam.height, cam.width):
                raise EigenbodyError(
                    f"{where}: silhouette of camera {cam.name!r} is {m.shape[1]}x{m.shape[0]}, "
                    f"expected the camera's image size {cam.width}x{cam.height}"
                )
        for name, img in self.images.items():
            cam = rig[name]
            if img.shape[:2] != (cam.height, cam.width):
                raise EigenbodyError(
                    f"{where}: image of camera {name!r} is {img.shape[1]}x{img.shape[0]}, "
                    f"expected {cam.width}x{cam.height}"
                )


@dataclass(frozen=True, eq=False)
class Capture:
    """A rig and a sequence of frames, read lazily.

    Build one in memory with :meth:`Capture.from_frames`, or read a folder with
    :func:`read_capture`.

    Attributes
    ----------
    rig : Rig
    frame_ids : tuple of str
    metadata : mapping
        Free-form: provenance, noise models applied, units as read, ...
    root : Path or None
        The folder it was read from.
    """

    rig: Rig
    frame_ids: tuple[str, ...]
    metadata: Mapping = field(default_factory=dict)
    root: Path | None = None
    _loader: Callable[[str], Frame] | None = field(default=None, repr=False)

    @classmethod
    def from_frames(cls, rig: Rig, frames: list[Frame], metadata: Mapping | None = None) -> Capture:
        ids = [f.frame_id for f in frames]
        if len(set(ids)) != len(ids):
            raise EigenbodyError("capture: frame ids must be unique")
        for f in frames:
            f.validate(rig)
        table = {f.frame_id: f for f in frames}
        return cls(rig, tuple(ids), MappingProxyType(dict(metadata or {})), None, table.__getitem__)

    def __len__(self) -> int:
        return len(self.frame_ids)

    def frame(self, frame_id: str | int) -> Frame:
        """Load one frame (by id, or by position when an int)."""
        if isinstance(frame_id, int):
            if not -len(self.frame_ids) <= frame_id < len(self.frame_ids):
                raise EigenbodyError(
                    f"capture: frame index {frame_id} out of range (0..{len(self.frame_ids) - 1})"
                )
            frame_id = self.frame_ids[frame_id]
        if frame_id not in self.frame_ids:
            raise EigenbodyError(
                f"capture{' ' + str(self.root) if self.root else ''}: no frame {frame_id!r}; "
                f"frames are {', '.join(self.frame_ids[:10])}{' ...' if len(self.frame_ids) > 10 else ''}"
            )
        assert self._loader is not None  # internal invariant, set by constructors
        return self._loader(frame_id)

    def frames(self) -> Iterator[Frame]:
        for fid in self.frame_ids:
            yield self.frame(fid)


# ---------------------------------------------------------------------- reading
def _frame_loader(root: Path, rig: Rig, has_images: bool) -> Callable[[str], Frame]:
    def load(frame_id: str) -> Frame:
        sil = {}
        imgs = {}
        for cam in rig:
            p = root / "silhouettes" / cam.name / f"{frame_id}.png"
            if not p.is_file():
                raise EigenbodyError(f"{p}: silhouette not found (camera {cam.name!r}, frame {frame_id})")
            m = read_mask(p)
            if m.shape != (cam.height, cam.width):
                raise EigenbodyError(
                    f"{p}: silhouette of camera {cam.name!r} is {m.shape[1]}x{m.shape[0]}, "
                    f"expected the camera's image size {cam.width}x{cam.height}"
                )
            sil[cam.name] = m
            if has_images:
                for ext in _IMAGE_EXTS:
                    ip = root / "images" / cam.name / f"{frame_id}{ext}"
                    if ip.is_file():
                        imgs[cam.name] = read_image(ip)
                        break
        truth = None
        tp = root / "truth" / f"{frame_id}.json"
        if tp.is_file():
            truth = read_json(tp, "truth file")
            npz = root / "truth" / f"{frame_id}.npz"
            if npz.is_file():
                try:
                    with np.load(npz) as z:
                        truth = dict(truth, arrays={k: z[k] for k in z.files})
                except Exception as exc:
                    raise EigenbodyError(f"{npz}: cannot read truth arrays: {exc}") from exc
        frame = Frame(frame_id, MappingProxyType(sil), MappingProxyType(imgs), truth)
        frame.validate(rig, f"{root} frame {frame_id}")
        return frame

    return load


def read_capture(path: str | os.PathLike) -> Capture:
    """Read a canonical capture folder (frames are loaded lazily).

    Raises
    ------
    EigenbodyError
        Missing or truncated ``capture.json``/``rig.json``, unknown format
        version, invalid cameras, missing frame folders.
    """
    root = Path(path)
    if not root.is_dir():
        raise EigenbodyError(f"{root}: capture folder not found")
    meta_path = root / "capture.json"
    meta = read_json(meta_path, "capture description")
    if not isinstance(meta, dict):
        raise EigenbodyError(f"{meta_path}: expected a JSON object, got {type(meta).__name__}")
    if meta.get("format") != FORMAT_NAME:
        raise EigenbodyError(
            f"{meta_path}: 'format' must be {FORMAT_NAME!r}, got {meta.get('format')!r}"
        )
    version = meta.get("version")
    if version != FORMAT_VERSION:
        raise EigenbodyError(
            f"{meta_path}: unknown format version {version!r}; this eigenbody reads version "
            f"{FORMAT_VERSION}"
        )
    if meta.get("units", "m") != "m":
        raise EigenbodyError(f"{meta_path}: 'units' must be 'm', got {meta.get('units')!r}")
    rig_path = root / "rig.json"
    rig = Rig.from_dict(read_json(rig_path, "rig description"), str(rig_path))
    names = meta.get("cameras", rig.names)
    if list(names) != rig.names:
        raise EigenbodyError(
            f"{meta_path}: cameras {names} do not match {rig_path} cameras {rig.names}"
        )
    frames = meta.get("frames")
    if not isinstance(frames, list) or not frames or not all(isinstance(f, str) for f in frames):
        raise EigenbodyError(f"{meta_path}: 'frames' must be a non-empty list of frame id strings")
    for cam in rig:
        d = root / "silhouettes" / cam.name
        if not d.is_dir():
            raise EigenbodyError(f"{d}: silhouette folder for camera {cam.name!r} not found")
    has_images = (root / "images").is_dir()
    return Capture(
        rig,
        tuple(frames),
        MappingProxyType(dict(meta)),
        root,
        _frame_loader(root, rig, has_images),
    )


# ---------------------------------------------------------------------- writing
def _write_png(path: Path, img: np.ndarray) -> None:
    import cv2

    path.parent.mkdir(parents=True, exist_ok=True)
    ok, buf = cv2.imencode(path.suffix or ".png", img)
    if not ok:
        raise EigenbodyError(f"{path}: could not encode image")
    buf.tofile(str(path))


def write_capture(
    path: str | os.PathLike,
    capture: Capture,
    overwrite: bool = False,
    progress: Callable[[Iterator], Iterator] | None = None,
) -> Path:
    """Write a capture as a canonical folder (atomically: temp folder, then rename).

    Parameters
    ----------
    path : path
        Destination folder.
    capture : Capture
        Its frames are loaded one at a time and written out.
    overwrite : bool
        Replace an existing folder.
    progress : callable, optional
        Wraps the frame iterator (e.g. ``tqdm``).
    """
    dest = Path(path)
    with atomic_output_dir(dest, overwrite=overwrite) as tmp:
        meta = dict(capture.metadata)
        meta.update(
            format=FORMAT_NAME,
            version=FORMAT_VERSION,
            units="m",
            up_axis=meta.get("up_axis", "+z"),
            cameras=capture.rig.names,
            frames=list(capture.frame_ids),
        )
        (tmp / "rig.json").write_text(json.dumps(capture.rig.to_dict(), indent=1))
        it = capture.frames()
        if progress is not None:
            it = progress(it)
        for frame in it:
            frame.validate(capture.rig)
            for name, mask in frame.silhouettes.items():
                _write_png(tmp / "silhouettes" / name / f"{frame.frame_id}.png",
                           np.asarray(mask, dtype=bool).astype(np.uint8) * 255)
            for name, img in frame.images.items():
                _write_png(tmp / "images" / name / f"{frame.frame_id}.png", np.asarray(img))
            if frame.truth is not None:
                truth = dict(frame.truth)
                arrays = truth.pop("arrays", None)
                (tmp / "truth").mkdir(exist_ok=True)
                (tmp / "truth" / f"{frame.frame_id}.json").write_text(
                    json.dumps(truth, indent=1, default=_json_default)
                )
                if arrays:
                    np.savez_compressed(tmp / "truth" / f"{frame.frame_id}.npz", **arrays)
        (tmp / "capture.json").write_text(json.dumps(meta, indent=1, default=_json_default))
    return dest


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    if isinstance(o, MappingProxyType):
        return dict(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
