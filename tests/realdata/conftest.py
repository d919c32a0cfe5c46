"""Real captures from ``../shared/data`` (never copied into the repository).

The folder is ``$EIGENBODY_DATA`` or, by default, ``shared/data`` beside the
checkout (``Path(repo_root).parent / "shared" / "data"``). Tests skip, saying
so, when a dataset is absent.
"""

import os
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]


def data_root() -> Path:
    env = os.environ.get("EIGENBODY_DATA")
    return Path(env) if env else REPO.parent / "shared" / "data"


@pytest.fixture
def dataset():
    """dataset(name) -> Path of that real capture, or skip with the reason."""

    def get(name: str) -> Path:
        root = data_root()
        path = root / name
        if not path.is_dir():
            pytest.skip(f"real data {name!r} not found at {path} (set EIGENBODY_DATA to the "
                        "folder holding the shared real captures)")
        return path

    return get


@pytest.fixture
def import_and_carve(tmp_path):
    """Import with the CLI (recipe detected), read the capture back, carve frame 0."""

    def run(src: Path, voxel_size_m: float, extra=()):
        import carve
        from capture import read_capture
        from eigenbody.cli import main

        out = tmp_path / "capture"
        rc = main(["import", str(src), "--out", str(out), "--no-progress", *extra])
        assert rc == 0
        cap = read_capture(out)
        frame = cap.frame(0)
        res = carve.carve_frame(cap.rig, frame.silhouettes, carve.CarveParams(voxel_size_m=voxel_size_m))
        assert res.grid.count > 0, res.message
        iou = dict(res.reprojection_iou)
        print(f"{src.name}: {res.grid.count} voxels at {voxel_size_m} m, IoU min "
              f"{min(iou.values()):.3f} mean {np.mean(list(iou.values())):.3f}")
        return cap, res, iou

    return run


def extent(res):
    pts = res.grid.occupied_centers()
    return pts.max(axis=0) - pts.min(axis=0) + res.grid.voxel_size_m
