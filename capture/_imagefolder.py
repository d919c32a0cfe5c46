"""Folders of images and/or videos with a calibration: open them as a Capture.

:func:`open_image_folder` finds the calibration (any format of
:mod:`capture.formats`), then each camera's images, video, background plate
and given masks, and returns a lazy :class:`Capture` whose silhouettes are
extracted frame by frame (:func:`capture.extract_silhouettes`). Write it out
with :func:`capture.write_capture` (``eigenbody import`` does both).

Where a camera's pictures are looked for, in order (``<cam>`` is its name):

* ``silhouettes/<cam>/`` (one mask a frame), ``silhouettes/<cam>.<ext>``,
  ``masks/...`` alike: given masks;
* the image file the calibration names (COLMAP, Middlebury), beside the
  calibration or in ``images/``;
* ``<cam>.<ext>`` or ``images/<cam>.<ext>``: one image (one frame);
* ``images/<cam>/`` or ``<cam>/``: a folder of images (sorted, one a frame), or
  a video in it (``video.*`` first; ``background.*``/``plate.*`` is the plate);
* ``videos/<cam>.<ext>``: a video.

Known datasets have a recipe (:data:`DATASET_RECIPES`): where their files are
and which silhouette method suits them. The recipe is found from the folder's
contents, or named.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ._capture import Capture, Frame, read_image
from ._errors import EigenbodyError
from ._silhouette import SilhouetteParams, extract_silhouettes, mask_from_image, median_background
from .formats import Calibration, detect_calibration_format, read_calibration
from .formats._common import IMAGE_EXTS, VIDEO_EXTS, find_beside, natural_key

__all__ = ["DATASET_RECIPES", "CameraSource", "open_image_folder", "detect_recipe",
           "parse_frames", "VideoReader"]

#: Recipes for the real captures described in ``../shared/data/README.md``.
#: ``images``/``masks``/``video``/``plate`` are templates with ``{name}`` (camera
#: name), ``{index0}``/``{index1}`` (0-/1-based camera position in the rig).
#: ``silhouettes`` overrides :class:`SilhouetteParams` defaults;
#: ``voxel_size_m`` is the suggested carving voxel (metres, after conversion).
DATASET_RECIPES: Mapping[str, Mapping] = MappingProxyType({
    "thu-20cam-dress": {
        "signature": ["CalibParamsB.txt", "silhouettes", "images/lkB_00001.png"],
        "calibration": "CalibParamsB.txt",
        "calibration_options": {"units": "dm", "up": "infer"},
        "images": "images/lkB_{index1:05d}.png",
        "masks": "silhouettes/lkB_000{index0}_segmented.png",
        "silhouettes": {"method": "mask"},
        "voxel_size_m": 0.008,
        "frames": "all",
        "notes": "given RGB 0/255 masks; unit about a decimetre; world frame is camera 0's, "
                 "up inferred from the cameras' mean down axis",
    },
    "uu-4cam-seated": {
        "signature": ["cam1/config.xml", "cam1/video.avi", "cam1/background.avi"],
        "calibration": ".",
        "calibration_options": {"units": "mm", "up": "-z"},
        "video": "{name}/video.avi",
        "plate": "{name}/background.avi",
        "silhouettes": {"method": "mog2", "background_frames": 60},
        "voxel_size_m": 0.02,
        "frames": "::10",
        "notes": "OpenCV MOG2 trained on the background plate; the chair is foreground too; "
                 "checkerboard world with -z up, millimetres",
    },
    "eth-david-18": {
        "signature": ["david_00.pa", "david_00.jpg"],
        "calibration": ".",
        "calibration_options": {"units": "m", "up": "infer"},
        "images": "{name}.jpg",
        "silhouettes": {"method": "threshold", "threshold": 0.451, "threshold_on": "grey",
                        "open_px": 0, "close_px": 0},
        "voxel_size_m": 0.021,
        "frames": "all",
        "notes": "grey > 115 then the largest component; the file's unit is unknown and "
                 "taken as a metre (the statue is about 4.3 units tall)",
    },
    "middlebury-dino-24": {
        "signature": ["dino_par.txt", "dino0001.png"],
        "calibration": "dino_par.txt",
        "calibration_options": {"units": "m", "up": "infer"},
        "images": "{name}.png",
        "silhouettes": {"method": "threshold", "threshold": 0.19, "threshold_on": "max",
                        "open_px": 0, "close_px": 0, "dilate_px": 10, "erode_px": 7},
        "voxel_size_m": 0.001,
        "frames": "all",
        "notes": "the dataset's own recipe: threshold 0.19, dilate 10 px, erode 7 px; part "
                 "of the object leaves some views",
    },
})


@dataclass(frozen=True)
class CameraSource:
    """Where one camera's pictures come from.

    Attributes
    ----------
    camera : str
    images : tuple of Path
        One image a frame (empty when the frames come from ``video``).
    video : Path or None
    plate : Path or None
        A background plate: a video or an image of the empty scene.
    masks : tuple of Path
        Given masks, one a frame (empty when silhouettes are extracted).
    """

    camera: str
    images: tuple[Path, ...] = ()
    video: Path | None = None
    plate: Path | None = None
    masks: tuple[Path, ...] = ()


# ---------------------------------------------------------------------- video
class VideoReader:
    """Frames of a video through ``cv2.VideoCapture``, read forward with a one-frame cache."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self._cap = None
        self._pos = 0
        self._count: int | None = None

    def _open(self):
        import cv2

        if not self.path.is_file():
            raise EigenbodyError(f"{self.path}: video not found")
        cap = cv2.VideoCapture(str(self.path))
        if not cap.isOpened():
            raise EigenbodyError(f"{self.path}: cannot open video (corrupt or unsupported codec)")
        self._cap, self._pos = cap, 0

    def __len__(self) -> int:
        if self._count is None:
            import cv2

            cap = cv2.VideoCapture(str(self.path)) if self.path.is_file() else None
            if cap is None or not cap.isOpened():
                raise EigenbodyError(f"{self.path}: cannot open video (corrupt, unsupported, or missing)")
            n = 0
            while cap.grab():  # the header's frame count is not reliable
                n += 1
            cap.release()
            if n == 0:
                raise EigenbodyError(f"{self.path}: video has no readable frames")
            self._count = n
        return self._count

    def read(self, index: int) -> np.ndarray:
        """Frame ``index`` (0-based) as (h, w, 3) uint8 BGR."""
        if self._cap is None or index < self._pos:
            self._open()
        while self._pos < index:
            if not self._cap.grab():
                raise EigenbodyError(f"{self.path}: cannot read frame {index} (video ends at {self._pos})")
            self._pos += 1
        ok, frame = self._cap.read()
        if not ok or frame is None:
            raise EigenbodyError(f"{self.path}: cannot decode frame {index} (corrupt or truncated video)")
        self._pos += 1
        return frame

    def sample(self, count: int) -> list[np.ndarray]:
        """``count`` evenly spaced frames."""
        n = len(self)
        idx = np.unique(np.linspace(0, n - 1, min(count, n)).round().astype(int))
        return [self.read(int(i)) for i in idx]


