import numpy as np
import pytest

pytestmark = pytest.mark.realdata


def test_david_imports_thresholds_and_carves(dataset, import_and_carve):
    src = dataset("eth-david-18")
    cap, res, iou = import_and_carve(src, 0.021)
    assert len(cap.rig) == 18 and cap.metadata["silhouette_params"]["method"] == "threshold"
    assert min(iou.values()) >= 0.9, iou
    for cam in cap.rig:  # RQ gave positive focal lengths and proper rotations
        assert cam.K[0, 0] > 0 and cam.K[1, 1] > 0 and np.linalg.det(cam.R) == pytest.approx(1)
    pts = res.grid.occupied_centers()
    size = pts.max(0) - pts.min(0)
    assert size[2] == max(size)  # the statue stands along +z (up inferred)
    assert 100_000 < res.grid.count < 250_000  # the data README: about 160k at 0.021 units
