"""capture: cameras, rigs, captures and the canonical capture folder.

The first stage: it imports no other eigenbody package.
"""

from ._atomic import atomic_output_dir, atomic_write_text, read_json
from ._camera import Camera, Rig
from ._capture import (
    FORMAT_NAME,
    FORMAT_VERSION,
    Capture,
    Frame,
    read_capture,
    read_image,
    read_mask,
    write_capture,
)
from ._errors import EigenbodyError
from ._imagefolder import DATASET_RECIPES, detect_recipe, open_image_folder, parse_frames
from ._parts import JOINTS, MIRROR_JOINT, MIRROR_PART, PART_IDS, PARTS, UNASSIGNED
from ._silhouette import (
    SILHOUETTE_METHODS,
    SilhouetteParams,
    clean_mask,
    extract_silhouettes,
    mask_from_image,
    median_background,
)
from .formats import Calibration, read_calibration

__all__ = [
    "EigenbodyError",
    "Camera",
    "Rig",
    "Frame",
    "Capture",
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "read_capture",
    "write_capture",
    "read_mask",
    "read_image",
    "atomic_output_dir",
    "atomic_write_text",
    "read_json",
    "PARTS",
    "PART_IDS",
    "UNASSIGNED",
    "JOINTS",
    "MIRROR_PART",
    "MIRROR_JOINT",
    "SILHOUETTE_METHODS",
    "SilhouetteParams",
    "extract_silhouettes",
    "clean_mask",
    "mask_from_image",
    "median_background",
    "DATASET_RECIPES",
    "detect_recipe",
    "open_image_folder",
    "parse_frames",
    "Calibration",
    "read_calibration",
]