# ---------------------------------------------------------------------- frames
def parse_frames(spec: str | Sequence[int] | None, count: int, where: str = "--frames") -> list[int]:
    """Frame selection: ``None``/``'all'``, ``'200'``, ``'0,5,9'``, ``'10:50'``, ``'::10'``."""
    if spec is None or (isinstance(spec, str) and spec.strip().lower() in ("", "all")):
        return list(range(count))
    if not isinstance(spec, str):
        out = [int(i) for i in spec]
    else:
        out = []
        for part in spec.split(","):
            part = part.strip()
            try:
                if ":" in part:
                    bits = [int(b) if b.strip() else None for b in part.split(":")]
                    if len(bits) > 3:
                        raise ValueError
                    out.extend(range(count)[slice(*bits)])
                else:
                    out.append(int(part))
            except ValueError:
                raise EigenbodyError(
                    f"{where}: expected 'all', an index, a list '0,5,9' or a range 'start:stop:step', "
                    f"got {spec!r}"
                ) from None
    bad = [i for i in out if not 0 <= i < count]
    if bad:
        raise EigenbodyError(f"{where}: frame(s) {bad[:5]} out of range; the source has {count} frames")
    if not out:
        raise EigenbodyError(f"{where}: {spec!r} selects no frame of {count}")
    return sorted(set(out))


