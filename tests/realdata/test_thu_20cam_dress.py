import numpy as np
import pytest

pytestmark = pytest.mark.realdata


def test_thu_imports_and_carves(dataset, import_and_carve):
    src = dataset("thu-20cam-dress")
    cap, res, iou = import_and_carve(src, 0.008)
    assert len(cap.rig) == 20 and cap.metadata["calibration"]["scale_to_m"] == pytest.approx(0.1)
    assert min(iou.values()) >= 0.9, iou
    # up inferred from the cameras: a standing woman about 1.6-1.8 m tall along +z
    pts = res.grid.occupied_centers()
    size = pts.max(0) - pts.min(0)
    assert size[2] == max(size) and 1.5 < size[2] < 1.9, size
    assert 150_000 < res.grid.count < 400_000  # the data README: about 250k at 0.08 units
    # the cameras' ring is horizontal and above her middle
    centres = np.array([c.center_world for c in cap.rig])
    assert np.ptp(centres[:, 2]) < 0.1 and centres[:, 2].mean() > pts[:, 2].mean()
