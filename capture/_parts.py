"""Body-part label ids and joint names shared by every stage.

Label images and voxel label volumes are ``uint8`` with 0 = background /
unassigned. Left and right are the subject's own.
"""

from __future__ import annotations

__all__ = ["PARTS", "PART_IDS", "UNASSIGNED", "JOINTS", "MIRROR_PART", "MIRROR_JOINT"]

UNASSIGNED = 0
#: The six chains of the human body graph, in label-id order (id = index + 1).
PARTS: tuple[str, ...] = ("trunk", "head", "left_arm", "right_arm", "left_leg", "right_leg")
PART_IDS: dict[str, int] = {name: i + 1 for i, name in enumerate(PARTS)}

#: Joints estimated by ``register`` and written as truth by ``synth``.
JOINTS: tuple[str, ...] = (
    "head_top",
    "neck",
    "pelvis",
    "left_shoulder",
    "left_elbow",
    "left_wrist",
    "right_shoulder",
    "right_elbow",
    "right_wrist",
    "left_hip",
    "left_knee",
    "left_ankle",
    "right_hip",
    "right_knee",
    "right_ankle",
)


def _mirror(name: str) -> str:
    if name.startswith("left_"):
        return "right_" + name[5:]
    if name.startswith("right_"):
        return "left_" + name[6:]
    return name


MIRROR_PART: dict[str, str] = {p: _mirror(p) for p in PARTS}
MIRROR_JOINT: dict[str, str] = {j: _mirror(j) for j in JOINTS}