# ---------------------------------------------------------------------- recipes
def detect_recipe(src: str | os.PathLike) -> str | None:
    """The name of the recipe whose signature files all exist in ``src``, or None."""
    src = Path(src)
    for name, r in DATASET_RECIPES.items():
        if all((src / s).exists() for s in r["signature"]):
            return name
    return None


def _template(t: str, name: str, index: int) -> str:
    return t.format(name=name, index0=index, index1=index + 1)


def _images_in(folder: Path) -> list[Path]:
    return sorted((p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_EXTS),
                  key=lambda p: natural_key(p.name))


def _videos_in(folder: Path) -> tuple[Path | None, Path | None]:
    vids = sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in VIDEO_EXTS)
    plates = [v for v in vids if re.match(r"(background|plate|empty)", v.stem, re.I)]
    takes = [v for v in vids if v not in plates and not re.match(r"(checker|calib)", v.stem, re.I)]
    takes.sort(key=lambda v: (v.stem.lower() != "video", v.name))
    return (takes[0] if takes else None), (plates[0] if plates else None)


def _find_masks(src: Path, name: str) -> tuple[Path, ...]:
    for base in ("silhouettes", "masks"):
        d = src / base / name
        if d.is_dir():
            return tuple(_images_in(d))
        p = find_beside(src / base, name)
        if p is not None and p.suffix.lower() in IMAGE_EXTS:
            return (p,)
    return ()


def _generic_source(src: Path, calib_dir: Path, cal: Calibration, name: str) -> CameraSource:
    masks = _find_masks(src, name)
    named = cal.image_names.get(name)
    if named:
        for base in (calib_dir, src, src / "images"):
            if (base / named).is_file():
                return CameraSource(name, (base / named,), None, None, masks)
    for base in (src, calib_dir, src / "images"):
        p = find_beside(base, name)
        if p is not None:
            if p.suffix.lower() in VIDEO_EXTS:
                return CameraSource(name, (), p, None, masks)
            return CameraSource(name, (p,), None, None, masks)
    for d in (src / "images" / name, src / name):
        if d.is_dir():
            video, plate = _videos_in(d)
            imgs = tuple(p for p in _images_in(d) if not re.match(r"(background|plate)", p.stem, re.I))
            if video is not None:
                return CameraSource(name, (), video, plate, masks)
            if imgs:
                return CameraSource(name, imgs, None, plate, masks)
    p = find_beside(src / "videos", name)
    if p is not None:
        return CameraSource(name, (), p, None, masks)
    if masks:
        return CameraSource(name, (), None, None, masks)
    raise EigenbodyError(
        f"{src}: no images, video or masks found for camera {name!r} of {cal.source} "
        "(see docs/real-data.md for where they are looked for)"
    )


def _recipe_source(src: Path, recipe: Mapping, name: str, index: int) -> CameraSource:
    def path(key):
        return src / _template(recipe[key], name, index) if key in recipe else None

    images = (path("images"),) if "images" in recipe else ()
    masks = (path("masks"),) if "masks" in recipe else ()
    video, plate = path("video"), path("plate")
    for p in (*images, *masks, *(x for x in (video, plate) if x is not None)):
        if not p.is_file():
            raise EigenbodyError(f"{p}: file not found (camera {name!r})")
    return CameraSource(name, images, video, plate, masks)


