"""synth: posed articulated mannequins, camera rigs, renders and exact ground truth.

Imports only :mod:`capture`; pyrender/OpenGL are imported lazily by the
rendering functions (with ``PYOPENGL_PLATFORM=osmesa`` unless set).
Conventions: ``docs/synth.md`` and ``docs/conventions.md``.
"""

from ._body import FINE_PARTS, Body, body_from_truth, pose_body, self_intersections, voxelize_body
from ._noise import Noise, apply_noise
from ._params import DEFAULTS, SynthParams
from ._pictures import save_capture_preview, save_pose_gallery
from ._pose import (
    DOF_LIMITS_DEG,
    POSE_CLASS,
    POSES,
    Contact,
    Pose,
    interpolate_poses,
    mirror_pose,
    random_pose,
)
from ._render import PART_COLORS_RGB, close_renderers, render, render_shaded, render_solids
from ._rig import (
    dome_rig,
    intrinsics_from_fov,
    look_at_camera,
    perturb_rig,
    rig_from_positions,
    ring_rig,
)
from ._solids import Ellipsoid, RoundCone, solid_from_dict
from ._subject import SUBJECT_RANGES, Subject, default_subject, dimensions, random_subject
from ._synthesize import SEQUENCES, pose_sequence, synthesize

__all__ = [
    "SynthParams",
    "DEFAULTS",
    "Subject",
    "default_subject",
    "random_subject",
    "dimensions",
    "SUBJECT_RANGES",
    "Pose",
    "Contact",
    "POSES",
    "POSE_CLASS",
    "DOF_LIMITS_DEG",
    "random_pose",
    "mirror_pose",
    "interpolate_poses",
    "Body",
    "FINE_PARTS",
    "pose_body",
    "body_from_truth",
    "voxelize_body",
    "self_intersections",
    "RoundCone",
    "Ellipsoid",
    "solid_from_dict",
    "render",
    "render_solids",
    "render_shaded",
    "close_renderers",
    "PART_COLORS_RGB",
    "ring_rig",
    "dome_rig",
    "rig_from_positions",
    "look_at_camera",
    "intrinsics_from_fov",
    "perturb_rig",
    "Noise",
    "apply_noise",
    "synthesize",
    "SEQUENCES",
    "pose_sequence",
    "save_pose_gallery",
    "save_capture_preview",
]
