import numpy as np
import pytest

pytestmark = pytest.mark.realdata


def test_dino_imports_thresholds_and_carves(dataset, import_and_carve):
    src = dataset("middlebury-dino-24")
    cap, res, iou = import_and_carve(src, 0.001, ["--no-images"])
    assert len(cap.rig) == 24
    assert min(iou.values()) >= 0.9, iou
    # the dataset's tight box is 73 x 87 x 73 mm (y up in its frame): the hull holds it
    # (a visual hull is larger than the object) but not much more
    pts = res.grid.occupied_centers()
    size = np.sort(pts.max(0) - pts.min(0))
    assert np.all(size > np.array([0.07, 0.07, 0.085]) * 0.95), size
    assert np.all(size < np.array([0.073, 0.073, 0.088]) * 1.6), size