def _check_all_calibrated(src: Path, cal: Calibration, sources: Sequence[CameraSource],
                          recipe: Mapping | None) -> list[str]:
    """An image/video that looks like one of the cameras' but has no calibration is an error.

    COLMAP models routinely leave some images unregistered: those are returned
    (and recorded in the capture's metadata) instead.
    """
    skipped: list[str] = []
    used = {p.resolve() for s in sources for p in (*s.images, *s.masks, s.video, s.plate) if p}
    if recipe is not None:
        n = len(cal.rig)
        for key in ("images", "masks", "video"):
            t = recipe.get(key, "")
            if "{index" in t and "{name" not in t and (src / _template(t, "", n)).is_file():
                raise EigenbodyError(
                    f"{cal.source}: the calibration has {n} cameras but "
                    f"{src / _template(t, '', n)} exists: a camera is missing from the calibration"
                )
    # flat layouts: same extension and same name pattern (digits -> #) as the used files
    pattern = {(p.parent, re.sub(r"\d+", "#", p.stem), p.suffix.lower()) for p in used}
    for folder in {p[0] for p in pattern}:
        for f in folder.iterdir():
            key = (folder, re.sub(r"\d+", "#", f.stem), f.suffix.lower())
            if key in pattern and f.resolve() not in used and f.is_file():
                if cal.format == "colmap":
                    skipped.append(str(f))
                    continue
                raise EigenbodyError(
                    f"{cal.source}: no camera in the calibration for {f} (a camera is missing "
                    "from the calibration, or remove the file)"
                )
    # camera folders with a video or config but no calibration entry
    names = set(cal.rig.names)
    for d in src.iterdir():
        if d.is_dir() and d.name not in names and re.fullmatch(r"cam(era)?[_-]?\d+", d.name, re.I):
            if any(p.suffix.lower() in VIDEO_EXTS + IMAGE_EXTS for p in d.iterdir()):
                raise EigenbodyError(
                    f"{cal.source}: camera folder {d} has pictures but no calibration "
                    f"(cameras calibrated: {', '.join(cal.rig.names)})"
                )
    return sorted(skipped)


# ---------------------------------------------------------------------- main
def _silhouette_params(recipe: Mapping | None, silhouette, sources) -> SilhouetteParams:
    base = SilhouetteParams.from_dict(dict(recipe.get("silhouettes", {}))) if recipe else None
    if base is None:
        base = SilhouetteParams(method="mask") if all(s.masks for s in sources) else SilhouetteParams()
    if silhouette is None:
        return base
    if isinstance(silhouette, SilhouetteParams):
        return silhouette
    if isinstance(silhouette, str):
        return replace(base, method=silhouette)
    if isinstance(silhouette, Mapping):
        d = base.to_dict()
        d.update(silhouette)
        return SilhouetteParams.from_dict(d)
    raise EigenbodyError(f"silhouette: expected a method name, a mapping or SilhouetteParams, got {silhouette!r}")


