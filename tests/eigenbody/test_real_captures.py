"""The whole pipeline (carve -> segment -> register) on the real captures in ``../shared/data``.

The data is never copied into the repository: it is found through
``$EIGENBODY_DATA`` (default ``shared/data`` beside the checkout, as in
``tests/realdata/conftest.py``) and each test skips, saying where it looked,
when its dataset is absent. None of these captures has ground-truth joints, so
the assertions are properties a correct result must have (the head above the
trunk above the legs, David's raised arm above his hanging one, a compact
object refused) with margins below the figures measured at 2026-12-13 23:00 UTC
(docs/real-data.md, "The whole pipeline on them"), never a copied output.
Coarse voxels and one frame keep the module near 20 s on two shared cores.
"""

import dataclasses
import os
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.realdata

REPO = Path(__file__).resolve().parents[2]

#: The carving box that cuts David's plinth off (docs/real-data.md).
DAVID_BOX_M = (-1.0, -1.0, -1.5, 3.0, 2.0, 3.0)


def _data_root() -> Path:
    env = os.environ.get("EIGENBODY_DATA")
    return Path(env) if env else REPO.parent / "shared" / "data"


def _dataset(name: str) -> Path:
    path = _data_root() / name
    if not path.is_dir():
        pytest.skip(f"real data {name!r} not found at {path} (set EIGENBODY_DATA to the folder "
                    "holding the shared real captures)")
    return path


def _run(name: str, voxel_size_m: float, bounds_m=()):
    """Open the folder with its recipe (as ``eigenbody import`` does), run frame 0."""
    from capture import open_image_folder
    from eigenbody.pipeline import default_config, run_frame

    cap = open_image_folder(_dataset(name))
    cfg = default_config()
    cfg = cfg.replace(carve=dataclasses.replace(cfg["carve"], voxel_size_m=voxel_size_m),
                      pipeline=dataclasses.replace(cfg["pipeline"], bounds_m=tuple(bounds_m)))
    res = run_frame(cap.rig, cap.frame(0), cfg)
    iou = dict(res.carve.reprojection_iou)
    print(f"{name} at {voxel_size_m} m{' (box)' if bounds_m else ''}: {res.grid.count} voxels, "
          f"IoU min {min(iou.values()):.3f} mean {np.mean(list(iou.values())):.3f}; "
          f"{res.stage}: {res.message}")
    return res, iou


def _part_z(res) -> dict[str, np.ndarray]:
    """z (metres) of the voxels labelled with each registered part."""
    from capture import PART_IDS

    return {p: res.points_world[res.labels == i, 2] for p, i in PART_IDS.items()
            if np.any(res.labels == i)}


@pytest.fixture(scope="module")
def david_box():
    # 0.03: each arm is its own chain (6/6 at 0.028, 0.030, 0.032, 0.035; at 0.05 the
    # hanging right arm's upper half stays in the trunk and that arm is left out).
    return _run("eth-david-18", 0.03, DAVID_BOX_M)


def test_david_with_box_registers_the_body_upright(david_box):
    res, _ = david_box
    assert res.ok, res.message
    reg = res.registration
    parts = set(reg.best.assignment)
    assert len(parts) >= 5, reg.message  # measured 6/6, P = 0.84
    assert {"trunk", "head", "left_leg", "right_leg"} <= parts, reg.message
    z = _part_z(res)
    head, trunk = np.median(z["head"]), np.median(z["trunk"])
    legs = max(np.median(z["left_leg"]), np.median(z["right_leg"]))
    # The statue is 4.3 units tall; measured medians: head 2.08, trunk 0.79, legs -0.65, -0.95.
    assert head > trunk + 0.5 > legs + 1.0, (head, trunk, legs)
    # The head holds the top of the body.
    assert z["head"].max() == pytest.approx(np.concatenate(list(z.values())).max(), abs=0.05)
    # The legs, not the arms, are the lowest parts.
    assert min(z["left_leg"].min(), z["right_leg"].min()) < min(
        v.min() for p, v in z.items() if p not in ("left_leg", "right_leg")) - 0.5  # -1.49, -0.41


def test_david_with_box_names_the_raised_arm_left(david_box):
    """David raises his left hand to his shoulder and hangs his right at his thigh."""
    res, _ = david_box
    reg = res.registration
    assert {"left_arm", "right_arm"} <= set(reg.best.assignment), reg.message
    assert reg.left_right_confident, reg.message  # measured agreement 0.89
    z = _part_z(res)
    # Measured: left arm's voxels z 0.91..1.64 (median 1.24), right arm's -0.14..1.48 (0.55).
    assert np.median(z["left_arm"]) > np.median(z["right_arm"]) + 0.4
    assert z["left_arm"].min() > z["right_arm"].min() + 0.5


def test_david_without_box_carves_close_and_finds_the_head_on_top():
    res, iou = _run("eth-david-18", 0.05)
    assert min(iou.values()) > 0.88, iou  # measured 0.912 (mean 0.926)
    assert res.ok, res.message
    reg = res.registration
    assert "head" in reg.best.assignment and len(reg.best.assignment) >= 4, reg.message  # 6/6
    z = _part_z(res)
    assert np.median(z["head"]) > max(np.median(v) for p, v in z.items() if p != "head") + 0.3


def test_thu_dress_registers_the_head_above_the_trunk():
    res, iou = _run("thu-20cam-dress", 0.012)
    assert min(iou.values()) > 0.93, iou  # measured 0.949 (mean 0.962)
    assert res.ok, res.message
    reg = res.registration
    assert {"head", "trunk"} <= set(reg.best.assignment), reg.message
    z = _part_z(res)
    # Measured: head z -0.32..-0.08, trunk -1.70..-0.29 (the world's z = 0 is the camera ring).
    assert z["head"].min() > np.median(z["trunk"]) + 0.4
    assert np.median(z["head"]) > z["trunk"].max() - 0.1


def test_dino_says_no_1d_structure():
    """A compact ceramic dinosaur has no limbs: segment says so rather than inventing a body."""
    res, iou = _run("middlebury-dino-24", 0.0025)
    assert min(iou.values()) > 0.85, iou  # measured 0.893 (mean 0.938)
    assert not res.ok and res.stage == "segment", res.message
    assert res.registration is None
    assert "no 1-D structure" in res.message
    assert not np.any(res.labels)