def open_image_folder(
    src: str | os.PathLike,
    *,
    calibration: str | os.PathLike | Calibration | None = None,
    recipe: str | None = "auto",
    silhouette: SilhouetteParams | Mapping | str | None = None,
    frames: str | Sequence[int] | None = None,
    calibration_options: Mapping | None = None,
    with_images: bool = True,
) -> Capture:
    """Open a folder of images/videos with a calibration as a lazy :class:`Capture`.

    Parameters
    ----------
    src : path
        The folder (never written to).
    calibration : path or Calibration, optional
        Default: the recipe's, else detected in ``src`` (:func:`detect_calibration_format`).
    recipe : str or None
        ``'auto'`` (default): the :data:`DATASET_RECIPES` entry whose signature
        matches ``src``, if any; a recipe name; or None for the generic rules.
    silhouette : SilhouetteParams, mapping, or method name, optional
        Overrides the recipe's silhouette parameters (a mapping updates them; a
        name changes only the method). Default: the recipe's; generic folders use
        ``'mask'`` when every camera has masks, else :class:`SilhouetteParams` ().
    frames : str or sequence of int, optional
        Frame selection (:func:`parse_frames`); default the recipe's, else all.
    calibration_options : mapping, optional
        Passed to the calibration reader (``units``, ``scale_to_m``, ``up``, ...),
        over the recipe's.
    with_images : bool
        Keep the colour images in the frames (written to ``images/``).

    Returns
    -------
    Capture
        Frame ids are the image file stems where every camera has a folder of
        images with the same names, else the 0-based source frame index, six
        digits (``'000200'``).
        ``metadata`` records the source, recipe, calibration conversion and
        silhouette parameters.
    """
    src = Path(src)
    if not src.is_dir():
        raise EigenbodyError(f"{src}: image folder not found")
    rname = detect_recipe(src) if recipe == "auto" else recipe
    if rname is not None and rname not in DATASET_RECIPES:
        raise EigenbodyError(
            f"recipe: unknown dataset recipe {rname!r}; known: {', '.join(DATASET_RECIPES)}"
        )
    rec = DATASET_RECIPES[rname] if rname else None
    opts = dict(rec.get("calibration_options", {})) if rec else {}
    opts.update(calibration_options or {})
    if isinstance(calibration, Calibration):
        cal = calibration
    else:
        cpath = Path(calibration) if calibration is not None else (
            src / rec["calibration"] if rec else src)
        fmt, cpath = detect_calibration_format(cpath)
        if fmt == "thu" and "image_sizes" not in opts:  # the THU file has no image size
            opts["image_sizes"] = _first_image_size(src, rec)
        cal = read_calibration(cpath, fmt, **opts)
    calib_dir = Path(cal.source) if Path(cal.source).is_dir() else Path(cal.source).parent
    if rec:
        sources = [_recipe_source(src, rec, n, i) for i, n in enumerate(cal.rig.names)]
    else:
        sources = [_generic_source(src, calib_dir, cal, n) for n in cal.rig.names]
    unregistered = _check_all_calibrated(src, cal, sources, rec)
    params = _silhouette_params(rec, silhouette, sources)
    if params.method == "mask" and not all(s.masks for s in sources):
        missing = [s.camera for s in sources if not s.masks]
        raise EigenbodyError(
            f"{src}: silhouette method 'mask' needs given masks; none for camera(s) {', '.join(missing)}"
        )
    if params.method != "mask" and not all(s.images or s.video for s in sources):
        missing = [s.camera for s in sources if not (s.images or s.video)]
        raise EigenbodyError(
            f"{src}: silhouette method {params.method!r} needs images; none for camera(s) {', '.join(missing)}"
        )
    videos = {s.camera: VideoReader(s.video) for s in sources if s.video is not None}
    counts = {}
    for s in sources:
        n = len(videos[s.camera]) if s.camera in videos else len(s.images)
        if s.masks and (s.images or s.video) and len(s.masks) != n:
            raise EigenbodyError(
                f"{src}: camera {s.camera!r} has {n} frames of pictures "
                f"({s.video or s.images[0].parent}) but {len(s.masks)} masks"
            )
        counts[s.camera] = n if (s.images or s.video) else len(s.masks)
    n_frames = min(counts.values())
    spec = frames if frames is not None else (rec.get("frames") if rec else None)
    chosen = parse_frames(spec, n_frames)
    ids = tuple(_frame_ids(sources, chosen, n_frames))
    loader = _Loader(cal, {s.camera: s for s in sources}, videos, params, with_images,
                     dict(zip(ids, chosen, strict=True)))
    meta = {
        "provenance": {"tool": "eigenbody import", "source": str(src.resolve()),
                       "recipe": rname},
        "calibration": cal.metadata(),
        "silhouette_params": params.to_dict(),
        "source_frames": {"count": n_frames, "per_camera": counts, "selected": chosen},
    }
    if unregistered:
        meta["images_not_in_calibration"] = unregistered
    if rec and "voxel_size_m" in rec:
        meta["suggested_voxel_size_m"] = rec["voxel_size_m"]
    if rec and "notes" in rec:
        meta["notes"] = rec["notes"]
    return Capture(cal.rig, ids, MappingProxyType(meta), None, loader)


def _frame_ids(sources: Sequence[CameraSource], chosen: Sequence[int], n_frames: int) -> list[str]:
    """Frame ids: the image file stems when every camera has a folder of images with the
    same names (``000123.jpg`` -> ``'000123'``), else the 0-based frame index, six digits."""
    lists = []
    for s in sources:
        files = s.images or (s.masks if not s.video else ())
        lists.append([p.stem for p in files[:n_frames]])
    first = lists[0]
    same = n_frames > 1 and all(len(x) == n_frames and x == first for x in lists)
    if same and len(set(first)) == n_frames and all(re.fullmatch(r"[\w.-]+", t) for t in first):
        return [first[i] for i in chosen]
    return [f"{i:06d}" for i in chosen]


def _first_image_size(src: Path, rec: Mapping | None) -> tuple[int, int] | None:
    """The size of the first camera's image, for calibrations that do not store it."""
    from .formats._common import image_size_of

    if rec and "images" in rec:
        return image_size_of(src / _template(rec["images"], "", 0))
    imgs = _images_in(src / "images") if (src / "images").is_dir() else []
    return image_size_of(imgs[0]) if imgs else None


class _Loader:
    """Reads one frame of every camera and extracts its silhouettes (caches backgrounds)."""

    def __init__(self, cal: Calibration, sources: Mapping[str, CameraSource],
                 videos: Mapping[str, VideoReader], params: SilhouetteParams, with_images: bool,
                 index_of: Mapping[str, int]):
        self.cal, self.sources, self.videos, self.index_of = cal, sources, videos, index_of
        self.params, self.with_images = params, with_images
        self._training: dict[str, list[np.ndarray] | None] = {}
        self._background: dict[str, np.ndarray] = {}
        self._subtractors: dict[str, object] = {}

    def _image(self, name: str, index: int) -> np.ndarray | None:
        s = self.sources[name]
        if name in self.videos:
            img = self.videos[name].read(index)
            where = f"{s.video} frame {index}"
        elif s.images:
            img = read_image(s.images[index])
            where = str(s.images[index])
        else:
            return None
        if img.ndim == 3 and img.shape[2] == 4:
            img = img[..., :3]
        if img.ndim == 2:
            import cv2

            img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
        self._check_size(name, img, where, "image")
        return np.ascontiguousarray(img)

    def _check_size(self, name, img, where, what):
        cam = self.cal.rig[name]
        if img.shape[:2] != (cam.height, cam.width):
            raise EigenbodyError(
                f"{where}: {what} is {img.shape[1]}x{img.shape[0]}, expected camera {name!r}'s "
                f"calibrated size {cam.width}x{cam.height}"
            )

    def _plate_frames(self, name: str) -> list[np.ndarray] | None:
        if name not in self._training:
            s = self.sources[name]
            frames = None
            if s.plate is not None:
                if s.plate.suffix.lower() in VIDEO_EXTS:
                    frames = VideoReader(s.plate).sample(self.params.background_frames)
                else:
                    frames = [read_image(s.plate)]
                for f in frames:
                    self._check_size(name, f, str(s.plate), "background plate")
            else:  # no plate: learn the background from the sequence itself
                if name in self.videos:
                    frames = self.videos[name].sample(self.params.background_frames)
                elif len(s.images) > 1:
                    idx = np.linspace(0, len(s.images) - 1,
                                      min(self.params.background_frames, len(s.images)))
                    frames = [self._image(name, int(round(i))) for i in np.unique(idx.round())]
            self._training[name] = frames
        return self._training[name]

    def _silhouette(self, name: str, index: int, img: np.ndarray | None) -> np.ndarray:
        p, s = self.params, self.sources[name]
        if p.method == "mask":
            path = s.masks[index]
            m = read_image(path)
            self._check_size(name, m, str(path), "mask")
            return mask_from_image(m, p.mask_threshold, str(path))
        where = f"camera {name!r}"
        if p.method == "threshold":
            return extract_silhouettes([img], p, where=where)[0]
        training = self._plate_frames(name)
        if p.method == "plate":
            if name not in self._background:
                if not training:
                    raise EigenbodyError(
                        f"{where}: method 'plate' needs a background plate or a sequence of frames"
                    )
                self._background[name] = median_background(training, p.background_frames)
            return extract_silhouettes([img], p, background=self._background[name], where=where)[0]
        # mog2 / knn: learn once from the plate (or sampled sequence), then apply without learning
        from ._silhouette import _subtractor, clean_mask

        if name not in self._subtractors:
            sub = _subtractor(p)
            for f in training or []:
                sub.apply(f, learningRate=-1)
            self._subtractors[name] = sub
        out = self._subtractors[name].apply(img, learningRate=0)
        return clean_mask(out == 255, p)

    def __call__(self, frame_id: str) -> Frame:
        index = self.index_of[frame_id]
        sil, imgs = {}, {}
        for name in self.cal.rig.names:
            needs = self.params.method != "mask" or self.with_images
            img = self._image(name, index) if needs else None
            sil[name] = self._silhouette(name, index, img)
            if self.with_images and img is not None:
                imgs[name] = img
        return Frame(frame_id, MappingProxyType(sil), MappingProxyType(imgs))


def recipe_names() -> list[str]:
    return list(DATASET_RECIPES)

